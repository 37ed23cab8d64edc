#include "host/atomic_file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#ifdef _WIN32
#include <io.h>
#include <process.h>
#else
#include <unistd.h>
#endif

#include "host/error.h"

namespace aerobatch {
namespace {

long current_pid() {
#ifdef _WIN32
  return static_cast<long>(_getpid());
#else
  return static_cast<long>(getpid());
#endif
}

bool folder_is_writable(const std::string& folder) {
#ifdef _WIN32
  return _access(folder.c_str(), 2) == 0;
#else
  // W_OK|X_OK: creating and renaming entries needs both write and search permission.
  return access(folder.c_str(), W_OK | X_OK) == 0;
#endif
}

}  // namespace

AtomicFileSet::~AtomicFileSet() { remove_temporaries(0); }

std::string AtomicFileSet::temp_path_for(const std::string& path) {
  for (const Entry& entry : entries_) {
    if (entry.final_path == path) return entry.temp_path;
  }
  // The pid keeps two runs writing the same output from clobbering each other's temporaries.
  entries_.push_back({path, path + ".tmp-" + std::to_string(current_pid())});
  return entries_.back().temp_path;
}

void AtomicFileSet::adopt(const std::string& existing, const std::string& path) {
  for (const Entry& entry : entries_)
    if (entry.final_path == path) throw std::logic_error("AtomicFileSet: " + path + " given twice");
  entries_.push_back({path, existing, true});
}

void AtomicFileSet::commit() {
  for (size_t i = 0; i < entries_.size(); ++i) {
    const Entry& entry = entries_[i];
    if (std::rename(entry.temp_path.c_str(), entry.final_path.c_str()) != 0) {
      const std::string reason = std::strerror(errno);
      const std::string message = "cannot move " + quoted(entry.temp_path) + " into place as " +
                                  quoted(entry.final_path) + ": " + reason;
      remove_temporaries(i);
      throw std::runtime_error(message);
    }
  }
  entries_.clear();
}

void AtomicFileSet::remove_temporaries(size_t first) noexcept {
  // Errors are ignored: a temporary that was never written simply is not there.
  for (size_t i = first; i < entries_.size(); ++i)
    if (!entries_[i].adopted) std::remove(entries_[i].temp_path.c_str());
  entries_.clear();
}

void check_writable_output(const std::string& field, const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  bool ok = !path.empty() && target.has_filename() && !fs::is_directory(target, ec);
  if (ok) {
    std::string folder = target.parent_path().string();
    if (folder.empty()) folder = ".";
    ok = fs::is_directory(folder, ec) && folder_is_writable(folder);
  }
  if (!ok) throw InputError(field, quoted(path), "a writable path whose folder exists");
}

}  // namespace aerobatch
