#!/usr/bin/env bash
# Installs what aerobatch needs to build and test on Debian 12 / Ubuntu 24.04 (apt), and checks
# the tools. Idempotent: when everything is present it changes nothing and says so.
#
#   bash tools/setup.sh
#
# apt packages: build-essential cmake libgtest-dev libcli11-dev nlohmann-json3-dev
# libopenmpi-dev openmpi-bin libompl-dev (OpenMP comes with g++'s libgomp; CUDA is optional:
# AEROBATCH_CUDA=AUTO uses nvcc when found; MPI is optional to the build, AEROBATCH_MPI=AUTO, but
# installed here so that the MPI sweep tests run in CI; OMPL only builds bench/bench_ompl, the
# peer planners run beside ours, and is installed so that CI builds and runs it).
# Missing packages are installed with `apt-get install -y --no-install-recommends`, as root or
# through sudo; `apt-get update` runs only when something is to be installed.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive

readonly CMAKE_MIN=3.24
readonly PACKAGES=(build-essential cmake libgtest-dev libcli11-dev nlohmann-json3-dev
  libopenmpi-dev openmpi-bin libompl-dev)

say() { echo "setup: $*"; }
die() { echo "setup: error: $*" >&2; exit 1; }

# version_ge A B: A >= B, dotted versions
version_ge() { [ "$(printf '%s\n%s\n' "$2" "$1" | sort -V | head -n1)" = "$2" ]; }

cmake_version() { cmake --version 2>/dev/null | sed -n 's/^cmake version \([0-9][0-9.]*\).*/\1/p'; }

# A cmake >= CMAKE_MIN already on PATH (pip, Kitware's repository, a tarball) satisfies the
# `cmake` requirement even when Debian's cmake package is not installed.
cmake_on_path_ok() {
  local v
  command -v cmake >/dev/null 2>&1 || return 1
  v=$(cmake_version)
  [ -n "$v" ] && version_ge "$v" "$CMAKE_MIN"
}

pkg_installed() { dpkg -s "$1" 2>/dev/null | grep -q '^Status: install ok installed'; }

# ---- apt packages -------------------------------------------------------------------------------
missing=()
have_dpkg=0
command -v dpkg >/dev/null 2>&1 && have_dpkg=1
if [ "$have_dpkg" -eq 1 ]; then
  for p in "${PACKAGES[@]}"; do
    if pkg_installed "$p"; then continue; fi
    if [ "$p" = cmake ] && cmake_on_path_ok; then
      say "package cmake not installed, but $(command -v cmake) is cmake $(cmake_version): using it"
      continue
    fi
    missing+=("$p")
  done
else
  say "no dpkg: not a Debian/Ubuntu system; install the equivalents of ${PACKAGES[*]} yourself"
fi

if [ ${#missing[@]} -eq 0 ]; then
  if [ "$have_dpkg" -eq 1 ]; then say "apt packages present: ${PACKAGES[*]}"; fi
else
  say "missing apt packages: ${missing[*]}"
  if [ "$(id -u)" -eq 0 ]; then
    as_root=()
  elif command -v sudo >/dev/null 2>&1; then
    as_root=(sudo DEBIAN_FRONTEND=noninteractive)
    say "not root: using sudo"
  else
    echo "setup: error: packages missing and this user is not root and has no sudo. Run as root:" >&2
    echo "  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ${missing[*]}" >&2
    exit 1
  fi
  say "running: apt-get update"
  "${as_root[@]}" apt-get update
  say "running: apt-get install -y --no-install-recommends ${missing[*]}"
  if ! "${as_root[@]}" apt-get install -y --no-install-recommends "${missing[@]}"; then
    echo "setup: error: apt-get install failed." >&2
    if grep -qi '^ID=ubuntu' /etc/os-release 2>/dev/null; then
      echo "  On Ubuntu, libgtest-dev, libcli11-dev and nlohmann-json3-dev are in 'universe'; enable it" >&2
      echo "  with: sudo apt-get install -y software-properties-common && sudo add-apt-repository -y universe" >&2
      echo "  and run this script again." >&2
    fi
    exit 1
  fi
  for p in "${missing[@]}"; do
    pkg_installed "$p" || die "package $p still not installed after apt-get install"
  done
  say "installed: ${missing[*]}"
fi

# ---- tools ----------------------------------------------------------------------------------------
command -v cmake >/dev/null 2>&1 || die "cmake not found on PATH"
command -v ctest >/dev/null 2>&1 || die "ctest not found on PATH (it comes with cmake)"
v=$(cmake_version)
if [ -z "$v" ] || ! version_ge "$v" "$CMAKE_MIN"; then
  cat >&2 <<EOF
setup: error: $(command -v cmake) is cmake ${v:-of unknown version}; aerobatch needs cmake >= $CMAKE_MIN
  (Ubuntu 22.04's apt has 3.22; Debian 12 and Ubuntu 24.04 have new enough ones). Fix, either:
  a) Kitware's apt repository (Ubuntu):
       sudo apt-get install -y --no-install-recommends ca-certificates gpg wget lsb-release
       wget -qO- https://apt.kitware.com/keys/kitware-archive-latest.asc | gpg --dearmor | sudo tee /usr/share/keyrings/kitware-archive-keyring.gpg >/dev/null
       echo "deb [signed-by=/usr/share/keyrings/kitware-archive-keyring.gpg] https://apt.kitware.com/ubuntu/ \$(lsb_release -cs) main" | sudo tee /etc/apt/sources.list.d/kitware.list >/dev/null
       sudo apt-get update && sudo apt-get install -y cmake
  b) or from PyPI, for this user:
       python3 -m pip install --user --upgrade 'cmake>=$CMAKE_MIN' && export PATH="\$HOME/.local/bin:\$PATH"
  then run this script again.
EOF
  exit 1
fi
say "cmake $v ($(command -v cmake)) >= $CMAKE_MIN"

cxx=${CXX:-c++}
command -v "$cxx" >/dev/null 2>&1 || die "C++ compiler '$cxx' not found (build-essential provides g++)"
say "C++ compiler: $(command -v "$cxx") ($("$cxx" --version | head -n1))"
command -v make >/dev/null 2>&1 || command -v ninja >/dev/null 2>&1 \
  || die "neither make nor ninja found (build-essential provides make)"

# optional tools: reported, never required
nvcc_path=$(command -v nvcc 2>/dev/null || true)
[ -z "$nvcc_path" ] && [ -x /usr/local/cuda/bin/nvcc ] && nvcc_path=/usr/local/cuda/bin/nvcc
if [ -n "$nvcc_path" ]; then
  say "nvcc: $nvcc_path ($("$nvcc_path" --version | sed -n 's/.*release \([0-9.]*\).*/\1/p'))"
else
  say "nvcc: not found (CPU-only build; CUDA is optional)"
fi
if command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L >/dev/null 2>&1; then
  say "GPU: $(nvidia-smi -L | head -n1)"
else
  say "GPU: none usable (nvidia-smi absent or failing)"
fi
if command -v clang-format >/dev/null 2>&1; then
  say "clang-format: $(clang-format --version | head -n1)"
else
  say "clang-format: not found (optional; .ci/run skips the format check)"
fi

if [ ${#missing[@]} -eq 0 ]; then say "nothing to do: everything present"; else say "done"; fi
