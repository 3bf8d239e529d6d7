#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <utility>

#include "core/log.h"

namespace calica {

ProgressReporter::ProgressReporter(std::string label, int total, std::string unit, bool enabled, double line_every_s)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(std::max(0, total)),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      line_every_s_(line_every_s),
      start_(Clock::now()),
      last_line_(start_) {}

void ProgressReporter::Step(const std::string& note) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = std::min(done_ + 1, total_);
  Report(note);
}

void ProgressReporter::Update(int done, const std::string& note) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = std::clamp(done, 0, total_);
  Report(note);
}

void ProgressReporter::Resume(int done) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = resumed_ = std::clamp(done, 0, total_);
  start_ = last_line_ = Clock::now();
}

void ProgressReporter::Report(const std::string& note) {
  if (!enabled_) return;
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const double rate = elapsed > 0 ? (done_ - resumed_) / elapsed : 0.0;
  const double eta = rate > 0 ? (total_ - done_) / rate : 0.0;
  if (tty_) return Bar(done_, rate, eta, note);
  const int step = std::max(1, total_ / 10);
  const double since_line = std::chrono::duration<double>(Clock::now() - last_line_).count();
  if (done_ != total_ && done_ % step != 0 && since_line <= line_every_s_) return;
  char line[256];
  std::snprintf(line, sizeof(line), "%d/%d %s%s%s%s, %.2f %s/s, ETA %.0f s", done_, total_, unit_.c_str(),
                note.empty() ? "" : " (", note.c_str(), note.empty() ? "" : ")", rate, unit_.c_str(), eta);
  Log(LogLevel::kInfo, label_, line);
  last_line_ = Clock::now();
}

void ProgressReporter::Bar(int done, double rate, double eta, const std::string& note) const {
  const int width = 30, filled = total_ > 0 ? width * done / total_ : width;
  std::fprintf(stderr, "\r%s [%s%s] %d/%d %s  %.2f %s/s  ETA %.0f s  %-24s", label_.c_str(),
               std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), done, total_,
               unit_.c_str(), rate, unit_.c_str(), eta, note.c_str());
  if (done == total_) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace calica
