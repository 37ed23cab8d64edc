// Writing outputs so that nothing half-written is ever left behind: every file is written under a
// temporary name next to its final path and only renamed into place once all of them are done.
#pragma once

#include <string>
#include <vector>

namespace aerobatch {

// Collects files written under temporary names and renames them into place together on commit();
// if commit() is never reached (an exception), the destructor removes the temporaries.
// The renames are atomic one by one, not as a group: a failure part way through commit() leaves
// the files renamed before it in place and removes the rest.
class AtomicFileSet {
 public:
  AtomicFileSet() = default;
  ~AtomicFileSet();
  AtomicFileSet(const AtomicFileSet&) = delete;
  AtomicFileSet& operator=(const AtomicFileSet&) = delete;

  // Returns the temporary path to write for final path `path` ("<path>.tmp-<pid>") and remembers
  // the pair. Asking twice for the same path returns the same temporary.
  std::string temp_path_for(const std::string& path);

  // Moves the existing file `existing` into place as `path` on commit(). It is the caller's: it
  // is never removed, not even when commit() is not reached (a partial output kept for --resume).
  void adopt(const std::string& existing, const std::string& path);

  // Renames every temporary to its final path (std::rename). Throws std::runtime_error naming the
  // path on failure, after removing the remaining temporaries.
  void commit();

 private:
  struct Entry {
    std::string final_path;
    std::string temp_path;
    bool adopted = false;  // the caller's file: renamed on commit, never removed
  };
  void remove_temporaries(size_t first) noexcept;

  std::vector<Entry> entries_;
};

// Throws InputError(field, quoted(path), "a writable path whose folder exists") when the parent
// folder of `path` does not exist or is not writable (or `path` names a folder). Call it before
// doing expensive work, so a typo in an output path fails at once.
void check_writable_output(const std::string& field, const std::string& path);

}  // namespace aerobatch
