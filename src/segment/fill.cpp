#include "segment/fill.h"

#include <tbb/parallel_for.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "core/progress.h"

namespace pf {

// The rectangle around the mask's pixels, widened by `margin` and clipped to the image.
cv::Rect mask_bounds(const cv::Mat& mask, int margin) {
  cv::Rect box = cv::boundingRect(mask);
  box.x -= margin, box.y -= margin, box.width += 2 * margin, box.height += 2 * margin;
  return box & cv::Rect(0, 0, mask.cols, mask.rows);
}

Image fill_direct_pixels(const ProbeImage& img, const PixelMask& mask) {
  return fill_direct_pixels(img.to_image(), mask);
}

Image fill_direct_pixels(Image out, const PixelMask& mask) {
  const Image& img = out;  // each channel is read whole before it is written
  bool any = false;
  for (auto m : mask) any |= m != 0;
  if (!any) return out;
  cv::Mat m(img.height, img.width, CV_8U);
  for (int k = 0; k < img.width * img.height; ++k) m.data[k] = mask[k] ? 255 : 0;
  // Grow the mask by one pixel: the rims of lights are partly covered pixels just under the threshold.
  cv::Mat grown;
  cv::dilate(m, grown, cv::Mat::ones(3, 3, CV_8U));
  // Telea's inpainting reads known pixels within its radius (3) of the mask and marches a band a few
  // radii wide outside it: on a rectangle 16 pixels wider than the mask on every side it gives the
  // same values as on the whole probe, at the cost of the lights' area rather than the probe's (a
  // 2048x1024 probe took about 1 s).
  const cv::Rect box = mask_bounds(grown, 16);
  const cv::Mat grown_box = grown(box);
  for (int ch = 0; ch < 3; ++ch) {
    cv::Mat src(box.height, box.width, CV_32F), dst;
    for (int y = 0; y < box.height; ++y)
      for (int x = 0; x < box.width; ++x) src.at<float>(y, x) = img.at(box.x + x, box.y + y)[ch];
    // Inpaint from the pixels around the grown mask, but only replace the direct pixels and the rim.
    cv::inpaint(src, grown_box, dst, 3, cv::INPAINT_TELEA);
    for (int y = 0; y < box.height; ++y)
      for (int x = 0; x < box.width; ++x)
        if (grown_box.at<uint8_t>(y, x)) out.at(box.x + x, box.y + y)[ch] = std::max(0.0f, dst.at<float>(y, x));
  }
  return out;
}

Capture indirect_capture(const Capture& cap, const PixelMasks& masks, bool progress) {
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
