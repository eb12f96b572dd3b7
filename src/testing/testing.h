#pragma once
// Test support shared by every *_test.cpp: the Blender data set, temporary folders, running the CLI.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/vec.h"

namespace pf::testing {

// The folder named by PROBEFIELD_DATA (default: ../shared/data beside the source tree), if present.
std::optional<std::filesystem::path> data_dir();
// True when running under CI (CI set, non-empty, and not "false" or "0"): missing data is then a
// failure, not a skip.
bool in_ci();

// Skips the test with a visible message when the data set is absent (fails under CI).
#define PF_REQUIRE_DATA(var, sub)                                                              \
  auto var##_opt = ::pf::testing::data_dir();                                                  \
  if (!var##_opt || !std::filesystem::exists(*var##_opt / (sub))) {                            \
    if (::pf::testing::in_ci()) FAIL() << "PROBEFIELD_DATA missing under CI: " << (sub);       \
    GTEST_SKIP() << "test data not found (set PROBEFIELD_DATA): skipping, needs " << (sub);    \
  }                                                                                            \
  const std::filesystem::path var = *var##_opt / (sub)

class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& s) const { return path_ / s; }

 private:
  std::filesystem::path path_;
};

// A folder shared by every process of this test binary (ctest runs each test in its own process,
// so a function-local static fixture is made once per test): the first call with `key` runs
// make(folder) and keeps the folder; later calls, in this process or another, reuse it. The folder
// is named by key and by the test binary's size and modification time, so a rebuilt binary makes it
// anew (and removes the key's older folders); it is filled under a temporary name and renamed, while
// an flock on the key makes concurrent processes wait for the first. In test_shared/ beside the
// test binary (its build folder).
std::filesystem::path shared_test_folder(const std::string& key,
                                         const std::function<void(const std::filesystem::path&)>& make);

// Runs f in a oneTBB arena of n threads, n even above the core count (oversubscribed, so parallel
// loops really interleave on a one- or two-core runner), and returns how many distinct threads a short
// parallel probe in that arena ran on (> 1: the arena is parallel). Determinism tests compare one
// thread with n >= 4.
int run_on_threads(int n, const std::function<void()>& f);

struct CliResult {
  int exit_code = -1;
  std::string out, err;
};
// Runs the probefield executable built with the tests; args are passed without a shell.
CliResult run_cli(const std::vector<std::string>& args);
// Starts the CLI without waiting (output discarded); returns its process id (for signal tests).
int start_cli(const std::vector<std::string>& args);

// A synthetic capture of analytic images: radiance(position, direction) evaluated at each pixel
// centre. Writes DIR/manifest.json and DIR/probes/<id>.exr; returns the manifest path.
using RadianceFn = std::function<Rgb(const Vec3& position, const Vec3& direction)>;
std::filesystem::path write_analytic_capture(const std::filesystem::path& dir, const std::vector<Vec3>& positions,
                                             int width, int height, const RadianceFn& radiance,
                                             const std::string& id_prefix = "p");
Image analytic_probe(const Vec3& position, int width, int height, const RadianceFn& radiance);

// Pearson's chi-square of histogram counts against expected counts, for the Sample/Pdf tests: bins
// expecting fewer than 5 are pooled into one (kept when it expects 5 or more); dof = bins used - 1;
// z is the Wilson-Hilferty normal deviate of chi2 (about N(0, 1) when the counts follow the expectation).
struct ChiSquare {
  double chi2 = 0;
  int dof = 0;
  double z = 0;
};
ChiSquare chi_square(const std::vector<double>& observed, const std::vector<double>& expected);

}  // namespace pf::testing
