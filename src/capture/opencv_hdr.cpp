// OpenCV's Debevec calibration and merge, wrapped for the comparisons that the capture front end is
// measured against (docs/capture.md). Not used by default: our solver and merge measured better.
#include <opencv2/core.hpp>
#include <opencv2/photo.hpp>

#include <cmath>

#include "capture/hdr_merge.h"
#include "capture/response.h"
#include "core/error.h"

namespace pf {
namespace {

// One BGR 8-bit image per exposure; the sets are stacked vertically (they must share exposures).
std::vector<cv::Mat> stacked_images(std::span<const BracketImages> sets, std::vector<float>* times) {
  const auto& first = sets[0];
  if (first.bits != 8) throw Error(first.files.front().string() + ": OpenCV's Debevec calibration takes 8-bit codes only");
  int rows = 0;
  for (const auto& s : sets) {
    // EXIF stores times as rationals: the same time read from two files may differ in the last digits.
    bool same = s.exposures.size() == first.exposures.size();
    for (size_t j = 0; same && j < s.exposures.size(); ++j)
      same = std::abs(s.exposures[j] / first.exposures[j] - 1) < 1e-3;
    if (s.bits != 8 || !same || s.width != first.width)
      throw Error(s.files.front().string() + ": OpenCV comparison needs 8-bit sets of one width and one exposure list");
    rows += s.height;
  }
  std::vector<cv::Mat> out;
  for (size_t j = 0; j < first.exposures.size(); ++j) {
    cv::Mat m(rows, first.width, CV_8UC3);
    int r0 = 0;
    for (const auto& s : sets) {
      for (int r = 0; r < s.height; ++r) {
        uint8_t* row = m.ptr<uint8_t>(r0 + r);
        for (int c = 0; c < s.width; ++c) {
          const size_t i = (static_cast<size_t>(r) * s.width + c) * 3;
          row[c * 3 + 0] = static_cast<uint8_t>(s.codes[j][i + 2]);
          row[c * 3 + 1] = static_cast<uint8_t>(s.codes[j][i + 1]);
          row[c * 3 + 2] = static_cast<uint8_t>(s.codes[j][i + 0]);
        }
      }
      r0 += s.height;
    }
    out.push_back(m);
    times->push_back(static_cast<float>(first.exposures[j]));
  }
  return out;
}

}  // namespace

ResponseCurve recover_response_opencv(std::span<const BracketImages> sets, const ResponseOptions& opts) {
  if (sets.empty()) throw Error("response recovery: no bracketed probes");
  std::vector<float> times;
  std::vector<cv::Mat> images = stacked_images(sets, &times);
  cv::Mat response;
  auto cal = cv::createCalibrateDebevec(opts.samples, static_cast<float>(opts.smoothness), false);
  cal->process(images, response, times);
  ResponseCurve c;
  c.bits = 8;
  c.smoothness = opts.smoothness;
  c.solver = "opencv";
  for (int z = 0; z < 256; ++z) c.knots.push_back(z);
  for (int ch = 0; ch < 3; ++ch) {
    c.log[ch].resize(256);
    for (int z = 0; z < 256; ++z) {
      float v = response.at<cv::Vec3f>(z, 0)[2 - ch];
      c.log[ch][z] = std::log(std::max(v, 1e-30f));
    }
    const double offset = c.log[ch][128];
    for (auto& v : c.log[ch]) v -= offset;
  }
  return c;
}

Image merge_opencv_debevec(const BracketImages& set, const ResponseCurve& curve) {
  if (curve.bits != 8) throw Error("OpenCV's MergeDebevec takes 8-bit codes only");
  std::vector<float> times;
  std::vector<cv::Mat> images = stacked_images(std::span<const BracketImages>(&set, 1), &times);
  cv::Mat response(256, 1, CV_32FC3);
  for (int z = 0; z < 256; ++z)
    for (int ch = 0; ch < 3; ++ch)
      response.at<cv::Vec3f>(z, 0)[2 - ch] = static_cast<float>(std::exp(curve.log_exposure(ch, z)));
  cv::Mat hdr;
  cv::createMergeDebevec()->process(images, hdr, times, response);
  Image out(set.width, set.height);
  for (int r = 0; r < set.height; ++r)
    for (int c = 0; c < set.width; ++c) {
      cv::Vec3f v = hdr.at<cv::Vec3f>(r, c);
      out.at(c, r) = Rgb(v[2], v[1], v[0]);
    }
  return out;
}

}  // namespace pf
