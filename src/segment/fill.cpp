#include "segment/fill.h"

#include <tbb/parallel_for.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "core/progress.h"

namespace pf {

Image fill_direct_pixels(const Image& img, const std::vector<uint8_t>& mask) {
  Image out = img;
  bool any = false;
  for (auto m : mask) any |= m != 0;
  if (!any) return out;
  cv::Mat m(img.height, img.width, CV_8U);
  for (int k = 0; k < img.width * img.height; ++k) m.data[k] = mask[k] ? 255 : 0;
  // Grow the mask by one pixel: the rims of lights are partly covered pixels just under the threshold.
  cv::Mat grown;
  cv::dilate(m, grown, cv::Mat::ones(3, 3, CV_8U));
  for (int ch = 0; ch < 3; ++ch) {
    cv::Mat src(img.height, img.width, CV_32F), dst;
    for (int k = 0; k < img.width * img.height; ++k) src.at<float>(k) = img.pixels[k][ch];
    // Inpaint from the pixels around the grown mask, but only replace the direct pixels and the rim.
    cv::inpaint(src, grown, dst, 3, cv::INPAINT_TELEA);
    for (int k = 0; k < img.width * img.height; ++k)
      if (grown.data[k]) out.pixels[k][ch] = std::max(0.0f, dst.at<float>(k));
  }
  return out;
}

Capture indirect_capture(const Capture& cap, const std::vector<std::vector<uint8_t>>& masks, bool progress) {
  Capture out = cap;
  Progress bar("indirect fill", static_cast<int64_t>(out.probes.size()), progress);
  tbb::parallel_for(size_t(0), out.probes.size(), [&](size_t i) {
    if (i < masks.size() && !masks[i].empty()) out.probes[i].image = fill_direct_pixels(cap.probes[i].image, masks[i]);
    bar.advance();
  });
  bar.done();
  return out;
}

}  // namespace pf
