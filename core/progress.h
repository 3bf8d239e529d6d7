// The progress reporter of long work (`calica sim`, `calica train`,
// `calica validate`): with stderr on a terminal, a bar redrawn in
// place with the count, rate and ETA; otherwise plain lines through calica's
// logger (core/log.h, so only with --verbose) at every ~10 % of the total, at
// the end and at least every `line_every_s` seconds; nothing when disabled.
// Thread-safe.
#pragma once

#include <chrono>
#include <mutex>
#include <string>

namespace calica {

class ProgressReporter {
 public:
  // `label` starts each line ("calica sim city"); `unit` names what is
  // counted ("frames"); `total` > 0 units make the whole run.
  ProgressReporter(std::string label, int total, std::string unit = "frames", bool enabled = true,
                   double line_every_s = 10.0);

  // `done` units finished so far (0..total); `note` (e.g. the scenario) is
  // shown beside the count.
  void Update(int done, const std::string& note = "");
  // One more unit finished.
  void Step(const std::string& note = "");
  // A resumed run: `done` units were finished before this process started;
  // the rate and ETA count only the units done since.
  void Resume(int done);
  // stderr is a terminal: the bar is drawn in place (a caller printing its
  // own lines ends the bar's line first).
  bool on_terminal() const { return enabled_ && tty_; }

 private:
  using Clock = std::chrono::steady_clock;
  // With mutex_ held: the bar, or a plain line when one is due.
  void Report(const std::string& note);
  void Bar(int done, double rate, double eta, const std::string& note) const;

  std::mutex mutex_;
  std::string label_, unit_;
  int total_ = 0, done_ = 0, resumed_ = 0;
  bool enabled_ = true, tty_ = false;
  double line_every_s_ = 10.0;
  Clock::time_point start_, last_line_;
};

}  // namespace calica
