// The output of a batched command (worlds, render, track) while it is being computed, kept on disk
// so that a failed or killed rank loses only the envs it had not delivered, and `--resume`
// completes the rest:
//   OUT.partial        a fixed header (the .npy header, or nothing), then envs x floats_per_env
//                      float32 in env order; each range is written at its offset as it arrives;
//   OUT.partial.jsonl  a manifest line (the inputs that made it, the sizes), then one line per
//                      range stored ({"first", "count", "meta"}), appended only once the range's
//                      data is flushed and synced, so a line means its data is on disk.
// Only rank 0 touches these files.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "tools/cli/batch_mpi.h"

namespace aerobatch::cli {

class PartialOutput {
 public:
  struct Stored {
    EnvRange range;
    std::string meta;
  };

  // Opens the partial output of `out` (its files named as above).
  // - Neither file exists (with `resume` too: nothing to resume): nothing stored; the files are
  //   created by the first store(), so a run that stores nothing leaves nothing behind.
  // - They exist: with `resume`, reads them back, after checking that `inputs` (the text that
  //   identifies the command's results: its options and input files) and the sizes are the ones
  //   they were made with (InputError on "--resume" otherwise); without `resume`, InputError on
  //   `out_field`, which says to pass --resume or remove them.
  PartialOutput(const std::string& out, const std::string& out_field, const std::string& header,
                int64_t envs, uint64_t floats_per_env, const std::string& inputs, bool resume);
  ~PartialOutput();
  PartialOutput(const PartialOutput&) = delete;
  PartialOutput& operator=(const PartialOutput&) = delete;

  const std::string& data_path() const { return data_path_; }
  const std::string& log_path() const { return log_path_; }

  // The envs not stored yet, in env order (merged ranges).
  std::vector<EnvRange> missing() const;
  int64_t stored_envs() const;
  bool complete() const { return stored_envs() == envs_; }
  // What is stored, in env order.
  std::vector<Stored> stored() const;

  // Stores `range` (disjoint from what is stored): its data, then its line. Throws
  // std::runtime_error naming the file when the disk refuses.
  void store(EnvRange range, const std::string& meta, const float* data);
  // Reads envs [range) back (stored ones).
  void read(EnvRange range, float* data) const;

  // Closes the data file: the caller moves it into place (AtomicFileSet::adopt) or reads it.
  // Only after something was stored (the files exist).
  void close_data();
  // Removes both files (once the final output is in place).
  void remove();

 private:
  void create_files();
  void append_line(const std::string& line);

  std::string data_path_, log_path_;
  uint64_t header_bytes_ = 0, floats_per_env_ = 0;
  int64_t envs_ = 0;
  std::string header_, manifest_;  // what create_files() writes
  std::FILE* data_ = nullptr;
  bool closed_ = false;
  std::vector<Stored> stored_;  // in the order stored
};

// FNV-1a, 64-bit, as 16 hex digits: a short stable digest of an input file's bytes for `inputs`.
std::string fnv1a_hex(const std::string& bytes);

}  // namespace aerobatch::cli
