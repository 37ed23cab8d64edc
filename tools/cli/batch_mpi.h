// Batched commands on MPI (`mpirun -np R aerobatch worlds|render|track ...`): the envs to compute
// (all N, or those a partial output is missing, partial_output.h) split into R contiguous shares
// in env order, each share cut into chunks; in round k every rank computes its chunk k as one
// batch (an env's result depends on its index only, never on the batch it is in) and rank 0
// stores them as they arrive. Rank 0 alone reads inputs and writes outputs.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <vector>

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

// What a rank computed for a chunk: `meta` (any text) and `count * floats_per_env` floats.
struct ShareResult {
  std::string meta;
  std::vector<float> data;
};

// "envs 2..3, 7..7 of 10" ("no envs of 10" when empty).
std::string describe_ranges(const std::vector<EnvRange>& ranges, int64_t n);

// The chunks of every rank: `todo` (disjoint ranges in env order, T envs in all) as R contiguous
// shares of ceil-split sizes, each cut into chunks of at most max(1, min(ceil(share / 4),
// 256 MiB of floats)) envs that never straddle two ranges of `todo`. The same on every rank.
std::vector<std::vector<EnvRange>> chunk_plan(const std::vector<EnvRange>& todo, int ranks,
                                              uint64_t floats_per_env);

struct RankFailure {
  int rank = 0;
  std::vector<EnvRange> lost;  // its chunks not delivered
  std::string what;
};

// Every rank calls it with the same `todo`. Round k: each rank computes its chunk k (compute);
// the others send it to rank 0 (the meta, or the exception's text; then the data in env-aligned
// pieces of at most 64 MiB); rank 0 stores its own and then each other rank's, in rank order
// (store), and tells every rank whether to go on. A rank whose chunk failed computes nothing
// more; the others go on. When `store` throws (rank 0 cannot write), every rank stops and rank 0
// rethrows. Returns, on rank 0, the failures (empty: every chunk stored).
std::vector<RankFailure> run_chunks(const MpiRanks& ranks, const std::vector<EnvRange>& todo,
                                    uint64_t floats_per_env,
                                    const std::function<ShareResult(EnvRange)>& compute,
                                    const std::function<void(EnvRange, const ShareResult&)>& store);

// Ranges as text ("first count" pairs) for the broadcast of a todo list, and back.
std::string encode_ranges(const std::vector<EnvRange>& ranges);
std::vector<EnvRange> decode_ranges(const std::string& text);

// Throws std::runtime_error naming each failed rank, its lost envs and its error, what is kept
// in `kept_in` (`kept` of `n` envs) and that --resume completes it; with nothing kept, that
// nothing was written.
[[noreturn]] void throw_rank_failures(const std::vector<RankFailure>& failures, int64_t n,
                                      int64_t kept, const std::string& kept_in);

// Writes `text` to exactly `path` (a temporary); throws std::runtime_error naming it on failure.
void write_text_file(const std::string& path, const std::string& text);

// TEST ONLY: AEROBATCH_TEST_FAIL_RANK=K makes rank K's first chunk throw (with
// AEROBATCH_TEST_FAIL_HARD=1 it exits at once before its second chunk instead, as a killed process
// would). Unset, it does nothing.
void test_hook_fail_chunk(int rank, int chunks_done);

// Runs `body` on the ranks of this job: alone it is called with one rank; under MPI each rank
// selects its GPU first. Ranks other than 0 exit 0 afterwards (rank 0's status is the job's).
void run_on_ranks(const std::function<void(const MpiRanks&)>& body);

}  // namespace aerobatch::cli
