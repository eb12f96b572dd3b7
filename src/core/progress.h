#pragma once
// A progress bar with ETA on standard error for long work (render, simulate, build). Silent when
// standard error is not a terminal, except for one line at the end, so logs stay readable.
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

 private:
  void draw(int64_t current, bool final);
  std::string label_;
  int64_t total_;
  std::atomic<int64_t> current_{0};
  bool enabled_, tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  int exceptions_at_start_;
  std::mutex mutex_;
};

}  // namespace pf
