#include "tools/cli/batch_mpi.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace aerobatch::cli {

namespace {

constexpr uint64_t kPieceBytes = uint64_t(64) << 20;
constexpr uint64_t kChunkBytes = uint64_t(256) << 20;

int64_t envs_per_piece(uint64_t floats_per_env) {
  const uint64_t bytes = std::max<uint64_t>(1, floats_per_env * sizeof(float));
  return int64_t(std::max<uint64_t>(1, kPieceBytes / bytes));
}

}  // namespace

EnvRange env_range(int64_t n, int rank, int size) {
  const auto edge = [&](int r) { return (n * int64_t(r) + int64_t(size) - 1) / int64_t(size); };
  EnvRange range;
  range.first = edge(rank);
  range.count = edge(rank + 1) - range.first;
  return range;
}

std::string describe_range(EnvRange r, int64_t n) { return describe_ranges({r}, n); }

std::optional<std::string> agree_on_inputs(const MpiRanks& ranks,
                                           const std::function<std::string()>& check) {
  if (ranks.rank() == 0) {
    std::string message;
    try {
      message = "go\n" + check();
    } catch (...) {
      std::string stop = "stop\n";
      ranks.broadcast(stop);
      throw;
    }
    ranks.broadcast(message);
    return message.substr(3);
  }
  std::string message;
  ranks.broadcast(message);
  if (message.rfind("go\n", 0) != 0) return std::nullopt;
  return message.substr(3);
}

std::string describe_ranges(const std::vector<EnvRange>& ranges, int64_t n) {
  // adjacent ranges (the chunks of one share) read as one
  std::vector<EnvRange> merged;
  for (const EnvRange& r : ranges) {
    if (r.count == 0) continue;
    if (!merged.empty() && merged.back().end() == r.first)
      merged.back().count += r.count;
    else
      merged.push_back(r);
  }
  if (merged.empty()) return "no envs of " + std::to_string(n);
  std::string text;
  for (const EnvRange& r : merged)
    text += (text.empty() ? "envs " : ", ") + std::to_string(r.first) + ".." +
            std::to_string(r.end() - 1);
  return text + " of " + std::to_string(n);
}

std::vector<std::vector<EnvRange>> chunk_plan(const std::vector<EnvRange>& todo, int ranks,
                                              uint64_t floats_per_env) {
  int64_t total = 0;
  for (const EnvRange& r : todo) total += r.count;
  const int64_t share = (total + ranks - 1) / ranks;
  const uint64_t env_bytes = std::max<uint64_t>(1, floats_per_env * sizeof(float));
  const int64_t by_bytes = int64_t(std::max<uint64_t>(1, kChunkBytes / env_bytes));
  const int64_t chunk = std::max<int64_t>(1, std::min((share + 3) / 4, by_bytes));
  std::vector<std::vector<EnvRange>> plan(static_cast<size_t>(ranks));
  // walk the todo list once: rank r's share is todo positions [ceil(r T / R), ceil((r+1) T / R))
  size_t range = 0;
  int64_t used = 0;  // envs of todo[range] given out
  for (int r = 0; r < ranks; ++r) {
    const EnvRange share_r = env_range(total, r, ranks);
    int64_t left = share_r.count;
    while (left > 0) {
      const EnvRange& t = todo[range];
      const int64_t k = std::min({chunk, left, t.count - used});
      plan[size_t(r)].push_back({t.first + used, k});
      used += k;
      left -= k;
      if (used == t.count) {
        ++range;
        used = 0;
      }
    }
  }
  return plan;
}

std::string encode_ranges(const std::vector<EnvRange>& ranges) {
  std::string text;
  for (const EnvRange& r : ranges)
    text += std::to_string(r.first) + " " + std::to_string(r.count) + "\n";
  return text;
}

std::vector<EnvRange> decode_ranges(const std::string& text) {
  std::vector<EnvRange> ranges;
  for (size_t pos = 0; pos < text.size();) {
    const size_t eol = text.find('\n', pos);
    const std::string line = text.substr(pos, eol - pos);
    const size_t sp = line.find(' ');
    ranges.push_back({std::stoll(line.substr(0, sp)), std::stoll(line.substr(sp + 1))});
    pos = eol == std::string::npos ? text.size() : eol + 1;
  }
  return ranges;
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("could not write " + path);
}

void test_hook_fail_chunk(int rank, int chunks_done) {
  const char* r = std::getenv("AEROBATCH_TEST_FAIL_RANK");
  if (!r || std::atoi(r) != rank) return;
  const char* hard = std::getenv("AEROBATCH_TEST_FAIL_HARD");
  if (hard && std::string(hard) == "1") {
    if (chunks_done == 1) std::_Exit(3);
    return;
  }
  if (chunks_done == 0)
    throw std::runtime_error("AEROBATCH_TEST_FAIL_RANK: rank " + std::to_string(rank) +
                             " fails (test hook)");
}

std::vector<RankFailure> run_chunks(
    const MpiRanks& ranks, const std::vector<EnvRange>& todo, uint64_t floats_per_env,
    const std::function<ShareResult(EnvRange)>& compute,
    const std::function<void(EnvRange, const ShareResult&)>& store) {
  const int64_t piece = envs_per_piece(floats_per_env);
  const std::vector<std::vector<EnvRange>> plan = chunk_plan(todo, ranks.size(), floats_per_env);
  size_t rounds = 0;
  for (const std::vector<EnvRange>& p : plan) rounds = std::max(rounds, p.size());
  const int me = ranks.rank();
  const std::vector<EnvRange>& mine = plan[size_t(me)];
  // a chunk computed here, or the exception's text
  const auto compute_chunk = [&](size_t k, ShareResult& res) -> std::string {
    try {
      test_hook_fail_chunk(me, int(k));
      res = compute(mine[k]);
      if (res.data.size() != uint64_t(mine[k].count) * floats_per_env)
        throw std::logic_error("run_chunks: a chunk of the wrong size");
      return std::string();
    } catch (const std::exception& e) {
      const std::string what = e.what();
      return what.empty() ? "(no message)" : what;
    }
  };
  std::vector<bool> failed(size_t(ranks.size()), false);
  std::vector<RankFailure> failures;
  const auto fail = [&](int r, size_t k, const std::string& what) {
    failed[size_t(r)] = true;
    failures.push_back(
        {r, std::vector<EnvRange>(plan[size_t(r)].begin() + int64_t(k), plan[size_t(r)].end()),
         what});
  };
  for (size_t k = 0; k < rounds; ++k) {
    const bool mine_now = k < mine.size() && !failed[size_t(me)];
    if (me != 0) {
      if (mine_now) {
        ShareResult res;
        const std::string error = compute_chunk(k, res);
        ranks.send(0, error.empty() ? "ok\n" + res.meta : "failed\n" + error);
        if (!error.empty()) failed[size_t(me)] = true;
        for (int64_t e = 0; error.empty() && e < mine[k].count; e += piece) {
          const int64_t n = std::min(piece, mine[k].count - e);
          ranks.send_bytes(0, res.data.data() + uint64_t(e) * floats_per_env,
                           uint64_t(n) * floats_per_env * sizeof(float));
        }
      }
      std::string go;
      ranks.broadcast(go);
      if (go != "go") return failures;
      continue;
    }
    // rank 0: its own chunk, then each other rank's in rank order
    std::string store_error;
    const auto keep = [&](EnvRange r, const ShareResult& res) {
      if (!store_error.empty()) return;
      try {
        store(r, res);
      } catch (const std::exception& e) {
        store_error = e.what();
      }
    };
    if (mine_now) {
      ShareResult res;
      const std::string error = compute_chunk(k, res);
      if (error.empty())
        keep(mine[k], res);
      else
        fail(0, k, error);
    }
    for (int r = 1; r < ranks.size(); ++r) {
      if (k >= plan[size_t(r)].size() || failed[size_t(r)]) continue;
      const EnvRange chunk = plan[size_t(r)][k];
      const std::string message = ranks.receive(r);
      const size_t nl = message.find('\n');
      const std::string body = nl == std::string::npos ? message : message.substr(nl + 1);
      if (message.rfind("ok\n", 0) != 0) {
        fail(r, k, body);
        continue;
      }
      ShareResult res;
      res.meta = body;
      res.data.resize(size_t(uint64_t(chunk.count) * floats_per_env));
      for (int64_t e = 0; e < chunk.count; e += piece) {
        const int64_t n = std::min(piece, chunk.count - e);
        ranks.receive_bytes(r, res.data.data() + uint64_t(e) * floats_per_env,
                            uint64_t(n) * floats_per_env * sizeof(float));
      }
      keep(chunk, res);
    }
    std::string go = store_error.empty() ? "go" : "stop";
    ranks.broadcast(go);
    if (!store_error.empty()) throw std::runtime_error(store_error);
  }
  return failures;
}

void throw_rank_failures(const std::vector<RankFailure>& failures, int64_t n, int64_t kept,
                         const std::string& kept_in) {
  std::string what;
  int64_t lost = 0;
  for (const RankFailure& f : failures) {
    for (const EnvRange& r : f.lost) lost += r.count;
    what += (what.empty() ? "" : "; ") + std::string("rank ") + std::to_string(f.rank) +
            " failed on " + describe_ranges(f.lost, n) + " (" + f.what + ")";
  }
  // nothing stored: no partial output exists (its files come with the first chunk)
  if (kept == 0) throw std::runtime_error(what + "; nothing was written");
  throw std::runtime_error(what + "; the " + std::to_string(kept) + " envs computed are kept in " +
                           kept_in + ": run the same command with --resume to compute the " +
                           std::to_string(lost) + " missing");
}

void run_on_ranks(const std::function<void(const MpiRanks&)>& body) {
  bool worker = false;
  {
    MpiRanks ranks;
    if (ranks.mpi()) ranks.select_local_device();
    worker = ranks.rank() != 0;
    body(ranks);
  }
  // A rank other than 0 exits 0 even when its share failed: rank 0 reports every failure (a rank
  // exiting non-zero makes mpirun end the job before rank 0 could write the report).
  if (worker) std::exit(0);
}

}  // namespace aerobatch::cli
