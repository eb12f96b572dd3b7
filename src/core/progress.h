#pragma once
// A progress bar with ETA on standard error for long work (render, simulate, build). On a terminal the
// bar ends in a "STAGE: done in N s" line. Off a terminal (logs, pipes, tests) a stage of 2 s or more
// leaves one "done" line too, but held back until the command has succeeded (flush_deferred, called
// by the CLI's main on exit code 0): a command that fails must write exactly one line on standard
// error, its error, and a stage that finished before a later error would otherwise add its own. So
// a log gets one line per long stage after a successful run, and nothing but the error after a
// failed one. set_log_lines(true) (the CLI's --progress or -v) writes them as the stages end.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace pf {

class Progress {
 public:
  Progress(std::string label, int64_t total, bool enabled = true);
  ~Progress();
  void advance(int64_t n = 1);
  void done();
  static void set_global_enabled(bool on);
  // Done lines as the stages end also when standard error is not a terminal (off by default).
  static void set_log_lines(bool on);
  // Writes (and forgets) the done lines held back off a terminal; the CLI calls it on success.
  static void flush_deferred();

 private:
  void draw(int64_t current, bool final);
  std::string done_line() const;
  std::string label_;
  int64_t total_;
  std::atomic<int64_t> current_{0};
  bool enabled_, tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  int exceptions_at_start_;
  std::mutex mutex_;
};

}  // namespace pf
