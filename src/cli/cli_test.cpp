// End-to-end checks of the CLI: the bad-input matrix of issue [1] and the baselines on two_lights.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "io/image_io.h"
#include "testing/bad_inputs.h"
#include "testing/testing.h"

namespace pf {
namespace {
namespace fs = std::filesystem;
using testing::run_cli;
using testing::TempDir;

Rgb sky(const Vec3& p, const Vec3& w) {
  return Rgb(static_cast<float>(1 + w.z + 0.001 * p.x), 0.5f, static_cast<float>(0.2 + 0.1 * w.x));
}

fs::path good_capture(const fs::path& dir) {
  return testing::write_analytic_capture(dir, {{0, 0, 0}, {100, 0, 0}, {0, 100, 0}, {100, 100, 0}}, 32, 16, sky);
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}
void write_json(const fs::path& p, const nlohmann::json& j) { std::ofstream(p) << j.dump(1); }

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

bool has_temporary_file(const fs::path& root) {
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.path().filename().string().find(".tmp") != std::string::npos) return true;
  return false;
}

// One generated case: every run exits 1 with one line on stderr naming the file and the problem, and
// writes no output. A may_succeed case (a damaged file that can still be valid) may instead succeed.
void expect_clean(const testing::BadInputCase& c) {
  SCOPED_TRACE(c.name);
  for (const auto& args : c.runs) {
    auto r = run_cli(args);
    if (c.may_succeed && r.exit_code == 0) continue;
    EXPECT_EQ(r.exit_code, 1) << args[0] << ": " << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << args[0] << ": " << r.err;
    EXPECT_NE(r.err.find(c.named.filename().string()), std::string::npos) << "does not name the file: " << r.err;
    if (!c.may_succeed) {
      EXPECT_NE(r.err.find(c.needle), std::string::npos) << "wanted \"" << c.needle << "\": " << r.err;
    }
    for (const auto& out : c.outputs) EXPECT_FALSE(fs::exists(out)) << "left " << out;
  }
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override { manifest_ = good_capture(tmp_.path()); }
  nlohmann::json manifest() { return read_json(manifest_); }
  fs::path probe_image(int i) { return tmp_.path() / manifest()["probes"][i]["image"].get<std::string>(); }
  TempDir tmp_;
  fs::path manifest_;
};

TEST_F(BadInput, GoodCaptureIsAccepted) {
  auto r = run_cli({"info", manifest_.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("probes      4"), std::string::npos) << r.out;
  fs::path out = tmp_ / "ok.exr";
  r = run_cli({"probe", manifest_.string(), "--field", "uniform", "--at", "50,50,0", "-o", out.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out));
  auto attrs = read_image_attributes(out);
  EXPECT_EQ(attrs["probefield:field"], "uniform");
}

TEST_F(BadInput, NegativePixelsAreClampedWithOneWarning) {
  Image img = read_image(probe_image(1));
  img.at(1, 1).r = -0.5f;
  img.at(2, 1).b = -0.25f;
  write_exr(probe_image(1), img);
  auto r = run_cli({"info", manifest_.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("p001.exr: clamped 2 negative"), std::string::npos) << r.err;
}

TEST_F(BadInput, OneProbeCaptureIsValid) {
  auto j = manifest();
  j["probes"] = nlohmann::json::array({j["probes"][0]});
  write_json(manifest_, j);
  auto r = run_cli({"info", manifest_.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  for (const char* field : {"single", "nearest", "uniform"}) {
    fs::path out = tmp_ / (std::string(field) + ".exr");
    r = run_cli({"probe", manifest_.string(), "--field", field, "--at", "10,10,0", "-o", out.string()});
    EXPECT_EQ(r.exit_code, 0) << field << ": " << r.err;
    // Every field is the one probe, exactly.
    Image got = read_image(out), want = read_image(probe_image(0));
    EXPECT_EQ(got.pixels, want.pixels) << field;
  }
}

TEST_F(BadInput, BatchProbeWritesEveryPosition) {
  nlohmann::json pos = {{"units", "mm"},
                        {"probes", {{{"id", "a"}, {"position", {20, 30, 0}}}, {{"id", "b"}, {"position", {70, 10, 0}}}}}};
  write_json(tmp_ / "positions.json", pos);
  auto r = run_cli({"probe", manifest_.string(), "--field", "nearest", "--positions", (tmp_ / "positions.json").string(),
                    "--out-dir", (tmp_ / "out").string(), "--size", "16x8"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_image(tmp_ / "out" / "a.exr").width, 16);
  EXPECT_TRUE(fs::exists(tmp_ / "out" / "b.exr"));
}

// PROBEFIELD_BAD_INPUTS=DIR keeps the generated cases in DIR/<sub> (fuzz/seed_corpora.sh seeds the
// fuzz corpora from them); by default they live in the test's temporary folder.
fs::path cases_root(const TempDir& tmp, const std::string& sub) {
  const char* keep = std::getenv("PROBEFIELD_BAD_INPUTS");
  fs::path root = keep && *keep ? fs::path(keep) / sub : tmp / sub;
  fs::remove_all(root);
  fs::create_directories(root);
  return root;
}

// The generated matrix (testing/bad_inputs.h): damaged captures, positions files, responses and
// scenes, each refused by every command it is given to.
TEST(BadInputMatrix, EveryCaptureCaseIsRefusedCleanly) {
  TempDir tmp;
  fs::path root = cases_root(tmp, "capture");
  auto cases = testing::write_bad_capture_cases(root);
  EXPECT_GE(cases.size(), 40u);
  for (const auto& c : cases) expect_clean(c);
  EXPECT_FALSE(has_temporary_file(root));
}

// Damaged copies of a .pfield that `build` wrote (META, DIRC and INDR chunks).
TEST(BadInputMatrix, EveryDamagedPfieldIsRefusedCleanly) {
  TempDir tmp;
  fs::path root = cases_root(tmp, "pfield");
  fs::path manifest = testing::write_small_capture(root / "capture");
  auto r = run_cli({"-q", "build", manifest.string(), "-o", (root / "good.pfield").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto cases = testing::write_bad_pfield_cases(root / "good.pfield", root / "cases");
  EXPECT_GE(cases.size(), 50u);
  int refused = 0;
  for (const auto& c : cases) {
    expect_clean(c);
    refused += !c.may_succeed;
  }
  EXPECT_GE(refused, 30);
  EXPECT_FALSE(has_temporary_file(root));
}

// A .pfield with its indirect part opens for probe, eval and render without decoding the capture's
// probes: with every probe file but the first (whose header gives the size) made unreadable, the
// non-uniform field still answers, the same as before; a baseline, which reads the probes, names the
// broken file.
TEST(CliPfield, NonuniformFieldOpensWithoutDecodingTheProbes) {
  TempDir tmp;
  fs::path manifest = testing::write_small_capture(tmp / "capture");
  const fs::path field = tmp / "f.pfield", before = tmp / "before.exr", after = tmp / "after.exr";
  auto r = run_cli({"-q", "build", manifest.string(), "-o", field.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(run_cli({"-q", "probe", field.string(), "--at", "0,0,0", "--size", "32x16", "-o", before.string()}).exit_code, 0);
  auto doc = nlohmann::json::parse(std::ifstream(manifest));
  const auto& probes = doc["probes"];
  ASSERT_GE(probes.size(), 2u);
  fs::path broken;
  for (size_t i = 1; i < probes.size(); ++i) {
    broken = manifest.parent_path() / probes[i]["image"].get<std::string>();
    std::ofstream(broken, std::ios::binary | std::ios::trunc) << "not an image";
  }
  r = run_cli({"-q", "probe", field.string(), "--at", "0,0,0", "--size", "32x16", "-o", after.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_image(before).pixels, read_image(after).pixels);
  r = run_cli({"probe", field.string(), "--field", "uniform", "--at", "0,0,0", "--size", "32x16", "-o",
               (tmp / "u.exr").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(".exr"), std::string::npos) << r.err;
}

// Issue 14 item 4: every stage of a build that runs long enough leaves one "STAGE: done in N s" line
// off a terminal (the bar with its ETA on a terminal), --progress as the stages end and none under
// -q. The 2 s delay is set to 0 (PROBEFIELD_PROGRESS_DELAY_MS) so the small capture's quick stages
// report too; what is checked is that each stage has its bar.
TEST(CliProgress, EveryBuildStageReports) {
  TempDir tmp;
  fs::path manifest = testing::write_small_capture(tmp / "capture");
  ASSERT_EQ(setenv("PROBEFIELD_PROGRESS_DELAY_MS", "0", 1), 0);
  auto r = run_cli({"--progress", "build", manifest.string(), "-o", (tmp / "f.pfield").string()});
  auto fill = run_cli({"--progress", "build", manifest.string(), "--no-indirect", "-o", (tmp / "g.pfield").string()});
  auto quiet = run_cli({"-q", "build", manifest.string(), "-o", (tmp / "q.pfield").string()});
  unsetenv("PROBEFIELD_PROGRESS_DELAY_MS");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(fill.exit_code, 0) << fill.err;
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  auto lines_of = [](const std::string& err, const std::string& stage) {
    int n = 0;
    for (size_t at = err.find(stage + ": done in "); at != std::string::npos; at = err.find(stage + ": done in ", at + 1))
      n += at == 0 || err[at - 1] == '\n';
    return n;
  };
  for (const char* stage : {"load probes", "direct: split", "direct: clustering", "structure", "occluders",
                            "indirect: features", "indirect: stereo pairs", "indirect: mesh", "indirect: texture"})
    EXPECT_EQ(lines_of(r.err, stage), 1) << stage << "\n" << r.err;
  EXPECT_EQ(lines_of(fill.err, "indirect fill"), 1) << fill.err;
  EXPECT_EQ(quiet.err.find("done in"), std::string::npos) << quiet.err;
  auto bytes = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(bytes(tmp / "f.pfield"), bytes(tmp / "q.pfield")) << "the bars change nothing in the field";
}

// Issue 14 item 3: a build whose probes go to a scratch file (--resident-probes 0) writes the very
// bytes of one that holds them in memory, with and without the indirect part, and leaves nothing in
// the scratch directory; a scratch directory that is not there is a one-line error naming it, with
// no output.
TEST(CliBuild, ScratchFileBuildsTheSameField) {
  TempDir tmp;
  fs::path manifest = testing::write_small_capture(tmp / "capture");
  fs::create_directories(tmp / "scratch");
  auto bytes = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  for (bool indirect : {true, false}) {
    SCOPED_TRACE(indirect ? "with the indirect part" : "--no-indirect");
    std::vector<std::string> in_memory = {"-q", "build", manifest.string(), "-o", (tmp / "a.pfield").string()};
    std::vector<std::string> spilled = {"-q", "build", manifest.string(), "-o", (tmp / "b.pfield").string(),
                                        "--resident-probes", "0", "--scratch", (tmp / "scratch").string()};
    if (!indirect) in_memory.push_back("--no-indirect"), spilled.push_back("--no-indirect");
    auto a = run_cli(in_memory), b = run_cli(spilled);
    ASSERT_EQ(a.exit_code, 0) << a.err;
    ASSERT_EQ(b.exit_code, 0) << b.err;
    EXPECT_FALSE(bytes(tmp / "a.pfield").empty());
    EXPECT_EQ(bytes(tmp / "a.pfield"), bytes(tmp / "b.pfield"));
    EXPECT_TRUE(fs::is_empty(tmp / "scratch"));
  }
  auto c = run_cli({"build", manifest.string(), "-o", (tmp / "c.pfield").string(), "--resident-probes", "0",
                    "--scratch", (tmp / "missing").string()});
  EXPECT_EQ(c.exit_code, 1);
  EXPECT_EQ(count_lines(c.err), 1) << c.err;
  EXPECT_NE(c.err.find("missing"), std::string::npos) << c.err;
  EXPECT_FALSE(fs::exists(tmp / "c.pfield"));
}

TEST(CliArguments, BadOptionsAreOneLineErrors) {
  TempDir tmp;
  fs::path m = good_capture(tmp.path());
  auto r = run_cli({"probe", m.string(), "--field", "uniform", "--at", "1,2", "-o", (tmp / "x.exr").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--at"), std::string::npos) << r.err;
  r = run_cli({"probe", m.string(), "--field", "single", "--probe", "zzz", "--at", "1,2,3", "-o", (tmp / "x.exr").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("zzz"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "x.exr"));
}

nlohmann::json eval_json(const fs::path& dir, const std::string& field) {
  auto r = run_cli({"eval", (dir / "manifest.json").string(), "--field", field, "--heldout",
                    (dir / "heldout.json").string(), "--json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

TEST(TwoLights, EvalOrdersUniformNearestSingle) {
  PF_REQUIRE_DATA(dir, "two_lights");
  auto single = eval_json(dir, "single"), nearest = eval_json(dir, "nearest"), uniform = eval_json(dir, "uniform");
  EXPECT_EQ(uniform["probes"].size(), 8u);
  for (const char* key : {"mean"}) {
    double su = uniform["irradiance"][key], sn = nearest["irradiance"][key], ss = single["irradiance"][key];
    EXPECT_LT(su, sn);
    EXPECT_LT(sn, ss);
  }
  double iu = uniform["mean"]["indirect"], in = nearest["mean"]["indirect"], is = single["mean"]["indirect"];
  EXPECT_LT(iu, in);
  EXPECT_LT(in, is);
  // The uniform field is near the render-noise floor on this dense grid.
  EXPECT_LT(iu, 0.05);
}

// eval --whiteboard: the uniform field's stage irradiance beats one probe's (which puts the centre's
// light everywhere), both carry the board's mean brightness within 5% and 20%, and the two options go
// together.
TEST(TwoLights, StageIrradianceFromTheWhiteboard) {
  PF_REQUIRE_DATA(dir, "two_lights");
  testing::TempDir tmp;
  const fs::path map = tmp.path() / "map.exr";
  auto board = [&](const std::string& field) {
    std::vector<std::string> args = {"eval", (dir / "manifest.json").string(), "--field", field, "--whiteboard",
                                     (dir / "whiteboard.exr").string(), "--stage", "-250,250,-250,250", "--board-size",
                                     "64", "--board-spp", "64", "--json"};
    if (field == "uniform") args.insert(args.end(), {"--board-map", map.string()});
    auto r = run_cli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out)["stage_irradiance"];
  };
  auto uniform = board("uniform"), single = board("single");
  EXPECT_EQ(uniform["pixels"], nlohmann::json::array({64, 64}));
  // --board-map: the prediction in the board's units (x pi / albedo gives the irradiance back).
  const Image m = read_image(map);
  ASSERT_EQ(m.width, 64);
  ASSERT_EQ(m.height, 64);
  double sum = 0;
  for (const Rgb& p : m.pixels) sum += p.g;
  EXPECT_NEAR(sum / m.size() * kPi / 0.8, uniform["mean_field"].get<double>(), 1e-4 * uniform["mean_field"].get<double>());
  EXPECT_LT(uniform["error"].get<double>(), single["error"].get<double>());
  EXPECT_NEAR(uniform["mean_field"].get<double>(), uniform["mean_board"].get<double>(),
              0.05 * uniform["mean_board"].get<double>());
  EXPECT_NEAR(single["mean_field"].get<double>(), single["mean_board"].get<double>(),
              0.2 * single["mean_board"].get<double>());
  auto r = run_cli({"eval", (dir / "manifest.json").string(), "--whiteboard", (dir / "whiteboard.exr").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--stage"), std::string::npos) << r.err;
  r = run_cli({"eval", (dir / "manifest.json").string(), "--heldout", (dir / "heldout.json").string(), "--board-map",
               (tmp.path() / "m2.exr").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--board-map needs --whiteboard"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "m2.exr"));
  r = run_cli({"eval", (dir / "manifest.json").string(), "--whiteboard", "/nonexistent/board.exr", "--stage",
               "-250,250,-250,250"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("board.exr"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace pf

namespace pf {
namespace {
namespace fs = std::filesystem;

// `simulate` interrupted at several moments (while rendering and while writing probes): it dies of
// the signal and leaves no temporary file; a complete manifest never appears without its probes.
TEST(CliSignals, InterruptedSimulateLeavesNoTemporaryFile) {
  for (int sig : {SIGINT, SIGTERM}) {
    for (int ms : {300, 900, 1500}) {
      testing::TempDir tmp;
      fs::path out = tmp / "cap";
      int pid = testing::start_cli({"-q", "simulate", "builtin:two_lights", "--grid", "6x6", "--stage", "-200,200,-200,200",
                                    "--height", "0", "--size", "128x64", "-o", out.string()});
      usleep(ms * 1000);
      kill(pid, sig);
      int status = 0;
      waitpid(pid, &status, 0);
      SCOPED_TRACE(std::to_string(sig) + " after " + std::to_string(ms) + " ms");
      if (WIFEXITED(status)) {  // finished before the signal: then it must be complete
        EXPECT_EQ(WEXITSTATUS(status), 0);
        EXPECT_TRUE(fs::exists(out / "manifest.json"));
      } else {
        EXPECT_EQ(WTERMSIG(status), sig);
        EXPECT_FALSE(fs::exists(out / "manifest.json"));
      }
      if (!fs::exists(out)) continue;
      for (const auto& e : fs::recursive_directory_iterator(out)) {
        EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "left " << e.path();
      }
    }
  }
}

}  // namespace
}  // namespace pf
