#include "tools/cli/sweep_progress.h"

#include <unistd.h>

#include <string>

namespace aerobatch::cli {

namespace {

std::string duration(double s) {
  char buf[32];
  if (s < 60.0)
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  else if (s < 3600.0)
    std::snprintf(buf, sizeof buf, "%dm%02ds", int(s / 60.0), int(s) % 60);
  else
    std::snprintf(buf, sizeof buf, "%dh%02dm", int(s / 3600.0), int(s / 60.0) % 60);
  return buf;
}

}  // namespace

bool progress_wanted(bool progress_flag, bool quiet) {
  if (quiet) return false;
  return progress_flag || isatty(STDERR_FILENO) == 1;
}

SweepProgress::SweepProgress(bool enabled, int64_t cells, int64_t runs, std::FILE* out)
    : enabled_(enabled && cells > 0),
      cells_(cells),
      runs_(runs),
      out_(out),
      start_(std::chrono::steady_clock::now()) {
  if (enabled_) draw();
}

SweepProgress::~SweepProgress() { finish(); }

void SweepProgress::cell_done(int64_t runs) {
  ++cells_done_;
  runs_done_ += runs;
  if (enabled_) draw();
}

void SweepProgress::clear() {
  if (!open_) return;
  std::fprintf(out_, "\r%*s\r", 100, "");
  std::fflush(out_);
  open_ = false;
}

void SweepProgress::finish() {
  if (!open_) return;
  std::fputc('\n', out_);
  std::fflush(out_);
  open_ = false;
}

void SweepProgress::draw() {
  constexpr int kWidth = 24;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double frac = runs_ > 0 ? double(runs_done_) / double(runs_) : 0.0;
  std::string bar(size_t(kWidth), ' ');
  for (int i = 0; i < int(frac * kWidth + 0.5) && i < kWidth; ++i) bar[size_t(i)] = '#';
  const std::string eta =
      runs_done_ > 0 ? duration(elapsed / double(runs_done_) * double(runs_ - runs_done_)) : "?";
  std::fprintf(out_, "\r[%s] cells %lld/%lld, runs %lld/%lld, %s elapsed, ETA %s  ", bar.c_str(),
               static_cast<long long>(cells_done_), static_cast<long long>(cells_),
               static_cast<long long>(runs_done_), static_cast<long long>(runs_),
               duration(elapsed).c_str(), eta.c_str());
  std::fflush(out_);
  open_ = true;
}

}  // namespace aerobatch::cli
