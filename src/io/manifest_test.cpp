#include "io/manifest.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "testing/testing.h"

namespace pf {
namespace {

Manifest parse(const std::string& text, ManifestKind kind = ManifestKind::Positions) {
  return parse_manifest(text, "m.json", kind);
}

std::string error_of(const std::string& text, ManifestKind kind = ManifestKind::Positions) {
  try {
    parse(text, kind);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Manifest, ParsesUnitsProjectionAndProbes) {
  Manifest m = parse(R"({"units":"cm","projection":"angular","probes":[{"id":"a","position":[1,2,3]},
                       {"id":"b","position":[4,5,6],"image":"x/b.exr"}]})");
  EXPECT_EQ(m.units, "cm");
  EXPECT_DOUBLE_EQ(m.mm_per_unit, 10.0);
  EXPECT_EQ(m.projection, Projection::Angular);
  ASSERT_EQ(m.probes.size(), 2u);
  EXPECT_EQ(m.probes[1].position, Vec3(4, 5, 6));
  EXPECT_EQ(m.probes[1].image, std::filesystem::path("x/b.exr"));
  EXPECT_FALSE(m.has_images());
}

TEST(Manifest, ErrorsNameTheFileAndProbe) {
  EXPECT_NE(error_of(R"({"probes":[{"id":"a","position":[0,0,0]},{"id":"a","position":[1,0,0]}]})")
                .find("m.json: probe a: duplicate id"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"probes":[{"id":"a","position":[0,0,0]},{"id":"b","position":[0,0,0]}]})")
                .find("probes a and b are at the same position"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"probes":[{"id":"q","position":[NaN,0,0]}]})").find("probe q: position is not finite"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"probes":[{"id":"q","position":[1e999,0,0]}]})").find("not finite"), std::string::npos);
  EXPECT_NE(error_of(R"({"probes":[{"id":"q","position":[0,0]}]})").find("probe q"), std::string::npos);
  EXPECT_NE(error_of(R"({"probes":[]})").find("no probes"), std::string::npos);
  EXPECT_NE(error_of(R"({"units":"inch","probes":[{"id":"a","position":[0,0,0]}]})").find("unknown units"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"projection":"fisheye","probes":[{"id":"a","position":[0,0,0]}]})")
                .find("unknown projection"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"probes":[{"id":"a","position":[0,0,0]})").find("malformed JSON"), std::string::npos);
  EXPECT_NE(error_of(R"({"world_from_camera":[[1,0,0],[0,1,0],[0,0,2]],"probes":[{"id":"a","position":[0,0,0]}]})")
                .find("not a rotation"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"world_from_camera":[[-1,0,0],[0,1,0],[0,0,1]],"probes":[{"id":"a","position":[0,0,0]}]})")
                .find("determinant"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"probes":[{"id":"a","position":[0,0,0],"image":"none.exr"}]})", ManifestKind::Capture)
                .find("probe a: image not found"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"probes":[{"id":"a","position":[0,0,0]}]})", ManifestKind::Capture).find("no \"image\""),
            std::string::npos);
  // Every message is one line.
  EXPECT_EQ(error_of(R"({"probes":[{"id":"a","position":[0,0,0]})").find('\n'), std::string::npos);
}

TEST(Manifest, RotationPerCaptureAndPerProbe) {
  Manifest m = parse(R"({"world_from_camera":[[0,-1,0],[1,0,0],[0,0,1]],
     "probes":[{"id":"a","position":[0,0,0]},{"id":"b","position":[1,0,0],"world_from_camera":[[1,0,0],[0,1,0],[0,0,1]]}]})");
  EXPECT_FALSE(m.probes[0].world_from_camera.is_identity());
  EXPECT_TRUE(m.probes[1].world_from_camera.is_identity());
  Vec3 x = m.probes[0].world_from_camera * Vec3(1, 0, 0);
  EXPECT_NEAR(x.y, 1, 1e-12);
}

TEST(Manifest, SaveAndLoadRoundTrip) {
  testing::TempDir tmp;
  Manifest m = parse(R"({"units":"m","probes":[{"id":"a","position":[0.5,0.25,0]},{"id":"b","position":[1,0,0]}]})");
  m.probes[0].image = tmp / "probes" / "a.exr";
  save_manifest(m, tmp / "out.json");
  Manifest back = load_manifest(tmp / "out.json", ManifestKind::Positions);
  EXPECT_EQ(back.units, "m");
  EXPECT_EQ(back.probes[0].position, Vec3(0.5, 0.25, 0));
  EXPECT_EQ(std::filesystem::weakly_canonical(back.probes[0].image),
            std::filesystem::weakly_canonical(tmp / "probes" / "a.exr"));
}

}  // namespace
}  // namespace pf
