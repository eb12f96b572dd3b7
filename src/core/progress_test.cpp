#include "core/progress.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <thread>

namespace pf {
namespace {

// Off a terminal (as under ctest) a stage of 2 s or more writes one "done" line; a stage left by an
// exception writes none (a loaded machine once made a failing probe load print one beside the
// error, breaking the one-line rule of the bad-input matrix).
TEST(Progress, DoneLineOnlyWhenTheStageFinished) {
  testing::internal::CaptureStderr();
  { Progress p("finishing stage", 1); p.advance(); std::this_thread::sleep_for(std::chrono::milliseconds(2100)); }
  EXPECT_NE(testing::internal::GetCapturedStderr().find("finishing stage: done in"), std::string::npos);
  testing::internal::CaptureStderr();
  try {
    Progress p("failing stage", 1);
    std::this_thread::sleep_for(std::chrono::milliseconds(2100));
    throw std::runtime_error("bad input");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

}  // namespace
}  // namespace pf
