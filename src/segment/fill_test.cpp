#include "segment/fill.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include <cmath>

namespace pf {
namespace {

// The fill as it was before it inpainted only a rectangle around the mask: Telea on the whole image.
Image fill_whole_image(const Image& img, const std::vector<uint8_t>& mask) {
  Image out = img;
  cv::Mat m(img.height, img.width, CV_8U), grown;
  for (int k = 0; k < img.width * img.height; ++k) m.data[k] = mask[k] ? 255 : 0;
  cv::dilate(m, grown, cv::Mat::ones(3, 3, CV_8U));
  for (int ch = 0; ch < 3; ++ch) {
    cv::Mat src(img.height, img.width, CV_32F), dst;
    for (int k = 0; k < img.width * img.height; ++k) src.at<float>(k) = img.pixels[k][ch];
    cv::inpaint(src, grown, dst, 3, cv::INPAINT_TELEA);
    for (int k = 0; k < img.width * img.height; ++k)
      if (grown.data[k]) out.pixels[k][ch] = std::max(0.0f, dst.at<float>(k));
  }
  return out;
}

// A textured probe-sized image with two "lights": a disc inside and a block touching the top edge.
TEST(Fill, RectangleAroundTheMaskGivesTheWholeImageInpainting) {
  const int W = 256, H = 128;
  Image img(W, H);
  std::vector<uint8_t> mask(size_t(W) * H, 0);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const float v = 0.5f + 0.4f * std::sin(0.31f * c) * std::cos(0.17f * r) + 0.002f * ((c * 37 + r * 11) % 53);
      img.at(c, r) = Rgb(v, 0.8f * v, 1.1f * v);
      const bool disc = (c - 150) * (c - 150) + (r - 70) * (r - 70) < 36;
      const bool block = c >= 20 && c < 31 && r < 5;
      if (disc || block) {
        mask[size_t(r) * W + c] = 1;
        img.at(c, r) = Rgb(500.0f);
      }
    }
  const Image want = fill_whole_image(img, mask);
  const Image got = fill_direct_pixels(img, to_pixel_mask(mask));
  int replaced = 0;
  for (size_t k = 0; k < img.size(); ++k) {
    for (int ch = 0; ch < 3; ++ch) ASSERT_EQ(got.pixels[k][ch], want.pixels[k][ch]) << "pixel " << k << " channel " << ch;
    replaced += got.pixels[k][0] != img.pixels[k][0];
  }
  EXPECT_GT(replaced, 150);  // the lights and their one-pixel rims were filled
  for (size_t k = 0; k < img.size(); ++k)
    if (mask[k]) EXPECT_LT(got.pixels[k][0], 500.0f);
}

TEST(Fill, NoMaskNoChange) {
  Image img(8, 4);
  for (size_t k = 0; k < img.size(); ++k) img.pixels[k] = Rgb(float(k));
  const Image got = fill_direct_pixels(img, PixelMask(img.size(), false));
  for (size_t k = 0; k < img.size(); ++k) EXPECT_EQ(got.pixels[k][1], float(k));
}

}  // namespace
}  // namespace pf
