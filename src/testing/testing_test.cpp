#include "testing/testing.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "core/rng.h"

namespace pf::testing {
namespace {

// The statistic every Sample/Pdf test relies on: calm for counts drawn from the expectation, loud
// for counts 10% off, and small-expectation bins pooled.
TEST(TestingChiSquare, SeparatesMatchingFromBiasedCounts) {
  const int bins = 200, per_bin = 400;
  std::vector<double> expected(bins, per_bin), drawn(bins, 0), biased(bins, 0);
  Rng rng(3, 7);
  for (int k = 0; k < bins * per_bin; ++k) drawn[static_cast<int>(rng.uniform() * bins) % bins] += 1;
  for (int b = 0; b < bins; ++b) biased[b] = drawn[b] * (b < bins / 2 ? 1.1 : 0.9);
  auto calm = chi_square(drawn, expected), loud = chi_square(biased, expected);
  EXPECT_EQ(calm.dof, bins - 1);
  EXPECT_LT(std::abs(calm.z), 3.7);
  EXPECT_GT(loud.z, 10);
  // Ten bins expecting 1 each pool into one bin expecting 10.
  std::vector<double> e(10, 1.0), o(10, 1.0);
  e.push_back(100), o.push_back(100);
  auto pooled = chi_square(o, e);
  EXPECT_EQ(pooled.dof, 1);
  EXPECT_DOUBLE_EQ(pooled.chi2, 0);
}

// Any non-empty CI but an explicit "false"/"0" is CI (services set "true", "1", "yes" or their name).
TEST(TestingCi, AnyNonEmptyCiButFalseOrZero) {
  const char* old = std::getenv("CI");
  const std::string saved = old ? old : "";
  const std::vector<std::pair<const char*, bool>> cases = {
      {"true", true}, {"1", true}, {"yes", true}, {"woodpecker", true}, {"TRUE", true},
      {"false", false}, {"False", false}, {"0", false}, {"", false}};
  for (const auto& [value, ci] : cases) {
    setenv("CI", value, 1);
    EXPECT_EQ(in_ci(), ci) << "CI=\"" << value << "\"";
  }
  unsetenv("CI");
  EXPECT_FALSE(in_ci());
  if (old) setenv("CI", saved.c_str(), 1);
}

}  // namespace
}  // namespace pf::testing
