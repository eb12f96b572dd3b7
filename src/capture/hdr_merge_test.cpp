// HDR assembly from brackets: response recovery, merging, manifest integration, EXIF, bad input.
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "capture/bracket_synth.h"
#include "capture/capture.h"
#include "capture/hdr_merge.h"
#include "capture/noise_model.h"
#include "capture/response.h"
#include "core/error.h"
#include "core/rng.h"
#include "io/image_io.h"
#include "testing/testing.h"

namespace pf {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using testing::TempDir;

// Writes codes through OIIO as PNG/TIFF/JPEG (8 or 16 bit), optionally with EXIF ExposureTime.
void write_codes(const fs::path& path, const BracketImages& b, size_t j, double exif_exposure = 0) {
  auto type = b.bits == 8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::UINT16;
  OIIO::ImageSpec spec(b.width, b.height, 3, type);
  if (exif_exposure > 0) spec.attribute("ExposureTime", static_cast<float>(exif_exposure));
  if (path.extension() == ".jpg") spec.attribute("Compression", "jpeg:100");
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out) << path;
  ASSERT_TRUE(out->open(path.string(), spec));
  if (b.bits == 8) {
    std::vector<uint8_t> px(b.codes[j].begin(), b.codes[j].end());
    ASSERT_TRUE(out->write_image(type, px.data()));
  } else {
    ASSERT_TRUE(out->write_image(type, b.codes[j].data()));
  }
  out->close();
}

// Stats of merged/true over the channels with a valid vote (not clipped in every exposure):
// median relative error after removing the global scale (the median ratio).
struct RatioStats {
  double scale = 0, median_error = 0;
  size_t count = 0;
};
RatioStats ratio_stats(const Image& merged, const Image& truth, const SyntheticCamera& cam,
                       const std::vector<double>& exposures) {
  const double dt_min = *std::min_element(exposures.begin(), exposures.end());
  const double dt_max = *std::max_element(exposures.begin(), exposures.end());
  std::vector<double> ratios;
  for (size_t i = 0; i < truth.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double t = truth.pixels[i][c];
      // Unsaturated range: some exposure codes it between ~2% and ~98% of the range.
      const double lo = cam.scale * t * dt_max, hi = cam.scale * t * dt_min;
      if (cam.response(hi) > 0.98 || cam.response(lo) < 0.02 || t <= 0) continue;
      ratios.push_back(merged.pixels[i][c] / t);
    }
  RatioStats s;
  s.count = ratios.size();
  if (ratios.empty()) return s;
  std::vector<double> tmp = ratios;
  std::nth_element(tmp.begin(), tmp.begin() + tmp.size() / 2, tmp.end());
  s.scale = tmp[tmp.size() / 2];
  for (auto& r : ratios) r = std::abs(r / s.scale - 1);
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  s.median_error = ratios[ratios.size() / 2];
  return s;
}

// sum |E - T| / sum T of the luminance over the recoverable pixels (no channel clipped in the
// shortest exposure), after the scale: dominated by the bright pixels, where clipped votes leak.
double total_error(const Image& merged, const Image& truth, double scale, const SyntheticCamera& cam,
                   double dt_min) {
  double num = 0, den = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    const Rgb& p = truth.pixels[i];
    if (cam.response(cam.scale * std::max({p[0], p[1], p[2]}) * dt_min) > 0.98) continue;
    double t = luminance(truth.pixels[i]), e = luminance(merged.pixels[i]) / scale;
    num += std::abs(e - t);
    den += t;
  }
  return num / den;
}

// Relative luminance error over the pixels clipped in at least one exposure but not in the shortest
// (where OpenCV's weight-1 clipped votes leak), after the scale.
double partly_clipped_error(const Image& merged, const Image& truth, double scale, const SyntheticCamera& cam,
                            const std::vector<double>& exposures) {
  double num = 0, den = 0;
  const double dt_min = *std::min_element(exposures.begin(), exposures.end());
  const double dt_max = *std::max_element(exposures.begin(), exposures.end());
  for (size_t i = 0; i < truth.size(); ++i) {
    const Rgb& p = truth.pixels[i];
    const double m = std::max({p[0], p[1], p[2]});
    if (cam.response(cam.scale * m * dt_min) > 0.98 || cam.response(cam.scale * m * dt_max) < 0.999) continue;
    num += std::abs(luminance(merged.pixels[i]) / scale - luminance(p));
    den += luminance(p);
  }
  return den > 0 ? num / den : 0;
}

struct SyntheticSet {
  std::vector<Image> truth;
  std::vector<BracketImages> sets;
  SyntheticCamera cam;
  std::vector<double> exposures;
};

// Three probes of the two_lights capture through the film camera, 8 exposures 1/256..1 s.
SyntheticSet make_set(const fs::path& data, int bits) {
  SyntheticSet s;
  s.cam.response = film_response;
  s.cam.bits = bits;
  s.cam.noise = 0.5;
  s.exposures = geometric_exposures(1.0 / 256, 1.0, 8);
  for (const char* id : {"p024", "p000", "p048"}) s.truth.push_back(read_image(data / "probes" / (std::string(id) + ".exr")));
  // Gain: the median radiance sits mid-range in the middle exposure.
  std::vector<float> y;
  for (const auto& p : s.truth[0].pixels) y.push_back(luminance(p));
  std::nth_element(y.begin(), y.begin() + y.size() / 2, y.end());
  s.cam.scale = 0.18 / (y[y.size() / 2] * s.exposures[4]);
  for (size_t k = 0; k < s.truth.size(); ++k) {
    s.cam.seed = 100 + k;
    s.sets.push_back(synthesize_brackets(s.truth[k], s.exposures, s.cam));
  }
  return s;
}

TEST(HdrMerge, RecoversRadianceFromEightBitBrackets) {
  PF_REQUIRE_DATA(data, "two_lights");
  SyntheticSet s = make_set(data, 8);
  ResponseOptions ro;
  if (const char* e = std::getenv("PF_SMOOTH")) ro.smoothness = std::atof(e);
  if (const char* e = std::getenv("PF_SAMPLES")) ro.samples = std::atoi(e);
  ResponseCurve curve = recover_response(s.sets, ro);
  ResponseCurve truth = true_response(s.cam);
  double rms_ours = response_log_rms(curve, truth, 16, 240);
  ResponseCurve cv_curve = recover_response_opencv(s.sets, {.smoothness = 10, .samples = 70});
  double rms_cv = response_log_rms(cv_curve, truth, 16, 240);
  if (std::getenv("PF_DEBUG_RESPONSE"))
    for (int z = 0; z < 256; z += 8)
      std::printf("z %3d truth %.3f ours %.3f cv %.3f\n", z, truth.log_exposure(1, z), curve.log_exposure(1, z),
                  cv_curve.log_exposure(1, z));
  std::printf("response ln-RMS vs truth, codes 16..240: ours %.4f, OpenCV CalibrateDebevec %.4f\n", rms_ours, rms_cv);
  EXPECT_LT(rms_ours, 0.05);
  EXPECT_LT(rms_ours, rms_cv);  // why ours is the default (docs/capture.md)

  HdrMerger merger(curve);
  for (size_t k = 0; k < s.sets.size(); ++k) {
    MergeStats st;
    Image merged = merger.merge(s.sets[k], &st);
    for (const auto& p : merged.pixels)
      for (int c = 0; c < 3; ++c) ASSERT_TRUE(std::isfinite(p[c]));
    RatioStats rs = ratio_stats(merged, s.truth[k], s.cam, s.exposures);
    ASSERT_GT(rs.count, merged.size());
    std::printf("probe %zu: median relative error %.4f over %zu channel values, %zu saturated pixels\n", k,
                rs.median_error, rs.count, st.saturated);
    EXPECT_LT(rs.median_error, 0.02);
    // The lights of two_lights are far brighter than 8 + 8 stops: clipped everywhere, reported.
    EXPECT_GT(st.saturated, 0u);
    EXPECT_LT(st.saturated, merged.size() / 50);

    // OpenCV's MergeDebevec on the same brackets and the same response leaks clipped votes.
    Image cv_merged = merge_opencv_debevec(s.sets[k], curve);
    RatioStats cs = ratio_stats(cv_merged, s.truth[k], s.cam, s.exposures);
    double ours_total = total_error(merged, s.truth[k], rs.scale, s.cam, s.exposures[0]);
    double cv_total = total_error(cv_merged, s.truth[k], cs.scale, s.cam, s.exposures[0]);
    std::printf("  vs OpenCV MergeDebevec: median %.4f vs %.4f, total luminance error %.4f vs %.4f\n",
                rs.median_error, cs.median_error, ours_total, cv_total);
    EXPECT_LT(ours_total, cv_total);
    double ours_pc = partly_clipped_error(merged, s.truth[k], rs.scale, s.cam, s.exposures);
    double cv_pc = partly_clipped_error(cv_merged, s.truth[k], cs.scale, s.cam, s.exposures);
    std::printf("  pixels clipped in some exposures: error %.4f vs OpenCV %.4f\n", ours_pc, cv_pc);
    EXPECT_LT(ours_pc, cv_pc);
    EXPECT_LE(rs.median_error, cs.median_error);
  }
}

TEST(HdrMerge, RecoversRadianceFromSixteenBitBrackets) {
  PF_REQUIRE_DATA(data, "two_lights");
  SyntheticSet s = make_set(data, 16);
  ResponseCurve curve = recover_response(s.sets);
  double rms = response_log_rms(curve, true_response(s.cam), 65535 * 16 / 255, 65535 * 240 / 255);
  std::printf("16-bit response ln-RMS vs truth: %.4f (%zu knots)\n", rms, curve.knots.size());
  EXPECT_LT(rms, 0.03);
  HdrMerger merger(curve);
  Image merged = merger.merge(s.sets[0]);
  RatioStats rs = ratio_stats(merged, s.truth[0], s.cam, s.exposures);
  std::printf("16-bit median relative error %.4f\n", rs.median_error);
  EXPECT_LT(rs.median_error, 0.02);
}

TEST(HdrMerge, SixteenBitMergeMatchesTheFormulaExactly) {
  // The 16-bit path is vectorised (AVX2 gathers when the CPU has them, scalar for the row's tail):
  // every pixel must equal the plain per-vote formula bit for bit. Width 37 leaves a tail; radiance
  // over 20 stops gives clipped, black and valid votes, and channels with no vote at all.
  Image img(37, 5);
  Rng rng(7, 11);
  for (auto& p : img.pixels) {
    const double e = std::exp2(-14 + 20 * rng.uniform());
    const double fb = 0.5 + rng.uniform(), fg = 0.5 + rng.uniform();  // in this order (core/rng.h: uniform2)
    p = Rgb(float(e), float(e * fg), float(e * fb));
  }
  SyntheticCamera cam{film_response, 1.0, 16, 0.5, 3};
  const BracketImages b = synthesize_brackets(img, geometric_exposures(1.0 / 64, 1.0, 5), cam);
  const ResponseCurve curve = true_response(SyntheticCamera{film_response, 1.0, 16, 0, 1});
  const Image out = HdrMerger(curve, MergeWeighting::hat).merge(b);
  const int mc = 65535;
  int checked = 0;
  for (int c = 0; c < 3; ++c) {
    const std::vector<float> lin = curve.linear_table(c);
    for (size_t i = 0; i < out.pixels.size(); ++i) {
      float n = 0, d = 0;
      for (size_t j = 0; j < b.codes.size(); ++j) {
        const int z = b.codes[j][i * 3 + c];
        const float w = static_cast<float>(hat_weight(z, mc));
        n += (w * lin[z]) * static_cast<float>(1.0 / b.exposures[j]);
        d += w;
      }
      const float got = c == 0 ? out.pixels[i].r : c == 1 ? out.pixels[i].g : out.pixels[i].b;
      if (d > 0) {
        ASSERT_EQ(got, n / d) << "pixel " << i << " channel " << c;
        ++checked;
      } else {
        ASSERT_TRUE(std::isfinite(got));
      }
    }
  }
  EXPECT_GT(checked, 400);
}

TEST(HdrMerge, SixteenBitNoiseMergeMatchesItsWeights) {
  // The 16-bit noise-aware path keeps one weight per 16 codes (so that its tables stay in a core's
  // L2): the mean over the step of each code's weight dt^2 taper(z) / Var(f^-1(z)), 0 for the steps
  // holding code 0 and the top code. Every pixel, through the AVX2 lanes and the scalar tail (width
  // 37), must equal that formula to float rounding.
  Image img(37, 9);
  Rng rng(5, 9);
  for (auto& p : img.pixels) {
    const double e = std::exp2(-12 + 16 * rng.uniform());
    const double fb = 0.5 + rng.uniform(), fg = 0.5 + rng.uniform();  // in this order (core/rng.h: uniform2)
    p = Rgb(float(e), float(e * fg), float(e * fb));
  }
  // Per-channel responses, so that a weight taken from the wrong channel's table shows.
  SyntheticCamera cam = toe_shoulder_camera(5000, 8, 3);
  cam.bits = 16;
  const BracketImages b = synthesize_brackets(img, geometric_exposures(1.0 / 64, 1.0, 5), cam);
  ResponseCurve curve = true_response(cam);
  curve.noise = NoiseModel{20.0 * 257, 257.0, 0.01, 0, "given"};
  const Image out = HdrMerger(curve, MergeWeighting::noise).merge(b);
  const CodeNoise cn = code_noise(curve, curve.noise);
  const int mc = 65535;
  int checked = 0;
  double worst = 0;
  for (int c = 0; c < 3; ++c) {
    const std::vector<float> lin = curve.linear_table(c);
    std::vector<double> step(4096, 0.0);
    for (int q = 1; q < 4095; ++q) {
      for (int z = 16 * q; z < 16 * q + 16; ++z)
        if (cn.var[c][z] > 0 && std::isfinite(cn.var[c][z]))
          step[q] += static_cast<float>(static_cast<float>(1 / cn.var[c][z]) * std::min(1.0, (mc - z) / (0.25 * mc)));
      step[q] /= 16;
    }
    for (size_t i = 0; i < out.pixels.size(); ++i) {
      double n = 0, d = 0;
      for (size_t j = 0; j < b.codes.size(); ++j) {
        const int z = b.codes[j][i * 3 + c];
        const double dt = b.exposures[j], w = step[z >> 4] * dt * dt;
        n += w * lin[z] / dt;
        d += w;
      }
      const float got = c == 0 ? out.pixels[i].r : c == 1 ? out.pixels[i].g : out.pixels[i].b;
      ASSERT_TRUE(std::isfinite(got));
      if (d > 0) {
        worst = std::max(worst, std::abs(got / (n / d) - 1));
        ++checked;
      }
    }
  }
  std::printf("16-bit noise merge vs its formula: worst relative difference %.2e over %d values\n", worst, checked);
  EXPECT_LT(worst, 1e-5);
  EXPECT_GT(checked, 800);
}

TEST(HdrMerge, SaturatedEverywhereIsClampedNotNaN) {
  // One pixel far brighter than the shortest exposure can hold, one black in the longest.
  Image img(4, 2);
  for (auto& p : img.pixels) p = Rgb(1.0f);
  img.at(0, 0) = Rgb(1e6f, 1.0f, 1.0f);  // red clipped in every exposure
  img.at(1, 0) = Rgb(0.0f);
  SyntheticCamera cam{film_response, 0.5, 8, 0.0, 3};
  auto exposures = geometric_exposures(0.25, 2.0, 4);
  BracketImages b = synthesize_brackets(img, exposures, cam);
  MergeStats st;
  Image out = HdrMerger(true_response(cam)).merge(b, &st);
  EXPECT_EQ(st.saturated, 1u);
  EXPECT_EQ(st.black, 1u);
  for (const auto& p : out.pixels)
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(std::isfinite(p[c]));
  // Clamped to the largest recoverable value: above every well-exposed pixel, finite.
  EXPECT_GT(out.at(0, 0)[0], 2 * out.at(2, 0)[0]);
  EXPECT_NEAR(out.at(0, 0)[1] / out.at(2, 0)[1], 1.0, 0.02);  // unclipped channels of it are intact
  EXPECT_EQ(out.at(1, 0)[0], 0.0f);
}

TEST(HdrMerge, LightClippedInEveryExposureIsReportedAsALowerBound) {
  // Issue 13 item 4: where every exposure clips a light, the merge says so and reports the power
  // those pixels hold after clamping, which must be a lower bound of the light's true power (and
  // part of the probe's total). A 16x8 equirect probe, a 2x1 light 1e4 times the room.
  Image img(16, 8);
  for (auto& p : img.pixels) p = Rgb(0.5f);
  img.at(5, 2) = img.at(6, 2) = Rgb(1e4f);
  SyntheticCamera cam{film_response, 1.0, 8, 0.0, 3};
  const BracketImages b = synthesize_brackets(img, geometric_exposures(1.0 / 64, 1.0, 5), cam);
  MergeStats st;
  const Image out = HdrMerger(true_response(cam)).merge(b, &st);
  EXPECT_EQ(st.saturated, 2u);
  const double omega = (2 * M_PI / 16) * (M_PI / 8) * std::sin(M_PI * 2.5 / 8);  // row 2's solid angle
  const double true_power = 2 * 1e4 * omega;
  std::printf("clipped light: reported %.4g of its true %.4g; probe total %.4g\n", st.saturated_power, true_power,
              st.total_power);
  EXPECT_GT(st.saturated_power, 0.0);
  EXPECT_LT(st.saturated_power, true_power);
  EXPECT_NEAR(st.saturated_power, 2 * luminance(out.at(5, 2)) * omega, 1e-6 * st.saturated_power);
  EXPECT_GT(st.total_power, st.saturated_power);
  // Exposures short enough for the light (1/65536 s) lose none of it.
  const BracketImages covered = synthesize_brackets(img, geometric_exposures(1.0 / 65536, 1.0, 9), cam);
  MergeStats st2;
  const Image out2 = HdrMerger(true_response(cam)).merge(covered, &st2);
  EXPECT_EQ(st2.saturated, 0u);
  EXPECT_NEAR(luminance(out2.at(5, 2)) / luminance(out2.at(0, 0)), 1e4 / 0.5, 0.02 * 1e4 / 0.5);
}

TEST(HdrMerge, ResponseRoundTripsThroughJson) {
  SyntheticCamera cam{film_response, 1, 8, 0, 1};
  ResponseCurve c = true_response(cam);
  TempDir dir;
  save_response(c, dir / "r.json");
  ResponseCurve back = load_response(dir / "r.json");
  EXPECT_LT(response_log_rms(c, back, 0, 255), 1e-12);
  std::ofstream(dir / "bad.json") << R"({"type":"camera-response","bits":8,"knots":[0,1]})";
  EXPECT_THROW(load_response(dir / "bad.json"), Error);
  // A number beyond a double: nlohmann's out_of_range, not a parse_error (found by the response fuzz
  // target; it escaped as an exception that named no file).
  std::ofstream(dir / "overflow.json") << R"({"type":"camera-response","bits":7e77777})";
  try {
    load_response(dir / "overflow.json");
    ADD_FAILURE() << "accepted a number beyond a double";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("overflow.json"), std::string::npos) << e.what();
  }
}

TEST(HdrMerge, VersionOneResponseFilesStillLoad) {
  // A response saved before issue 13: no "version", no noise model, no observations.
  TempDir dir;
  ResponseCurve c = true_response(SyntheticCamera{film_response, 1, 8, 0, 1});
  json j = c.to_json();
  j.erase("version");
  std::ofstream(dir / "v1.json") << j.dump();
  const ResponseCurve back = load_response(dir / "v1.json");
  EXPECT_TRUE(back.noise.empty());
  EXPECT_LT(response_log_rms(c, back, 0, 255), 1e-12);
  // Version 2 (a noise model without code_noise) keeps its model, code noise 0; version 3 keeps
  // code_noise; a newer version is refused with a message.
  c.noise = NoiseModel{12.5, 0.75, 0.01, 1.5, "given"};
  json j2 = c.to_json();
  j2["version"] = 2;
  j2["noise"].erase("code_noise");
  std::ofstream(dir / "v2.json") << j2.dump();
  const ResponseCurve v2 = load_response(dir / "v2.json");
  EXPECT_EQ(v2.noise.gain, 12.5);
  EXPECT_EQ(v2.noise.read_noise, 0.75);
  EXPECT_EQ(v2.noise.code_noise, 0.0);
  save_response(c, dir / "v3.json");
  const ResponseCurve v3 = load_response(dir / "v3.json");
  EXPECT_EQ(v3.noise.code_noise, 1.5);
  j["version"] = ResponseCurve::kVersion + 1;
  std::ofstream(dir / "v4.json") << j.dump();
  EXPECT_THROW(load_response(dir / "v4.json"), Error);
}

TEST(HdrMerge, ReadsExifExposureTime) {
  TempDir dir;
  Image img(8, 4);
  for (auto& p : img.pixels) p = Rgb(0.3f);
  SyntheticCamera cam{film_response, 1, 8, 0, 1};
  BracketImages b = synthesize_brackets(img, {1.0}, cam);
  for (const char* name : {"e.jpg", "e.tif"}) {
    write_codes(dir / name, b, 0, 1.0 / 125);
    ImageInfo info = read_image_info(dir / name);
    EXPECT_NEAR(info.exposure_time, 1.0 / 125, 1e-6) << name;
  }
}

// A bracketed manifest on disk: PNG (8-bit, exposures in the manifest) or TIFF (16-bit, EXIF only).
fs::path write_bracketed_capture(const fs::path& dir, const SyntheticSet& s, const std::string& ext, bool exif) {
  json m = {{"units", "mm"}, {"projection", "equirect"}, {"probes", json::array()}};
  fs::create_directories(dir / "brackets");
  for (size_t k = 0; k < s.sets.size(); ++k) {
    json p = {{"id", "q" + std::to_string(k)}, {"position", {100.0 * k, 50.0 * (k % 2), 0.0}}};
    for (size_t j = 0; j < s.exposures.size(); ++j) {
      std::string name = "brackets/q" + std::to_string(k) + "_" + std::to_string(j) + ext;
      write_codes(dir / name, s.sets[k], j, exif ? s.exposures[j] : 0);
      json bj = {{"image", name}};
      if (!exif) bj["exposure"] = s.exposures[j];
      p["brackets"].push_back(bj);
    }
    m["probes"].push_back(p);
  }
  std::ofstream(dir / "manifest.json") << m.dump(1);
  return dir / "manifest.json";
}

TEST(HdrMerge, BracketedManifestLoadsAndMergeCommandWrites) {
  PF_REQUIRE_DATA(data, "two_lights");
  SyntheticSet s = make_set(data, 8);
  TempDir dir;
  fs::path man = write_bracketed_capture(dir.path() / "cap", s, ".png", false);
  Capture cap = load_capture(man);
  ASSERT_EQ(cap.probes.size(), 3u);
  RatioStats rs = ratio_stats(cap.probes[0].image.to_image(), s.truth[0], s.cam, s.exposures);
  EXPECT_LT(rs.median_error, 0.02);
  // Merged into a scratch file instead of memory (issue [10], `build --resident-probes`): the same
  // response and the same pixels.
  CaptureLoadOptions to_file;
  to_file.spill = true;
  to_file.spill_dir = dir.path();
  const Capture streamed = load_capture(man, to_file);
  ASSERT_TRUE(probes_spilled(streamed));
  EXPECT_EQ(streamed.manifest.extra["merged_response"], cap.manifest.extra["merged_response"]);
  for (size_t i = 0; i < cap.probes.size(); ++i)
    EXPECT_EQ(streamed.probes[i].image.to_image().pixels, cap.probes[i].image.to_image().pixels) << i;

  auto r = testing::run_cli({"merge", man.string(), "-o", (dir / "hdr").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Manifest out = load_manifest(dir / "hdr" / "manifest.json");
  ASSERT_EQ(out.probes.size(), 3u);
  EXPECT_EQ(out.probes[1].id, "q1");
  EXPECT_DOUBLE_EQ(out.probes[1].position.x, 100.0);
  EXPECT_DOUBLE_EQ(out.probes[1].position.y, 50.0);
  Image q0 = read_image(out.probes[0].image);
  EXPECT_EQ(q0.width, s.truth[0].width);
  EXPECT_TRUE(fs::exists(dir / "hdr" / "response.json"));
  EXPECT_NE(r.out.find("saturated"), std::string::npos);

  // Reusing the saved response gives the same probes, byte for byte, every probe; info accepts the
  // bracketed manifest.
  auto r2 = testing::run_cli({"merge", man.string(), "-o", (dir / "hdr2").string(), "--response",
                              (dir / "hdr" / "response.json").string()});
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_NE(r2.out.find("reused"), std::string::npos) << r2.out;
  auto bytes = [](const fs::path& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  for (const auto& p : out.probes) {
    const fs::path a = dir / "hdr" / "probes" / (p.id + ".exr"), b = dir / "hdr2" / "probes" / (p.id + ".exr");
    const Image ia = read_image(a), ib = read_image(b);
    ASSERT_EQ(ia.size(), ib.size()) << p.id;
    size_t differ = 0;
    for (size_t i = 0; i < ia.size(); ++i) differ += !(ia.pixels[i] == ib.pixels[i]);
    EXPECT_EQ(differ, 0u) << p.id << ": pixels that differ after reusing the response";
    EXPECT_TRUE(bytes(a) == bytes(b)) << p.id << ": EXR files differ";
  }
  auto ri = testing::run_cli({"info", man.string()});
  EXPECT_EQ(ri.exit_code, 0) << ri.err;
  auto rp = testing::run_cli({"probe", man.string(), "--field", "nearest", "--at", "0,0,0", "--size", "32x16", "-o",
                              (dir / "p.exr").string()});
  EXPECT_EQ(rp.exit_code, 0) << rp.err;
  EXPECT_TRUE(fs::exists(dir / "p.exr"));
}

TEST(HdrMerge, SixteenBitTiffWithExifExposures) {
  PF_REQUIRE_DATA(data, "two_lights");
  SyntheticSet s = make_set(data, 16);
  s.sets.resize(1);
  s.truth.resize(1);
  TempDir dir;
  fs::path man = write_bracketed_capture(dir.path(), s, ".tif", true);
  Capture cap = load_capture(man);
  RatioStats rs = ratio_stats(cap.probes[0].image.to_image(), s.truth[0], s.cam, s.exposures);
  EXPECT_LT(rs.median_error, 0.02);
}

TEST(HdrMerge, BadBracketsGiveOneLineErrors) {
  TempDir dir;
  Image img(16, 8);
  for (auto& p : img.pixels) p = Rgb(0.3f);
  SyntheticCamera cam{film_response, 1, 8, 0.5, 1};
  BracketImages a = synthesize_brackets(img, {0.5, 1.0}, cam);
  BracketImages small = synthesize_brackets(Image(8, 4), {1.0}, cam);
  write_codes(dir / "a0.png", a, 0);
  write_codes(dir / "a1.png", a, 1);
  write_codes(dir / "small.png", small, 0);
  auto manifest = [&](const std::string& name, const json& brackets) {
    json m = {{"probes", {{{"id", "p0"}, {"position", {0, 0, 0}}, {"brackets", brackets}}}}};
    std::ofstream(dir / name) << m.dump();
    return (dir / name).string();
  };
  struct Case {
    std::string manifest, expect;
  } cases[] = {
      {manifest("missing.json", {{{"image", "a0.png"}, {"exposure", 0.5}}, {{"image", "nope.png"}, {"exposure", 1}}}),
       "nope.png"},
      {manifest("sizes.json", {{{"image", "a0.png"}, {"exposure", 0.5}}, {{"image", "small.png"}, {"exposure", 1}}}),
       "small.png"},
      {manifest("noexp.json", {{{"image", "a0.png"}, {"exposure", 0.5}}, {{"image", "a1.png"}}}), "exposure"},
      {manifest("oneexp.json", {{{"image", "a0.png"}, {"exposure", 0.5}}, {{"image", "a1.png"}, {"exposure", 0.5}}}),
       "two different exposure"},
  };
  for (const auto& c : cases) {
    auto r = testing::run_cli({"merge", c.manifest, "-o", (dir / "out").string()});
    EXPECT_EQ(r.exit_code, 1) << c.manifest;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_LE(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out" / "manifest.json"));
  }
  // info merges on load and refuses the same way.
  auto ri = testing::run_cli({"info", cases[1].manifest});
  EXPECT_EQ(ri.exit_code, 1);
  EXPECT_NE(ri.err.find("small.png"), std::string::npos) << ri.err;
}

}  // namespace
}  // namespace pf
