// The checks before OpenImageIO opens an image (io/image_sniff.h): content against name, and the PNG
// chunk structure whose damage libpng would report on stderr itself.
#include "io/image_sniff.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iterator>

#include "core/error.h"
#include "io/image_bytes.h"
#include "io/image_io.h"
#include "testing/testing.h"

namespace pf {
namespace {
namespace fs = std::filesystem;

std::vector<uint8_t> small_png() {
  Image img(8, 4);
  img.at(2, 1) = Rgb(0.5f, 0.25f, 1.f);
  return png_bytes(img);
}

// The error the check throws for these bytes named `name`, or "" when they pass.
std::string refusal(const std::vector<uint8_t>& v, const std::string& name = "x.png") {
  try {
    check_image_bytes(v.data(), v.size(), name, image_kind_of_name(name));
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ImageSniff, KindsByMagicAndName) {
  auto png = small_png();
  EXPECT_EQ(image_kind_of_bytes(png.data(), png.size()), ImageKind::png);
  auto exr = exr_bytes(Image(4, 2));
  EXPECT_EQ(image_kind_of_bytes(exr.data(), exr.size()), ImageKind::exr);
  const uint8_t jpeg[] = {0xff, 0xd8, 0xff, 0xe0}, junk[] = {'a', 'b', 'c', 'd'};
  EXPECT_EQ(image_kind_of_bytes(jpeg, 4), ImageKind::jpeg);
  EXPECT_EQ(image_kind_of_bytes(junk, 4), ImageKind::unknown);
  EXPECT_EQ(image_kind_of_bytes(png.data(), 7), ImageKind::unknown);  // signature cut short
  EXPECT_EQ(image_kind_of_name("a/B.EXR"), ImageKind::exr);
  EXPECT_EQ(image_kind_of_name("a.jpeg"), ImageKind::jpeg);
  EXPECT_EQ(image_kind_of_name("a.tga"), ImageKind::unknown);
}

TEST(ImageSniff, GoodPngPasses) {
  EXPECT_EQ(refusal(small_png()), "");
  EXPECT_EQ(refusal(small_png(), "texture"), "");  // no extension: any kind
}

TEST(ImageSniff, ContentAgainstName) {
  EXPECT_NE(refusal(small_png(), "p.exr").find("p.exr: the content is PNG, not OpenEXR as the name says"), std::string::npos);
  auto exr = exr_bytes(Image(4, 2));
  EXPECT_NE(refusal(exr, "b.png").find("b.png: the content is OpenEXR, not PNG"), std::string::npos);
  EXPECT_EQ(refusal(exr, "p.exr"), "");
  const std::vector<uint8_t> junk(64, 0x5a);
  EXPECT_EQ(refusal(junk, "p.exr"), "");  // unknown content: OpenImageIO's own one-line error
}

TEST(ImageSniff, DamagedPngsAreRefusedNamingTheFile) {
  const auto good = small_png();
  auto cut = good;
  cut.resize(good.size() / 2);
  EXPECT_NE(refusal(cut).find("x.png: damaged PNG"), std::string::npos) << refusal(cut);
  auto no_iend = good;
  no_iend.resize(good.size() - 12);
  EXPECT_NE(refusal(no_iend).find("no IEND"), std::string::npos) << refusal(no_iend);
  // Every single flipped bit after the signature is caught (CRC, length, type or IHDR check).
  for (size_t i = 8; i < good.size(); ++i) {
    auto v = good;
    v[i] ^= 0x04;
    EXPECT_NE(refusal(v).find("damaged PNG"), std::string::npos) << "byte " << i;
  }
  std::vector<uint8_t> junk(good.begin(), good.begin() + 8);
  for (char c : std::string(" not really")) junk.push_back(static_cast<uint8_t>(c));
  EXPECT_NE(refusal(junk).find("damaged PNG"), std::string::npos) << refusal(junk);
}

TEST(ImageSniff, FilesAreCheckedBeforeDecoding) {
  testing::TempDir tmp;
  auto v = small_png();
  v[v.size() / 2] ^= 0x01;
  std::ofstream(tmp / "b.png", std::ios::binary).write(reinterpret_cast<const char*>(v.data()), v.size());
  EXPECT_THROW(check_image_file(tmp / "b.png"), Error);
  try {
    read_image(tmp / "b.png");
    ADD_FAILURE() << "a damaged PNG was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("b.png: damaged PNG"), std::string::npos) << e.what();
  }
  write_png(tmp / "g.png", Image(8, 4));
  EXPECT_NO_THROW(check_image_file(tmp / "g.png"));
  EXPECT_EQ(read_image(tmp / "g.png").width, 8);
}

// OpenEXR 3.1 allocated what an attribute's size said before reading it: 1.6 GB and > 5 s for a 1 kB
// file in the probe fuzz target (its artifact stated 0x6100006f bytes for Exif:ImageHistory).
TEST(ImageSniff, ExrAttributeSizesMustFitTheFile) {
  testing::TempDir tmp;
  write_exr(tmp / "g.exr", Image(8, 4));
  std::ifstream in(tmp / "g.exr", std::ios::binary);
  const std::vector<uint8_t> good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(good.size(), 64u);
  EXPECT_EQ(refusal(good, "g.exr"), "");
  // The first attribute: name and type end in NULs after the 8-byte preamble, then its size.
  size_t at = 8;
  for (int nul = 0; nul < 2; ++at)
    if (good[at] == 0) ++nul;
  auto with_size = [&](uint32_t n) {
    auto v = good;
    for (int k = 0; k < 4; ++k) v[at + k] = static_cast<uint8_t>(n >> (8 * k));
    return v;
  };
  const std::string huge = refusal(with_size(0x6100006fu), "g.exr");
  EXPECT_NE(huge.find("g.exr: damaged OpenEXR header: attribute"), std::string::npos) << huge;
  EXPECT_NE(huge.find("states 1627390063 bytes"), std::string::npos) << huge;
  EXPECT_NE(refusal(with_size(0x80000000u), "g.exr").find("states -2147483648 bytes"), std::string::npos);
  // Cut inside the header (the attribute values come first, the pixels after): refused too.
  std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<long>(at) + 2);
  EXPECT_NE(refusal(cut, "g.exr").find("damaged OpenEXR header"), std::string::npos) << refusal(cut, "g.exr");
  // A file goes through the same check before OpenImageIO opens it.
  auto v = with_size(0x6100006fu);
  std::ofstream(tmp / "b.exr", std::ios::binary).write(reinterpret_cast<const char*>(v.data()), v.size());
  try {
    read_image(tmp / "b.exr");
    ADD_FAILURE() << "read an EXR whose attribute states 1.6 GB";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("b.exr: damaged OpenEXR header"), std::string::npos) << e.what();
  }
}

// A value OpenEXR reads by its type must fill the size the file states (the probe fuzz target's
// slow input: a channel list without its end made OpenEXR read the next bytes as a 1.9 GB
// attribute). The walk finds each attribute by its name.
TEST(ImageSniff, ExrTypedValuesMustFillTheirStatedSize) {
  testing::TempDir tmp;
  write_exr(tmp / "g.exr", Image(8, 4));
  std::ifstream in(tmp / "g.exr", std::ios::binary);
  const std::vector<uint8_t> good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(refusal(good, "g.exr"), "");
  // The byte just after "NAME\0TYPE\0" (the key, both NULs included): the attribute's 4-byte size.
  auto size_at = [&](const std::string& key) {
    const auto it = std::search(good.begin(), good.end(), key.begin(), key.end());
    EXPECT_NE(it, good.end()) << key;
    return static_cast<size_t>(it - good.begin()) + key.size();
  };
  auto with = [&](size_t at, uint32_t n) {
    auto v = good;
    for (int k = 0; k < 4; ++k) v[at + k] = static_cast<uint8_t>(n >> (8 * k));
    return v;
  };
  const size_t box = size_at(std::string("dataWindow\0box2i\0", 17));
  const std::string r1 = refusal(with(box, 15), "g.exr");
  EXPECT_NE(r1.find("attribute dataWindow (box2i) states 15 bytes, the type has 16"), std::string::npos) << r1;
  const size_t ch = size_at(std::string("channels\0chlist\0", 16));
  const uint32_t n = uint32_t(good[ch]) | uint32_t(good[ch + 1]) << 8;
  const std::string r2 = refusal(with(ch, n - 1), "g.exr");
  EXPECT_NE(r2.find("attribute channels (chlist) states"), std::string::npos) << r2;
  // The list's end byte turned into a name: the list runs past its stated size.
  auto v = good;
  v[ch + 4 + n - 1] = 'X';
  const std::string r3 = refusal(v, "g.exr");
  EXPECT_NE(r3.find("its channel list does not end within them"), std::string::npos) << r3;
  // A preview attribute put first: 12 bytes hold a 1x1 preview, not a 2x1 one.
  auto with_preview = [&](uint8_t w) {
    std::vector<uint8_t> a = {'p', 'v', 0, 'p', 'r', 'e', 'v', 'i', 'e', 'w', 0, 12, 0, 0, 0, w, 0, 0, 0, 1, 0, 0, 0,
                              9, 9, 9, 9};
    auto out = good;
    out.insert(out.begin() + 8, a.begin(), a.end());
    return out;
  };
  EXPECT_EQ(refusal(with_preview(1), "g.exr"), "");
  const std::string r4 = refusal(with_preview(2), "g.exr");
  EXPECT_NE(r4.find("attribute pv (preview) states 12 bytes, its preview is 2x1 pixels"), std::string::npos) << r4;
}

// OpenEXR sized its line buffers by the data window when the file was opened: a 670-byte file
// whose dataWindow said 983072x1 took 250 MB and 5.6 s in the probe fuzz target. The header walk
// applies --max-pixels to the window and to a tile size before OpenImageIO opens the file.
TEST(ImageSniff, ExrDataWindowAndTilesAreBoundedBeforeOpening) {
  testing::TempDir tmp;
  write_exr(tmp / "g.exr", Image(8, 4));
  std::ifstream in(tmp / "g.exr", std::ios::binary);
  const std::vector<uint8_t> good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string key("dataWindow\0box2i\0", 17);
  const size_t box = static_cast<size_t>(std::search(good.begin(), good.end(), key.begin(), key.end()) - good.begin()) +
                     key.size() + 4;  // past the size: xmin ymin xmax ymax
  ASSERT_LT(box + 16, good.size());
  auto with_xmax = [&](int32_t xmax) {
    auto v = good;
    for (int k = 0; k < 4; ++k) v[box + 8 + k] = static_cast<uint8_t>(static_cast<uint32_t>(xmax) >> (8 * k));
    return v;
  };
  auto refused = [](const std::vector<uint8_t>& v, uint64_t max_pixels) -> std::string {
    try {
      check_image_bytes(v.data(), v.size(), "g.exr", ImageKind::exr, max_pixels);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(refused(good, 32), "");  // 8x4 is at the limit
  EXPECT_EQ(refused(good, 31), "g.exr: image size 8x4 exceeds the limit of 31 pixels (--max-pixels)");
  EXPECT_EQ(refused(with_xmax(983071), 512 * 512),
            "g.exr: image size 983072x4 exceeds the limit of 262144 pixels (--max-pixels)");
  EXPECT_EQ(refused(with_xmax(983071), UINT64_MAX), "");  // no limit given: the walk alone passes it
  EXPECT_EQ(refused(with_xmax(-2), UINT64_MAX), "g.exr: damaged OpenEXR header: image size -1x4 has no pixels");
  // A tiles attribute put first: 1024x1024 tiles are over a limit of 512x512 pixels.
  std::vector<uint8_t> tiles = {'t', 'i', 'l', 'e', 's', 0, 't', 'i', 'l', 'e', 'd', 'e', 's', 'c', 0, 9, 0, 0, 0,
                                0,   4,   0,   0,   0,   4, 0,   0,   0};
  tiles.push_back(0);  // one level
  auto tiled = good;
  tiled.insert(tiled.begin() + 8, tiles.begin(), tiles.end());
  EXPECT_EQ(refused(tiled, 512 * 512), "g.exr: tile size 1024x1024 exceeds the limit of 262144 pixels (--max-pixels)");
  EXPECT_EQ(refused(tiled, 1024 * 1024), "");
  // The loader applies its --max-pixels the same way, so the file never reaches OpenEXR.
  auto v = with_xmax(983071);
  std::ofstream(tmp / "w.exr", std::ios::binary).write(reinterpret_cast<const char*>(v.data()), v.size());
  const uint64_t before = max_image_pixels();
  set_max_image_pixels(512 * 512);
  try {
    read_image(tmp / "w.exr");
    ADD_FAILURE() << "read an EXR whose data window is over --max-pixels";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("w.exr: image size 983072x4 exceeds the limit"), std::string::npos) << e.what();
  }
  set_max_image_pixels(before);
}

}  // namespace
}  // namespace pf
