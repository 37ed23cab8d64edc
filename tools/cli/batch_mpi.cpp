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

std::string describe_range(EnvRange r, int64_t n) {
  if (r.count == 0) return "no envs of " + std::to_string(n);
  return "envs " + std::to_string(r.first) + ".." + std::to_string(r.end() - 1) + " of " +
         std::to_string(n);
}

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

NpyStream::NpyStream(const std::string& path, NpyDtype dtype, const std::vector<int64_t>& shape)
    : path_(path) {
  const std::string header = npy_header(dtype, shape);
  left_ = npy_dtype_size(dtype);
  for (int64_t d : shape) left_ *= uint64_t(d);
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw std::runtime_error("cannot create " + path + ": " + std::strerror(errno));
  if (std::fwrite(header.data(), 1, header.size(), file_) != header.size())
    throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
}

NpyStream::~NpyStream() {
  if (file_) std::fclose(file_);
}

void NpyStream::append(const void* data, uint64_t bytes) {
  if (bytes > left_) throw std::logic_error("NpyStream: more data than the shape holds");
  if (bytes > 0 && std::fwrite(data, 1, size_t(bytes), file_) != size_t(bytes))
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
  left_ -= bytes;
}

void NpyStream::close() {
  if (left_ != 0) throw std::logic_error("NpyStream: " + path_ + " closed before all its data");
  std::FILE* f = file_;
  file_ = nullptr;
  const bool flushed = std::fflush(f) == 0;
  if (std::fclose(f) != 0 || !flushed)
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("could not write " + path);
}

void test_hook_fail_share(int rank) {
  const char* r = std::getenv("AEROBATCH_TEST_FAIL_RANK");
  if (!r || std::atoi(r) != rank) return;
  const char* hard = std::getenv("AEROBATCH_TEST_FAIL_HARD");
  if (hard && std::string(hard) == "1") std::_Exit(3);
  throw std::runtime_error("AEROBATCH_TEST_FAIL_RANK: rank " + std::to_string(rank) +
                           " fails (test hook)");
}

std::vector<RankFailure> run_shares(
    const MpiRanks& ranks, int64_t n, uint64_t floats_per_env,
    const std::function<ShareResult(EnvRange)>& compute,
    const std::function<void(int, EnvRange, const std::string&)>& on_meta,
    const std::function<void(int64_t, int64_t, const float*)>& on_data) {
  const int64_t piece = envs_per_piece(floats_per_env);
  const EnvRange mine = env_range(n, ranks.rank(), ranks.size());
  std::vector<RankFailure> failures;
  if (ranks.rank() != 0) {
    ShareResult res;
    std::string message;
    try {
      test_hook_fail_share(ranks.rank());
      res = compute(mine);
      if (res.data.size() != uint64_t(mine.count) * floats_per_env)
        throw std::logic_error("run_shares: a share of the wrong size");
      message = "ok\n" + res.meta;
    } catch (const std::exception& e) {
      message = std::string("failed\n") + e.what();
    }
    ranks.send(0, message);
    if (message.rfind("ok\n", 0) == 0)
      for (int64_t e = 0; e < mine.count; e += piece) {
        const int64_t k = std::min(piece, mine.count - e);
        ranks.send_bytes(0, res.data.data() + uint64_t(e) * floats_per_env,
                         uint64_t(k) * floats_per_env * sizeof(float));
      }
    return failures;
  }
  // rank 0: its own range, then every rank's outcome (each has computed its range by then), and
  // only when all succeeded the output: rank 0's range, then the others' in rank order
  ShareResult own;
  try {
    test_hook_fail_share(0);
    own = compute(mine);
    if (own.data.size() != uint64_t(mine.count) * floats_per_env)
      throw std::logic_error("run_shares: a share of the wrong size");
  } catch (const std::exception& e) {
    failures.push_back({0, mine, e.what()});
  }
  std::vector<std::string> metas(size_t(ranks.size()));
  std::vector<bool> sent(size_t(ranks.size()), false);
  for (int r = 1; r < ranks.size(); ++r) {
    const std::string message = ranks.receive(r);
    const size_t nl = message.find('\n');
    const std::string body = nl == std::string::npos ? message : message.substr(nl + 1);
    if (message.rfind("ok\n", 0) == 0) {
      sent[size_t(r)] = true;
      metas[size_t(r)] = body;
    } else {
      failures.push_back({r, env_range(n, r, ranks.size()), body});
    }
  }
  bool keep = failures.empty();
  const auto deliver = [&](const std::function<void()>& f) {
    if (!keep) return;
    try {
      f();
    } catch (const std::exception& e) {
      failures.push_back({0, mine, std::string("writing the output: ") + e.what()});
      keep = false;
    }
  };
  deliver([&] {
    on_meta(0, mine, own.meta);
    if (mine.count > 0) on_data(mine.first, mine.count, own.data.data());
  });
  own = ShareResult();
  std::vector<float> buffer;
  for (int r = 1; r < ranks.size(); ++r) {
    if (!sent[size_t(r)]) continue;
    const EnvRange range = env_range(n, r, ranks.size());
    deliver([&] { on_meta(r, range, metas[size_t(r)]); });
    for (int64_t e = 0; e < range.count; e += piece) {
      const int64_t k = std::min(piece, range.count - e);
      buffer.resize(size_t(uint64_t(k) * floats_per_env));
      ranks.receive_bytes(r, buffer.data(), buffer.size() * sizeof(float));
      deliver([&] { on_data(range.first + e, k, buffer.data()); });
    }
  }
  return failures;
}

void throw_rank_failures(const std::vector<RankFailure>& failures, int64_t n) {
  std::string what;
  for (const RankFailure& f : failures)
    what += (what.empty() ? "" : "; ") + std::string("rank ") + std::to_string(f.rank) +
            " failed on " + describe_range(f.range, n) + " (" + f.what + ")";
  throw std::runtime_error(what + "; nothing was written");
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
