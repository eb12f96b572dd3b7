// The build from probes held as halves (core/probe_image.h) against the same probes held as floats.
#include "field/field_builder.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <fstream>
#include <iterator>

#include "indirect/synthetic_room.h"
#include "io/manifest.h"
#include "testing/testing.h"

namespace pf {
namespace {
namespace fs = std::filesystem;

std::vector<char> pfield_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A 3x3 capture of the lit synthetic room written as half-float EXR, as real captures are stored.
fs::path write_half_room(const fs::path& dir, int w, int h) {
  SyntheticRoom room;
  fs::create_directories(dir / "probes");
  Manifest m;
  m.path = dir / "manifest.json";
  const SphereMap map(Projection::Equirect, w, h);
  for (int i = 0; i < 9; ++i) {
    ProbeEntry e;
    e.id = "p" + std::to_string(i);
    e.position = Vec3(-300 + 300 * (i % 3), -300 + 300 * (i / 3), 0);
    e.image = dir / "probes" / (e.id + ".exr");
    std::vector<float> px(size_t(w) * h * 3);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) {
        const Rgb L = room.radiance(e.position, map.pixel_direction(c, r));
        for (int ch = 0; ch < 3; ++ch) px[3 * (size_t(r) * w + c) + ch] = L[ch];
      }
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::HALF);
    auto o = OIIO::ImageOutput::create(e.image.string());
    EXPECT_TRUE(o && o->open(e.image.string(), spec) && o->write_image(OIIO::TypeDesc::FLOAT, px.data()) && o->close());
    m.probes.push_back(e);
  }
  save_manifest(m, m.path);
  return m.path;
}

// Every stage reads the same numbers from a half as from its float: the .pfield is the same file.
TEST(FieldBuilder, HalfProbesBuildTheFileTheirFloatsBuild) {
  testing::TempDir tmp;
  const Capture halves = load_capture(write_half_room(tmp.path(), 256, 128));
  ASSERT_TRUE(halves.probes[0].image.is_half());
  std::vector<Image> floats;
  for (const Probe& p : halves.probes) floats.push_back(p.image.to_image());
  const Capture as_floats = make_capture(halves.manifest, std::move(floats));
  ASSERT_FALSE(as_floats.probes[0].image.is_half());
  build_field(halves, tmp / "h.pfield", {});
  build_field(as_floats, tmp / "f.pfield", {});
  const auto a = pfield_bytes(tmp / "h.pfield"), b = pfield_bytes(tmp / "f.pfield");
  EXPECT_GT(a.size(), 1000u);
  EXPECT_TRUE(a == b) << a.size() << " vs " << b.size() << " bytes";
}

}  // namespace
}  // namespace pf
