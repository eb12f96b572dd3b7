// End-to-end checks of the CLI: the bad-input matrix of issue [1] and the baselines on two_lights.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "io/image_io.h"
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

// Refused by `info` and by `probe` with one line on stderr, exit code 1, and no output file.
void expect_refused(const fs::path& manifest, const std::string& needle) {
  SCOPED_TRACE(needle);
  auto info = run_cli({"info", manifest.string()});
  EXPECT_EQ(info.exit_code, 1) << info.err;
  EXPECT_EQ(count_lines(info.err), 1) << info.err;
  EXPECT_NE(info.err.find(needle), std::string::npos) << info.err;
  fs::path out = manifest.parent_path() / "out.exr";
  auto probe = run_cli({"probe", manifest.string(), "--field", "uniform", "--at", "50,50,0", "-o", out.string()});
  EXPECT_EQ(probe.exit_code, 1) << probe.err;
  EXPECT_EQ(count_lines(probe.err), 1) << probe.err;
  EXPECT_NE(probe.err.find(needle), std::string::npos) << probe.err;
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(manifest.parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "left a temporary file";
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

TEST_F(BadInput, TruncatedExr) {
  fs::path img = probe_image(1);
  fs::resize_file(img, fs::file_size(img) / 2);
  expect_refused(manifest_, img.filename().string());
}

TEST_F(BadInput, RandomBytesNamedExr) {
  std::ofstream(probe_image(2), std::ios::binary) << std::string(4096, '\x5a') << "garbage";
  expect_refused(manifest_, "p002.exr");
}

TEST_F(BadInput, NanPixels) {
  Image img = read_image(probe_image(0));
  img.at(3, 3).g = std::numeric_limits<float>::quiet_NaN();
  write_exr(probe_image(0), img);
  expect_refused(manifest_, "NaN or Inf");
}

TEST_F(BadInput, InfPixels) {
  Image img = read_image(probe_image(3));
  img.at(5, 2).r = std::numeric_limits<float>::infinity();
  write_exr(probe_image(3), img);
  expect_refused(manifest_, "p003.exr");
}

TEST_F(BadInput, ProbeOfAnotherSize) {
  write_exr(probe_image(2), testing::analytic_probe({0, 100, 0}, 64, 32, sky));
  expect_refused(manifest_, "differs from");
}

TEST_F(BadInput, MissingImage) {
  fs::remove(probe_image(1));
  expect_refused(manifest_, "image not found");
}

TEST_F(BadInput, DuplicateIds) {
  auto j = manifest();
  j["probes"][2]["id"] = "p000";
  write_json(manifest_, j);
  expect_refused(manifest_, "duplicate id");
}

TEST_F(BadInput, TwoProbesAtOnePosition) {
  auto j = manifest();
  j["probes"][3]["position"] = j["probes"][0]["position"];
  write_json(manifest_, j);
  expect_refused(manifest_, "same position");
}

TEST_F(BadInput, NanPosition) {
  std::string text = manifest().dump(1);
  auto pos = text.find("100.0");
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, 5, "NaN");  // as Python's json.dump writes it
  std::ofstream(manifest_) << text;
  expect_refused(manifest_, "position is not finite");
}

TEST_F(BadInput, MalformedJson) {
  std::ofstream(manifest_) << "{\"units\": \"mm\", \"probes\": [";
  expect_refused(manifest_, "malformed JSON");
}

TEST_F(BadInput, NoProbes) {
  auto j = manifest();
  j["probes"] = nlohmann::json::array();
  write_json(manifest_, j);
  expect_refused(manifest_, "no probes");
}

TEST_F(BadInput, UnknownUnits) {
  auto j = manifest();
  j["units"] = "furlong";
  write_json(manifest_, j);
  expect_refused(manifest_, "unknown units");
}

TEST_F(BadInput, UnknownProjection) {
  auto j = manifest();
  j["projection"] = "cubemap";
  write_json(manifest_, j);
  expect_refused(manifest_, "unknown projection");
}

TEST_F(BadInput, WorldFromCameraNotARotation) {
  auto j = manifest();
  j["probes"][1]["world_from_camera"] = {{1, 0, 0}, {0, 1, 0}, {0, 0.5, 1}};
  write_json(manifest_, j);
  expect_refused(manifest_, "not a rotation");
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

}  // namespace
}  // namespace pf
