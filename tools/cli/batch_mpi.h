// Batched commands on MPI (`mpirun -np R aerobatch worlds|render|track ...`): the N envs of the
// batch split into R contiguous ranges, rank r computing range r as one batch (an env's result
// depends on its index only, never on the batch it is in), rank 0 receiving the ranges in rank
// order and writing the single process's files. Rank 0 alone reads inputs and writes outputs.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "host/npy.h"
#include "tools/cli/mpi_context.h"

namespace aerobatch::cli {

// Envs [first, first + count) of a batch.
struct EnvRange {
  int64_t first = 0, count = 0;
  int64_t end() const { return first + count; }
};

// Rank `rank` of `size`'s range of envs [0, n): [ceil(rank n / size), ceil((rank + 1) n / size)),
// so rank 0 holds env 0 whenever n >= 1 (ranks past n hold none).
EnvRange env_range(int64_t n, int rank, int size);

// "envs 3..4 of 10" ("no envs of 10" when empty).
std::string describe_range(EnvRange r, int64_t n);

// Rank 0's check of the inputs, on every rank. Rank 0 runs `check` (parsing, reading input files,
// checking output paths and memory) and broadcasts what it returns; an exception is broadcast as
// a stop and rethrown on rank 0. The other ranks get the text, or nullopt when rank 0 stopped
// (they then exit quietly: rank 0 reports the error).
std::optional<std::string> agree_on_inputs(const MpiRanks& ranks,
                                           const std::function<std::string()>& check);

// What a rank computed for its range: `meta` (any text) and `count * floats_per_env` floats.
struct ShareResult {
  std::string meta;
  std::vector<float> data;
};

struct RankFailure {
  int rank = 0;
  EnvRange range;
  std::string what;
};

// Every rank calls it. `compute` runs on each rank for its own range (a range may be empty).
// Other ranks send the outcome (the meta, or the exception's text) to rank 0, then the data in
// env-aligned pieces of at most 64 MiB. Rank 0 hears every rank's outcome before it delivers
// anything: only when all succeeded it calls on_meta(rank, range, meta) and on_data(first env,
// envs, floats) for each piece, in env order (a callback that throws is rank 0's failure; the
// rest is received and dropped). Returns, on rank 0, the failures (empty: all delivered).
std::vector<RankFailure> run_shares(
    const MpiRanks& ranks, int64_t n, uint64_t floats_per_env,
    const std::function<ShareResult(EnvRange)>& compute,
    const std::function<void(int, EnvRange, const std::string&)>& on_meta,
    const std::function<void(int64_t, int64_t, const float*)>& on_data);

// Throws std::runtime_error naming each failed rank, its range and its error, and that nothing
// was written.
[[noreturn]] void throw_rank_failures(const std::vector<RankFailure>& failures, int64_t n);

// A .npy written in pieces: the header (npy_header) at open, then the data in C order as it comes;
// close() checks that it all arrived. The path is the caller's (a temporary of an AtomicFileSet).
class NpyStream {
 public:
  NpyStream(const std::string& path, NpyDtype dtype, const std::vector<int64_t>& shape);
  ~NpyStream();
  NpyStream(const NpyStream&) = delete;
  NpyStream& operator=(const NpyStream&) = delete;
  void append(const void* data, uint64_t bytes);
  void close();

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  uint64_t left_ = 0;  // data bytes still to come
};

// Writes `text` to exactly `path` (a temporary); throws std::runtime_error naming it on failure.
void write_text_file(const std::string& path, const std::string& text);

// TEST ONLY: AEROBATCH_TEST_FAIL_RANK=K makes rank K's share throw (with AEROBATCH_TEST_FAIL_HARD=1
// it exits at once instead, as a killed process would). Unset, it does nothing.
void test_hook_fail_share(int rank);

// Runs `body` on the ranks of this job: alone it is called with one rank; under MPI each rank
// selects its GPU first. Ranks other than 0 exit 0 afterwards (rank 0's status is the job's).
void run_on_ranks(const std::function<void(const MpiRanks&)>& body);

}  // namespace aerobatch::cli
