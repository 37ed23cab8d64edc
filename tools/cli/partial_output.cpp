#include "tools/cli/partial_output.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <system_error>

#include "host/error.h"

#ifndef _WIN32
#include <unistd.h>
#endif

namespace aerobatch::cli {

namespace fs = std::filesystem;

namespace {

constexpr const char* kFormat = "aerobatch.partial/1";

[[noreturn]] void io_error(const std::string& what, const std::string& path) {
  throw std::runtime_error(what + " " + aerobatch::quoted(path) + ": " + std::strerror(errno));
}

bool exists(const std::string& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

// Makes sure what was written to `f` is on disk before a line says so (a killed process loses
// nothing flushed; syncing also covers a machine that goes down).
void flush_and_sync(std::FILE* f, const std::string& path) {
  if (std::fflush(f) != 0) io_error("cannot write", path);
#ifndef _WIN32
  if (fsync(fileno(f)) != 0) io_error("cannot sync", path);
#endif
}

void seek(std::FILE* f, uint64_t offset, const std::string& path) {
#ifdef _WIN32
  if (_fseeki64(f, int64_t(offset), SEEK_SET) != 0) io_error("cannot seek in", path);
#else
  if (fseeko(f, off_t(offset), SEEK_SET) != 0) io_error("cannot seek in", path);
#endif
}

}  // namespace

std::string fnv1a_hex(const std::string& bytes) {
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
  return text;
}

PartialOutput::PartialOutput(const std::string& out, const std::string& out_field,
                             const std::string& header, int64_t envs, uint64_t floats_per_env,
                             const std::string& inputs, bool resume)
    : data_path_(out + ".partial"),
      log_path_(out + ".partial.jsonl"),
      header_bytes_(header.size()),
      floats_per_env_(floats_per_env),
      envs_(envs) {
  const uint64_t total = header_bytes_ + uint64_t(envs) * floats_per_env * sizeof(float);
  const nlohmann::json manifest = {{"format", kFormat},
                                   {"inputs", inputs},
                                   {"envs", envs},
                                   {"floats_per_env", floats_per_env},
                                   {"header_bytes", header_bytes_}};
  const bool have_data = exists(data_path_), have_log = exists(log_path_);
  header_ = header;
  manifest_ = manifest.dump();
  if (!have_data && !have_log) return;  // fresh: the first store() creates the files
  {
    if (!resume)
      throw InputError(out_field, aerobatch::quoted(out),
                       "a path without an interrupted run's " + aerobatch::quoted(log_path_) +
                           ": pass --resume to complete that run, or remove " +
                           aerobatch::quoted(data_path_) + " and " + aerobatch::quoted(log_path_));
    const std::string allowed_damaged =
        "an intact partial output (" + aerobatch::quoted(data_path_) + " of " +
        std::to_string(total) + " bytes and " + aerobatch::quoted(log_path_) +
        "); remove both to start again";
    if (!have_data || !have_log)
      throw InputError("--resume", aerobatch::quoted(out), allowed_damaged);
    std::error_code ec;
    if (fs::file_size(data_path_, ec) != total || ec)
      throw InputError("--resume", aerobatch::quoted(data_path_), allowed_damaged);
    std::ifstream log(log_path_);
    std::vector<std::string> lines;
    for (std::string line; std::getline(log, line);) lines.push_back(line);
    nlohmann::json first;
    try {
      first = lines.empty() ? nlohmann::json() : nlohmann::json::parse(lines[0]);
    } catch (const std::exception&) {
    }
    if (!first.is_object() || first.value("format", "") != kFormat)
      throw InputError("--resume", aerobatch::quoted(log_path_), allowed_damaged);
    if (first != manifest) {
      const std::string made_by = first.value("inputs", std::string("?"));
      throw InputError("--resume", aerobatch::quoted(out),
                       "the inputs of the interrupted run (" + made_by +
                           "), with the same sizes; remove " + aerobatch::quoted(data_path_) +
                           " and " + aerobatch::quoted(log_path_) + " to start again with these");
    }
    for (size_t i = 1; i < lines.size(); ++i) {
      Stored s;
      try {
        const nlohmann::json j = nlohmann::json::parse(lines[i]);
        s.range.first = j.at("first").get<int64_t>();
        s.range.count = j.at("count").get<int64_t>();
        s.meta = j.at("meta").get<std::string>();
      } catch (const std::exception&) {
        // a line cut short when the process was killed: its range is simply not stored
        if (i + 1 == lines.size()) break;
        throw InputError("--resume", aerobatch::quoted(log_path_), allowed_damaged);
      }
      const bool inside = s.range.first >= 0 && s.range.count > 0 && s.range.end() <= envs;
      const bool overlaps = std::any_of(stored_.begin(), stored_.end(), [&](const Stored& o) {
        return s.range.first < o.range.end() && o.range.first < s.range.end();
      });
      if (!inside || overlaps)
        throw InputError("--resume", aerobatch::quoted(log_path_), allowed_damaged);
      stored_.push_back(std::move(s));
    }
    // the header must be the one this command writes
    std::FILE* f = std::fopen(data_path_.c_str(), "rb");
    if (!f) io_error("cannot open", data_path_);
    std::string seen(header.size(), '\0');
    const bool read_ok = std::fread(&seen[0], 1, seen.size(), f) == seen.size();
    std::fclose(f);
    if (!read_ok || seen != header)
      throw InputError("--resume", aerobatch::quoted(data_path_), allowed_damaged);
    // rewrite the log without a cut line, so that appending continues on a line of its own
    const std::string tmp = log_path_ + ".tmp";
    {
      std::ofstream clean(tmp);
      clean << manifest.dump() << "\n";
      for (const Stored& s : stored_)
        clean << nlohmann::json{{"first", s.range.first},
                                {"count", s.range.count},
                                {"meta", s.meta}}
                     .dump()
              << "\n";
      clean.close();
      if (!clean || std::rename(tmp.c_str(), log_path_.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw std::runtime_error("cannot rewrite " + aerobatch::quoted(log_path_));
      }
    }
  }
  data_ = std::fopen(data_path_.c_str(), "r+b");
  if (!data_) io_error("cannot open", data_path_);
}

void PartialOutput::create_files() {
  // the data file at its full size (sparse where the file system allows), then the log
  const uint64_t total = header_bytes_ + uint64_t(envs_) * floats_per_env_ * sizeof(float);
  {
    std::FILE* f = std::fopen(data_path_.c_str(), "wb");
    if (!f) io_error("cannot create", data_path_);
    const bool ok = std::fwrite(header_.data(), 1, header_.size(), f) == header_.size();
    if (std::fclose(f) != 0 || !ok) io_error("cannot write", data_path_);
    std::error_code ec;
    fs::resize_file(data_path_, total, ec);
    if (ec) {
      std::remove(data_path_.c_str());
      throw std::runtime_error("cannot size " + aerobatch::quoted(data_path_) + ": " +
                               ec.message());
    }
  }
  std::ofstream log(log_path_);
  log << manifest_ << "\n";
  log.close();
  if (!log) {
    std::remove(data_path_.c_str());
    std::remove(log_path_.c_str());
    throw std::runtime_error("cannot write " + aerobatch::quoted(log_path_));
  }
  data_ = std::fopen(data_path_.c_str(), "r+b");
  if (!data_) io_error("cannot open", data_path_);
}

PartialOutput::~PartialOutput() {
  if (data_) std::fclose(data_);
}

std::vector<EnvRange> PartialOutput::missing() const {
  std::vector<EnvRange> have;
  for (const Stored& s : stored_) have.push_back(s.range);
  std::sort(have.begin(), have.end(),
            [](const EnvRange& a, const EnvRange& b) { return a.first < b.first; });
  std::vector<EnvRange> gaps;
  int64_t at = 0;
  for (const EnvRange& r : have) {
    if (r.first > at) gaps.push_back({at, r.first - at});
    at = r.end();
  }
  if (at < envs_) gaps.push_back({at, envs_ - at});
  return gaps;
}

int64_t PartialOutput::stored_envs() const {
  int64_t n = 0;
  for (const Stored& s : stored_) n += s.range.count;
  return n;
}

std::vector<PartialOutput::Stored> PartialOutput::stored() const {
  std::vector<Stored> sorted = stored_;
  std::sort(sorted.begin(), sorted.end(),
            [](const Stored& a, const Stored& b) { return a.range.first < b.range.first; });
  return sorted;
}

void PartialOutput::store(EnvRange range, const std::string& meta, const float* data) {
  if (closed_) throw std::logic_error("PartialOutput::store after close_data");
  if (!data_) create_files();
  const uint64_t offset = header_bytes_ + uint64_t(range.first) * floats_per_env_ * sizeof(float);
  const uint64_t bytes = uint64_t(range.count) * floats_per_env_ * sizeof(float);
  seek(data_, offset, data_path_);
  if (bytes > 0 && std::fwrite(data, 1, size_t(bytes), data_) != size_t(bytes))
    io_error("cannot write", data_path_);
  flush_and_sync(data_, data_path_);
  append_line(
      nlohmann::json{{"first", range.first}, {"count", range.count}, {"meta", meta}}.dump());
  stored_.push_back({range, meta});
}

void PartialOutput::append_line(const std::string& line) {
  std::FILE* f = std::fopen(log_path_.c_str(), "ab");
  if (!f) io_error("cannot open", log_path_);
  const std::string text = line + "\n";
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (!ok) {
    std::fclose(f);
    io_error("cannot write", log_path_);
  }
  flush_and_sync(f, log_path_);
  if (std::fclose(f) != 0) io_error("cannot write", log_path_);
}

void PartialOutput::read(EnvRange range, float* data) const {
  std::FILE* f = std::fopen(data_path_.c_str(), "rb");
  if (!f) io_error("cannot open", data_path_);
  const uint64_t bytes = uint64_t(range.count) * floats_per_env_ * sizeof(float);
  seek(f, header_bytes_ + uint64_t(range.first) * floats_per_env_ * sizeof(float), data_path_);
  const bool ok = bytes == 0 || std::fread(data, 1, size_t(bytes), f) == size_t(bytes);
  std::fclose(f);
  if (!ok) io_error("cannot read", data_path_);
}

void PartialOutput::close_data() {
  closed_ = true;
  if (!data_) return;
  std::FILE* f = data_;
  data_ = nullptr;
  if (std::fclose(f) != 0) io_error("cannot write", data_path_);
}

void PartialOutput::remove() {
  close_data();
  std::remove(data_path_.c_str());
  std::remove(log_path_.c_str());
}

}  // namespace aerobatch::cli
