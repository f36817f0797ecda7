#include "progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>

#include "cli_common.h"

namespace lostplot::cli {
namespace {

// "12 s", "3 min 05 s", "1 h 02 min".
std::string FormatDuration(double s) {
  char b[48];
  if (!(s >= 0.0) || !std::isfinite(s)) return "?";
  const long long t = static_cast<long long>(std::llround(s));
  if (t < 60) {
    std::snprintf(b, sizeof(b), "%lld s", t);
  } else if (t < 3600) {
    std::snprintf(b, sizeof(b), "%lld min %02lld s", t / 60, t % 60);
  } else {
    std::snprintf(b, sizeof(b), "%lld h %02lld min", t / 3600, (t % 3600) / 60);
  }
  return b;
}

// Units as counted: "3/10 files", or "2.5/10 files" when fractional.
std::string FormatCount(double v) {
  char b[48];
  if (std::fabs(v - std::round(v)) < 1e-9 || v >= 100.0) {
    std::snprintf(b, sizeof(b), "%.0f", std::floor(v + 1e-9));
  } else {
    std::snprintf(b, sizeof(b), "%.1f", v);
  }
  return b;
}

}  // namespace

Progress::Progress(std::string label, double total, std::string unit)
    : label_(std::move(label)),
      total_(total > 0.0 ? total : 0.0),
      unit_(std::move(unit)),
      enabled_(Enabled()),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { Finish(); }

bool Progress::Enabled() {
  const char* force = std::getenv("LOSTPLOT_PROGRESS");
  if (force != nullptr && std::strcmp(force, "always") == 0) return true;
  if (force != nullptr && std::strcmp(force, "never") == 0) return false;
  if (GlobalVerbosity().quiet) return false;
  const char* ci = std::getenv("CI");
  if (ci != nullptr && ci[0] != '\0') return false;
  const char* term = std::getenv("TERM");
  if (term != nullptr && std::strcmp(term, "dumb") == 0) return false;
  return isatty(STDERR_FILENO) == 1;
}

std::string Progress::FormatLine(std::string_view label, double done,
                                 double total, std::string_view unit,
                                 std::string_view item, double elapsed_s) {
  std::string line(label);
  line += ": ";
  line += FormatCount(done);
  if (total > 0.0) {
    line += "/" + FormatCount(total);
  }
  if (!unit.empty()) {
    line += " ";
    line += unit;
  }
  if (total > 0.0) {
    char b[32];
    const double fraction = std::min(1.0, std::max(0.0, done / total));
    std::snprintf(b, sizeof(b), " (%.0f %%)", 100.0 * fraction);
    line += b;
  }
  if (!item.empty()) {
    line += " ";
    line += item;
  }
  line += ", " + FormatDuration(elapsed_s);
  if (total > 0.0 && done > 0.0 && done < total && elapsed_s >= 0.5) {
    line += ", ETA " + FormatDuration(elapsed_s * (total - done) / done);
  }
  return line;
}

void Progress::Update(double done, std::string_view item) {
  done_ = done;
  if (!item.empty()) item_ = std::string(item);
  Draw(false);
}

void Progress::Draw(bool force) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (!force && drawn_ && now - last_draw_ < std::chrono::milliseconds(100)) {
    return;
  }
  last_draw_ = now;
  const double elapsed_s = std::chrono::duration<double>(now - start_).count();
  const std::string line =
      FormatLine(label_, done_, total_, unit_, item_, elapsed_s);
  // Carriage return, the line, then clear to the end of the line.
  std::fprintf(stderr, "\r%s\x1b[K", line.c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void Progress::Finish() {
  if (enabled_ && drawn_) {
    std::fputs("\r\x1b[K", stderr);
    std::fflush(stderr);
  }
  enabled_ = false;
}

}  // namespace lostplot::cli
