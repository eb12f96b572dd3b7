#include "core/progress.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>

namespace pf {
namespace {
std::atomic<bool> g_enabled{true};
std::atomic<bool> g_log_lines{false};
std::mutex g_deferred_mutex;
std::string g_deferred;  // done lines held back off a terminal until flush_deferred
// On a terminal the bar appears once the work has run for kDelay (quick stages do not flicker) and
// is redrawn at most every kInterval; the "done" line replaces it. When standard error is not a
// terminal that one line per stage, held back until flush_deferred unless set_log_lines.
constexpr std::chrono::milliseconds kInterval{200};
// kDelay is 2 s; PROBEFIELD_PROGRESS_DELAY_MS overrides it (tests: every stage leaves its line
// however quick it is on a small capture).
const std::chrono::milliseconds kDelay = [] {
  const char* v = std::getenv("PROBEFIELD_PROGRESS_DELAY_MS");
  char* end = nullptr;
  const long ms = v ? std::strtol(v, &end, 10) : -1;
  return std::chrono::milliseconds(v && end != v && *end == '\0' && ms >= 0 ? ms : 2000);
}();
}

void Progress::set_global_enabled(bool on) { g_enabled = on; }
void Progress::set_log_lines(bool on) { g_log_lines = on; }

void Progress::flush_deferred() {
  std::lock_guard lock(g_deferred_mutex);
  std::fputs(g_deferred.c_str(), stderr);
  g_deferred.clear();
}

Progress::Progress(std::string label, int64_t total, bool enabled)
    : label_(std::move(label)), total_(total), enabled_(enabled && g_enabled), tty_(isatty(2) != 0),
      start_(std::chrono::steady_clock::now()), last_draw_(start_),
      exceptions_at_start_(std::uncaught_exceptions()) {}

// A stage left by an exception did not finish: no "done" line (the error is the one line the user
// must see; under a loaded machine a failing load could take over 2 s and print one), only the bar
// cleared on a terminal.
Progress::~Progress() {
  if (std::uncaught_exceptions() > exceptions_at_start_) {
    std::lock_guard lock(mutex_);
    if (!finished_ && enabled_ && tty_ && last_draw_ != start_) std::fprintf(stderr, "\r\033[K");
    finished_ = true;
    return;
  }
  done();
}

void Progress::advance(int64_t n) {
  int64_t cur = current_.fetch_add(n) + n;
  if (!enabled_ || !tty_) return;
  auto now = std::chrono::steady_clock::now();
  if (now - start_ < kDelay || now - last_draw_ < kInterval) return;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  last_draw_ = now;
  draw(cur, false);
}

void Progress::done() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  // A stage that finished within kDelay leaves no line (nor had a bar): quick stages stay silent.
  const bool drawn = last_draw_ != start_;
  if (!enabled_ || !(drawn || std::chrono::steady_clock::now() - start_ >= kDelay)) return;
  if (tty_ || g_log_lines) {
    draw(current_.load(), true);
  } else {
    std::lock_guard deferred(g_deferred_mutex);
    g_deferred += done_line();
  }
}

std::string Progress::done_line() const {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  char buf[64];
  std::snprintf(buf, sizeof buf, ": done in %.1f s\n", elapsed);
  return label_ + buf;
}

void Progress::draw(int64_t current, bool final) {
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  double frac = total_ > 0 ? static_cast<double>(current) / total_ : 1.0;
  if (final) {
    std::fprintf(stderr, "%s%s", tty_ ? "\r\033[K" : "", done_line().c_str());
    return;
  }
  const int width = 30;
  int filled = static_cast<int>(frac * width);
  std::string bar(filled, '#');
  bar.resize(width, '.');
  double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
  std::fprintf(stderr, "\r\033[K%s [%s] %3.0f%%  %.1f s, ETA %.1f s", label_.c_str(), bar.c_str(),
               frac * 100, elapsed, eta);
  std::fflush(stderr);
}

}  // namespace pf
