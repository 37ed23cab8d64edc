#include "tools/cli/mpi_context.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#if AEROBATCH_WITH_MPI
// the C API only: the deprecated C++ bindings' headers do not compile cleanly with -Wextra
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif
#if AEROBATCH_WITH_CUDA
#include <cuda_runtime.h>
#endif

namespace aerobatch::cli {

namespace {

// Launchers say who they are in the environment: Open MPI's mpirun, PMIx (Open MPI 5, Slurm's
// srun --mpi=pmix), PMI-1/2 (MPICH's hydra, srun --mpi=pmi2), MVAPICH.
bool launched_by_mpi() {
  for (const char* v :
       {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE", "MV2_COMM_WORLD_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

#if !AEROBATCH_WITH_MPI
// The job size a launcher announces, where it does (1 where it does not).
long launched_size() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MV2_COMM_WORLD_SIZE"})
    if (const char* n = std::getenv(v)) return std::atol(n);
  return 1;
}
#endif

#if AEROBATCH_WITH_MPI

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}
#endif

constexpr int kTag = 4;  // one tag for every message: order comes from the pair's FIFO
constexpr uint64_t kPiece = uint64_t(1) << 30;  // MPI counts are int: pieces below 2^31 bytes

}  // namespace

bool built_with_mpi() { return AEROBATCH_WITH_MPI != 0; }

MpiRanks::MpiRanks() {
#if !AEROBATCH_WITH_MPI
  // R copies of a whole sweep racing for one folder would be no use to anyone
  if (launched_by_mpi() && launched_size() > 1)
    throw std::runtime_error("started as one of " + std::to_string(launched_size()) +
                             " MPI processes, but this aerobatch was built without MPI "
                             "(configure with -DAEROBATCH_MPI=ON and an MPI installed)");
#else
  if (!launched_by_mpi()) return;
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) check(MPI_Init(nullptr, nullptr), "MPI_Init");
  mpi_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  // ranks that share memory are the ranks of one machine
  MPI_Comm local;
  check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &local),
        "MPI_Comm_split_type");
  MPI_Comm_rank(local, &local_rank_);
  MPI_Comm_free(&local);
#endif
}

MpiRanks::~MpiRanks() {
#if AEROBATCH_WITH_MPI
  if (mpi_) MPI_Finalize();
#endif
}

int MpiRanks::select_local_device() {
#if AEROBATCH_WITH_CUDA
  int count = 0;
  if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
    cudaGetLastError();  // clear the error: the CPU backend is used
    return -1;
  }
  const int device = local_rank_ % count;
  if (cudaSetDevice(device) != cudaSuccess) return -1;
  return device;
#else
  return -1;
#endif
}

void MpiRanks::abort(int code) const {
#if AEROBATCH_WITH_MPI
  if (mpi_ && size_ > 1) MPI_Abort(MPI_COMM_WORLD, code);
#else
  (void)code;
#endif
}

void MpiRanks::broadcast(std::string& text) const {
#if AEROBATCH_WITH_MPI
  if (!mpi_ || size_ == 1) return;
  uint64_t n = text.size();
  check(MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast");
  text.resize(size_t(n));
  // in pieces below 2^31 bytes: MPI counts are int
  for (uint64_t off = 0; off < n; off += uint64_t(1) << 30) {
    const int len = int(std::min<uint64_t>(n - off, uint64_t(1) << 30));
    check(MPI_Bcast(&text[size_t(off)], len, MPI_CHAR, 0, MPI_COMM_WORLD), "MPI_Bcast");
  }
#else
  (void)text;
#endif
}

void MpiRanks::send(int to, const std::string& text) const {
#if AEROBATCH_WITH_MPI
  uint64_t n = text.size();
  check(MPI_Send(&n, 1, MPI_UINT64_T, to, kTag, MPI_COMM_WORLD), "MPI_Send");
  for (uint64_t off = 0; off < n; off += uint64_t(1) << 30) {
    const int len = int(std::min<uint64_t>(n - off, uint64_t(1) << 30));
    check(MPI_Send(text.data() + off, len, MPI_CHAR, to, kTag, MPI_COMM_WORLD), "MPI_Send");
  }
#else
  (void)to;
  (void)text;
  throw std::logic_error("MpiRanks::send without MPI");
#endif
}

std::string MpiRanks::receive(int from) const {
#if AEROBATCH_WITH_MPI
  uint64_t n = 0;
  check(MPI_Recv(&n, 1, MPI_UINT64_T, from, kTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
  std::string text(size_t(n), '\0');
  for (uint64_t off = 0; off < n; off += uint64_t(1) << 30) {
    const int len = int(std::min<uint64_t>(n - off, uint64_t(1) << 30));
    check(
        MPI_Recv(&text[size_t(off)], len, MPI_CHAR, from, kTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
        "MPI_Recv");
  }
  return text;
#else
  (void)from;
  throw std::logic_error("MpiRanks::receive without MPI");
#endif
}

void MpiRanks::send_bytes(int to, const void* data, uint64_t bytes) const {
#if AEROBATCH_WITH_MPI
  const char* p = static_cast<const char*>(data);
  for (uint64_t off = 0; off < bytes; off += kPiece) {
    const int len = int(std::min<uint64_t>(bytes - off, kPiece));
    check(MPI_Send(p + off, len, MPI_CHAR, to, kTag, MPI_COMM_WORLD), "MPI_Send");
  }
#else
  (void)to;
  (void)data;
  (void)bytes;
  throw std::logic_error("MpiRanks::send_bytes without MPI");
#endif
}

void MpiRanks::receive_bytes(int from, void* data, uint64_t bytes) const {
#if AEROBATCH_WITH_MPI
  char* p = static_cast<char*>(data);
  for (uint64_t off = 0; off < bytes; off += kPiece) {
    const int len = int(std::min<uint64_t>(bytes - off, kPiece));
    check(MPI_Recv(p + off, len, MPI_CHAR, from, kTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
          "MPI_Recv");
  }
#else
  (void)from;
  (void)data;
  (void)bytes;
  throw std::logic_error("MpiRanks::receive_bytes without MPI");
#endif
}

}  // namespace aerobatch::cli
