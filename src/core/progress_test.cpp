#include "core/progress.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <stdexcept>
#include <thread>

namespace pf {
namespace {

// Off a terminal (as under ctest) a stage writes nothing by default, also a stage of 2 s or more that
// finished before a later error (the one-line rule of the bad-input matrix: under a loaded machine a
// probe load that finished in 2.5 s printed its done line before the glTF error of the next stage).
// With set_log_lines (the CLI's --progress, -v) such a stage writes one "done" line; a stage left by
// an exception writes none either way.
TEST(Progress, DoneLineOffATerminalHeldBackUntilSuccessUnlessAsked) {
  ASSERT_FALSE(isatty(2)) << "run with standard error redirected";
  auto finishing = [] {
    Progress p("finishing stage", 1);
    p.advance();
    std::this_thread::sleep_for(std::chrono::milliseconds(2100));
  };
  auto failing = [] {
    try {
      Progress p("failing stage", 1);
      std::this_thread::sleep_for(std::chrono::milliseconds(2100));
      throw std::runtime_error("bad input");
    } catch (const std::runtime_error&) {
    }
  };
  testing::internal::CaptureStderr();
  finishing();
  failing();
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "") << "default: held back off a terminal";
  testing::internal::CaptureStderr();
  Progress::flush_deferred();
  const std::string deferred = testing::internal::GetCapturedStderr();
  EXPECT_NE(deferred.find("finishing stage: done in"), std::string::npos) << deferred;
  EXPECT_EQ(deferred.find("failing stage"), std::string::npos) << "a stage left by an exception: no line";
  EXPECT_EQ(std::count(deferred.begin(), deferred.end(), '\n'), 1) << deferred;
  testing::internal::CaptureStderr();
  Progress::flush_deferred();
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "") << "written once";

  Progress::set_log_lines(true);
  testing::internal::CaptureStderr();
  finishing();
  std::string finished = testing::internal::GetCapturedStderr();
  testing::internal::CaptureStderr();
  failing();
  std::string failed = testing::internal::GetCapturedStderr();
  Progress::set_log_lines(false);
  EXPECT_NE(finished.find("finishing stage: done in"), std::string::npos) << finished;
  EXPECT_EQ(failed, "");
}

}  // namespace
}  // namespace pf
