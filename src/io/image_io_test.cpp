// Image reading (io/image_io.h): the header limit, channel handling and reading from memory.
#include "io/image_io.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>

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
  OIIO::ImageSpec spec(w, h, 2, OIIO::TypeDesc::UINT8);
  spec.attribute("oiio:UnassociatedAlpha", 1);  // the codes as a camera stores them, not un-premultiplied
  ASSERT_TRUE(out->open(p.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  out->close();
}

std::vector<uint8_t> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Grey + alpha brackets: every channel is the grey code (the alpha used to land in G and B).
// The loader turns OpenEXR's pool off for its parallel reads; whatever the caller had set comes back.
TEST(ImageIo, ScopedExrThreadsRestoresTheCallersValue) {
  int before = 0;
  OIIO::getattribute("exr_threads", before);
  OIIO::attribute("exr_threads", 3);
  {
    const ScopedExrThreads off(-1);
    int inside = 0;
    OIIO::getattribute("exr_threads", inside);
    EXPECT_EQ(inside, -1);
    testing::TempDir tmp;
    Image img(8, 4);
    for (size_t k = 0; k < img.size(); ++k) img.pixels[k] = Rgb(float(k), 1.0f, 0.5f);
    write_exr(tmp / "a.exr", img);
    EXPECT_EQ(read_probe_image(tmp / "a.exr")[31].r, 31.0f);  // reads still work without the pool
  }
  int after = 0;
  OIIO::getattribute("exr_threads", after);
  EXPECT_EQ(after, 3);
  OIIO::attribute("exr_threads", before);
}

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

// OpenImageIO decoded a striped TIFF into a buffer of RowsPerStrip rows even where that is more than
// the image's height: the probe fuzz target's 296-byte TIFF (64544x3 pixels, 28265 rows a strip)
// asked for 5.5 GB. The strip is bounded by --max-pixels as the image is; TIFFs as OpenImageIO
// writes them (32 rows a strip, so more than a 16-row image has) still read at the limit.
TEST(ImageIo, TiffStripsAreBoundedLikeTheImage) {
  Restore restore;
  const fs::path bad = fs::path(PROBEFIELD_SOURCE_DIR) / "src/io/testdata/rows_per_strip_over_height.tif";
  for (uint64_t limit : {uint64_t(512 * 512), kDefaultMaxImagePixels}) {
    set_max_image_pixels(limit);
    try {
      read_image(bad);
      ADD_FAILURE() << "read a TIFF whose strip is 64544x28265";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("rows_per_strip_over_height.tif: TIFF strip of 64544x28265 pixels"),
                std::string::npos)
          << e.what();
    }
  }
  testing::TempDir tmp;
  for (int height : {16, 300}) {
    const std::string path = (tmp / ("t" + std::to_string(height) + ".tif")).string();
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out);
    const OIIO::ImageSpec spec(32, height, 3, OIIO::TypeDesc::FLOAT);
    std::vector<float> px(static_cast<size_t>(32) * height * 3, 0.25f);
    ASSERT_TRUE(out->open(path, spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
    out->close();
    set_max_image_pixels(static_cast<uint64_t>(32) * height);
    EXPECT_EQ(read_image(path).height, height);
  }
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

// Both readers: read_image's floats, read_probe_image's halves (as floats). The checks are the same
// code for neither, so each test runs both.
struct Reader {
  const char* name;
  Image (*read)(const fs::path&);
};
const Reader kReaders[] = {{"read_image", [](const fs::path& p) { return read_image(p); }},
                           {"read_probe_image", [](const fs::path& p) { return read_probe_image(p).to_image(); }}};

TEST(ReadImage, RgbaDecodesTheColourChannelsAndClampsNegatives) {
  testing::TempDir tmp;
  auto path = tmp / "rgba.exr";
  // Alpha is dropped; a NaN there is not the image's radiance and must not count.
  write_half(path, 8, 4, 4, [](size_t i, int k) {
    if (k == 3) return i == 5 ? std::numeric_limits<float>::quiet_NaN() : 1.0f;
    if (i == 3 && k == 1) return -0.5f;
    return 0.25f * static_cast<float>(k + 1) + static_cast<float>(i);
  });
  for (const Reader& rd : kReaders) {
    Image img = rd.read(path);
    ASSERT_EQ(img.width, 8) << rd.name;
    ASSERT_EQ(img.height, 4) << rd.name;
    for (size_t i = 0; i < img.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        float want = (i == 3 && k == 1) ? 0.0f : 0.25f * static_cast<float>(k + 1) + static_cast<float>(i);
        EXPECT_EQ(img.pixels[i][k], want) << rd.name << " " << i << " " << k;
      }
  }
}

TEST(ReadImage, GreyIsReplicated) {
  testing::TempDir tmp;
  auto path = tmp / "grey.exr";
  write_half(path, 6, 3, 1, [](size_t i, int) { return i == 7 ? -1.0f : 0.5f + static_cast<float>(i); });
  for (const Reader& rd : kReaders) {
    Image img = rd.read(path);
    ASSERT_EQ(img.size(), 18u) << rd.name;
    for (size_t i = 0; i < img.size(); ++i) {
      float want = i == 7 ? 0.0f : 0.5f + static_cast<float>(i);
      EXPECT_EQ(img.pixels[i], Rgb(want)) << rd.name << " " << i;
    }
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
  for (const Reader& rd : kReaders) {
    try {
      rd.read(path);
      ADD_FAILURE() << rd.name << " accepted non-finite pixels";
    } catch (const Error& e) {
      std::string msg = e.what();
      EXPECT_NE(msg.find("bad.exr"), std::string::npos) << rd.name << ": " << msg;
      EXPECT_NE(msg.find("3 NaN or Inf"), std::string::npos) << rd.name << ": " << msg;
    }
  }
}

// The OpenEXR layouts the readers meet: scanline files of three or four channels in one format go
// through OpenEXR's own read, tiled files, mixed channel formats and a data window off the origin
// through read_image; each gives the channels' values (negatives clamped).
TEST(ReadImage, EveryExrLayoutReadsItsColourChannels) {
  testing::TempDir tmp;
  auto value = [](size_t i, int k) { return i == 4 && k == 2 ? -2.0f : 0.5f * static_cast<float>(k + 1) + static_cast<float>(i); };
  struct Layout {
    const char* name;
    int nc;
    OIIO::TypeDesc type;
    bool tiled, mixed, offset;
  };
  const Layout layouts[] = {{"float_rgba", 4, OIIO::TypeDesc::FLOAT, false, false, false},
                            {"float_rgb_tiled", 3, OIIO::TypeDesc::FLOAT, true, false, false},
                            {"half_rgb_tiled", 3, OIIO::TypeDesc::HALF, true, false, false},
                            {"mixed_rgb", 3, OIIO::TypeDesc::FLOAT, false, true, false},
                            {"float_rgb_window", 3, OIIO::TypeDesc::FLOAT, false, false, true},
                            {"half_rgba_window", 4, OIIO::TypeDesc::HALF, false, false, true}};
  const int w = 20, h = 12;
  for (const Layout& l : layouts) {
    const auto path = tmp / (std::string(l.name) + ".exr");
    std::vector<float> px(size_t(w) * h * l.nc);
    for (size_t i = 0; i < size_t(w) * h; ++i)
      for (int k = 0; k < l.nc; ++k) px[i * l.nc + k] = value(i, k);
    OIIO::ImageSpec spec(w, h, l.nc, l.type);
    if (l.tiled) spec.tile_width = spec.tile_height = 8;
    if (l.mixed) spec.channelformats = {OIIO::TypeDesc::HALF, OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::FLOAT};
    if (l.offset) spec.x = 3, spec.y = 7, spec.full_width = w + 10, spec.full_height = h + 10;
    auto out = OIIO::ImageOutput::create(path.string());
    ASSERT_TRUE(out && out->open(path.string(), spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) &&
                out->close())
        << l.name;
    for (const Reader& rd : kReaders) {
      const Image img = rd.read(path);
      ASSERT_EQ(img.width, w) << l.name << " " << rd.name;
      ASSERT_EQ(img.height, h) << l.name << " " << rd.name;
      size_t wrong = 0;
      for (size_t i = 0; i < img.size(); ++i)
        for (int k = 0; k < 3; ++k) wrong += img.pixels[i][k] != std::max(0.0f, value(i, k));
      EXPECT_EQ(wrong, 0u) << l.name << " " << rd.name;
    }
  }
}

// A half file stays half (6 bytes a pixel) and reads as the very floats read_image gives, over every
// finite half there is: subnormals, -0, the largest, and the negatives (clamped to +0); a float file
// stays float.
TEST(ReadProbeImage, HalfFilesStayHalfWithTheFloatReadsValues) {
  testing::TempDir tmp;
  auto path = tmp / "all.exr";
  const int w = 256, h = 84;  // 3 x 21504 channels: every finite half (63488) at least once
  std::vector<uint16_t> bits;
  for (uint32_t b = 0; b < 65536; ++b)
    if ((b & 0x7c00) != 0x7c00) bits.push_back(static_cast<uint16_t>(b));
  write_half(path, w, h, 3, [&](size_t i, int k) { return imath_half_to_float(bits[(3 * i + k) % bits.size()]); });
  const ProbeImage probe = read_probe_image(path);
  const Image floats = read_image(path);
  EXPECT_TRUE(probe.is_half());
  EXPECT_EQ(probe.bytes(), size_t(w) * h * 6);
  ASSERT_EQ(probe.size(), floats.size());
  size_t zeros = 0;
  for (size_t i = 0; i < floats.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const float a = probe[i][k], b = floats.pixels[i][k];
      ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << i << " " << k << ": " << a << " vs " << b;
      zeros += a == 0 && !std::signbit(a);
    }
  EXPECT_GE(zeros, 31744u);  // +0 and the 31743 negatives, which became +0
  write_exr(tmp / "f.exr", floats);
  const ProbeImage f = read_probe_image(tmp / "f.exr");
  EXPECT_FALSE(f.is_half());
  EXPECT_EQ(f.bytes(), size_t(w) * h * 12);
}

}  // namespace
}  // namespace pf
