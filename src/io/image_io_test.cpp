#include "io/image_io.h"

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "testing/testing.h"

namespace pf {
namespace {

// Writes a w x h image of nc half-float channels whose value at (pixel i, channel k) is f(i, k).
template <class F>
void write_half(const std::filesystem::path& path, int w, int h, int nc, F f) {
  std::vector<float> px(size_t(w) * h * nc);
  for (size_t i = 0; i < size_t(w) * h; ++i)
    for (int k = 0; k < nc; ++k) px[i * nc + k] = f(i, k);
  OIIO::ImageSpec spec(w, h, nc, OIIO::TypeDesc::HALF);
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out && out->open(path.string(), spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) &&
              out->close());
}

TEST(ReadImage, RgbaDecodesTheColourChannelsAndClampsNegatives) {
  testing::TempDir tmp;
  auto path = tmp / "rgba.exr";
  // Alpha is dropped; a NaN there is not the image's radiance and must not count.
  write_half(path, 8, 4, 4, [](size_t i, int k) {
    if (k == 3) return i == 5 ? std::numeric_limits<float>::quiet_NaN() : 1.0f;
    if (i == 3 && k == 1) return -0.5f;
    return 0.25f * static_cast<float>(k + 1) + static_cast<float>(i);
  });
  Image img = read_image(path);
  ASSERT_EQ(img.width, 8);
  ASSERT_EQ(img.height, 4);
  for (size_t i = 0; i < img.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      float want = (i == 3 && k == 1) ? 0.0f : 0.25f * static_cast<float>(k + 1) + static_cast<float>(i);
      EXPECT_EQ(img.pixels[i][k], want) << i << " " << k;
    }
}

TEST(ReadImage, GreyIsReplicated) {
  testing::TempDir tmp;
  auto path = tmp / "grey.exr";
  write_half(path, 6, 3, 1, [](size_t i, int) { return i == 7 ? -1.0f : 0.5f + static_cast<float>(i); });
  Image img = read_image(path);
  ASSERT_EQ(img.size(), 18u);
  for (size_t i = 0; i < img.size(); ++i) {
    float want = i == 7 ? 0.0f : 0.5f + static_cast<float>(i);
    EXPECT_EQ(img.pixels[i], Rgb(want)) << i;
  }
}

TEST(ReadImage, NonFiniteValuesAreAnErrorNamingTheFileAndTheCount) {
  testing::TempDir tmp;
  auto path = tmp / "bad.exr";
  write_half(path, 8, 4, 3, [](size_t i, int k) {
    if (i == 2 && k == 0) return std::numeric_limits<float>::infinity();
    if (i == 30 && k == 2) return std::numeric_limits<float>::quiet_NaN();
    if (i == 31 && k == 1) return -std::numeric_limits<float>::infinity();
    return 1.0f;
  });
  try {
    read_image(path);
    FAIL() << "accepted non-finite pixels";
  } catch (const Error& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("bad.exr"), std::string::npos) << msg;
    EXPECT_NE(msg.find("3 NaN or Inf"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace pf
