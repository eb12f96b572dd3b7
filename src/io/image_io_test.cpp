// Image reading (io/image_io.h): the header limit, channel handling and reading from memory.
#include "io/image_io.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <fstream>
#include <iterator>

#include "core/error.h"
#include "testing/testing.h"

namespace pf {
namespace {
namespace fs = std::filesystem;

// Restores the process-wide settings a test changes.
struct Restore {
  ~Restore() {
    set_max_image_pixels(kDefaultMaxImagePixels);
    set_memory_images(nullptr);
  }
};

void write_grey_alpha_png(const fs::path& p, int w, int h) {
  std::vector<uint8_t> px(w * h * 2);
  for (int i = 0; i < w * h; ++i) px[2 * i] = static_cast<uint8_t>(10 + i), px[2 * i + 1] = 200;
  auto out = OIIO::ImageOutput::create(p.string());
  ASSERT_TRUE(out);
  ASSERT_TRUE(out->open(p.string(), OIIO::ImageSpec(w, h, 2, OIIO::TypeDesc::UINT8)));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  out->close();
}

std::vector<uint8_t> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Grey + alpha brackets: every channel is the grey code (the alpha used to land in G and B).
TEST(ImageIo, GreyAlphaCodesAreGrey) {
  testing::TempDir tmp;
  write_grey_alpha_png(tmp / "g.png", 4, 2);
  ImageInfo info;
  auto codes = read_image_codes(tmp / "g.png", &info);
  ASSERT_EQ(codes.size(), 4u * 2 * 3);
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(codes[i * 3 + k], 10 + i) << i << " " << k;
}

TEST(ImageIo, MaxPixelsIsCheckedFromTheHeader) {
  Restore restore;
  testing::TempDir tmp;
  write_exr(tmp / "p.exr", Image(32, 16));
  set_max_image_pixels(32 * 16);
  EXPECT_EQ(read_image(tmp / "p.exr").width, 32);
  set_max_image_pixels(32 * 16 - 1);
  try {
    read_image(tmp / "p.exr");
    ADD_FAILURE() << "an image over the limit was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("p.exr: image size 32x16 exceeds"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_image_info(tmp / "p.exr"), Error);
  EXPECT_GE(kDefaultMaxImagePixels, uint64_t(16384) * 8192);
}

TEST(ImageIo, MemoryImagesReplaceTheFileSystem) {
  Restore restore;
  testing::TempDir tmp;
  Image img(8, 4);
  img.at(3, 2) = Rgb(2.f, 3.f, 4.f);
  write_exr(tmp / "p.exr", img);
  std::map<std::string, std::vector<uint8_t>> files{{"/nowhere/p.exr", bytes_of(tmp / "p.exr")}};
  set_memory_images(&files);
  Image got = read_image("/nowhere/p.exr");
  EXPECT_EQ(got.pixels, img.pixels);
  EXPECT_THROW(read_image(tmp / "p.exr"), Error);  // not in the map: not read from disk
}

TEST(ImageIo, TexturesFromMemoryHonourTheLimit) {
  Restore restore;
  testing::TempDir tmp;
  write_grey_alpha_png(tmp / "t.png", 6, 3);
  auto png = bytes_of(tmp / "t.png");
  Image8 t = decode_image_8bit(png.data(), png.size(), "t.png");
  EXPECT_EQ(t.width, 6);
  EXPECT_EQ(t.channels, 2);
  EXPECT_EQ(t.pixels[0], 10);
  set_max_image_pixels(17);
  EXPECT_THROW(decode_image_8bit(png.data(), png.size(), "t.png"), Error);
  EXPECT_THROW(decode_image_8bit(png.data(), 3, "t.png"), Error);
}

}  // namespace
}  // namespace pf
