// Capture manifests and positions files (io/manifest): JSON with NaN tokens, ids, positions,
// world_from_camera, brackets. Positions kind, so no image is looked for on disk; then the capture
// plane fit that every loaded manifest goes through.
#include <cstdint>
#include <string>

#include "capture/capture.h"
#include "fuzz_common.h"
#include "io/manifest.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pf::fuzz::init();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  pf::fuzz::refused_or_read([&] {
    pf::Manifest m = pf::parse_manifest(text, "/fuzz/manifest.json", pf::ManifestKind::Positions);
    std::vector<pf::Vec3> positions;
    for (const auto& p : m.probes) positions.push_back(p.position * m.mm_per_unit);
    pf::fit_capture_plane(positions);
  });
  return 0;
}
