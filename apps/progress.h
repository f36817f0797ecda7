// Progress on long work for the subcommands of the lostplot executable.
//
// A Progress draws one self-overwriting line on stderr ("report: 3/10 files
// (30 %) flight.csv, 12 s, ETA 28 s") while work goes on, and clears it when
// it is finished or destroyed. It draws only when stderr is a terminal, the
// user did not pass --quiet and the environment variable CI is unset or
// empty, so pipes, logs and CI stay quiet. LOSTPLOT_PROGRESS=always forces
// it on (for tests), LOSTPLOT_PROGRESS=never off. Updates are throttled to
// ten a second, so calling Update per sample costs a clock read.
//
// Usage, in a subcommand:
//   Progress progress("calibrate", inputs.size(), "files");
//   for (...) { progress.Update(i, path); ...; }
//   progress.Finish();
//
// Not thread-safe; use one per command, from one thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

namespace lostplot::cli {

class Progress {
 public:
  // `label` starts the line (the subcommand's name); `total` is the amount
  // of work in `unit`s (files, runs, samples), > 0; 0 means unknown (then no
  // percentage and no ETA are shown).
  Progress(std::string label, double total, std::string unit);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Reports that `done` units (0..total, may be fractional) are finished and
  // that `item` (a file name, a run; may be empty to keep the last one) is
  // being worked on. Draws at most every 0.1 s.
  void Update(double done, std::string_view item = {});

  // Clears the line. Later updates draw nothing.
  void Finish();

  // Whether progress lines are drawn in this process (terminal, no --quiet,
  // no CI, or LOSTPLOT_PROGRESS).
  static bool Enabled();

  // The text of one progress line (without terminal control characters),
  // for tests: `elapsed_s` since the start, "ETA" from the rate so far.
  static std::string FormatLine(std::string_view label, double done,
                                double total, std::string_view unit,
                                std::string_view item, double elapsed_s);

 private:
  void Draw(bool force);

  std::string label_;
  double total_ = 0.0;
  std::string unit_;
  std::string item_;
  double done_ = 0.0;
  bool enabled_ = false;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace lostplot::cli
