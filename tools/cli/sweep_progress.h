// A one-line progress bar on stderr for long sweeps: cells done / total, runs done / total,
// elapsed time and the ETA from the runs' rate so far. Only on stderr (stdout keeps the table),
// redrawn in place with '\r', finished with a newline.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>

namespace aerobatch::cli {

class SweepProgress {
 public:
  // Draws nothing unless `enabled`; see progress_wanted.
  SweepProgress(bool enabled, int64_t cells, int64_t runs, std::FILE* out = stderr);
  ~SweepProgress();
  SweepProgress(const SweepProgress&) = delete;
  SweepProgress& operator=(const SweepProgress&) = delete;

  void cell_done(int64_t runs);
  // Clears the bar's line so that a line can be printed on stdout (to the same terminal); the
  // next cell_done draws it again.
  void clear();
  void finish();  // ends the line (the destructor does it too)

 private:
  void draw();
  bool enabled_, open_ = false;
  int64_t cells_, runs_, cells_done_ = 0, runs_done_ = 0;
  std::FILE* out_;
  std::chrono::steady_clock::time_point start_;
};

// --progress forces it, --quiet forbids it, otherwise it shows when stderr is a terminal.
bool progress_wanted(bool progress_flag, bool quiet);

}  // namespace aerobatch::cli
