// .pfield files (io/pfield, field/nonuniform_field): the container as given, then, with its payload
// size and checksum repaired so that mutations reach the chunks, META, DIRC, OCCL and INDR, and a few
// queries of the parts read (an index that passed the reader must not crash a lookup). The capture a
// .pfield names is not opened (no file access).
#include <cstdint>
#include <cstring>
#include <vector>

#include "direct/direct_light.h"
#include "field/nonuniform_field.h"
#include "fuzz_common.h"
#include "indirect/indirect_light.h"
#include "io/pfield.h"

namespace {
using namespace pf;

void query(const DirectLight& d) {
  const Vec3 o = d.plane().origin;
  for (int k = 0; k < 4; ++k) {
    Vec3 x = o + Vec3(37.0 * k, -11.0 * k, 5.0 * k), w = normalize(Vec3(0.3 * k - 0.4, 0.2, 1.0 - 0.5 * k));
    d.Li(x, w);
    if (auto s = d.Sample(x, Vec2(0.25 * k + 0.1, 0.7))) d.Pdf(x, s->w);
  }
}

void query(const IndirectLight& l) {
  const Vec3 o = l.centre();
  for (int k = 0; k < 4; ++k) {
    Vec3 w = normalize(Vec3(0.3 * k - 0.4, 0.2, 1.0 - 0.5 * k));
    l.Li(o, w);
    if (auto s = l.Sample(o, Vec3(0, 0, 1), Vec2(0.25 * k + 0.1, 0.7))) l.Pdf(o, Vec3(0, 0, 1), s->w);
  }
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pf::fuzz::init();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  pf::fuzz::refused_or_read([&] { PfieldReader raw(bytes, "/fuzz/field.pfield"); });
  constexpr size_t kHeader = 20, kTrailer = 4;
  if (size >= kHeader + kTrailer) {
    uint64_t payload = size - kHeader - kTrailer;
    std::memcpy(bytes.data() + 12, &payload, 8);
    uint32_t crc = crc32(std::span<const uint8_t>(bytes).first(size - kTrailer));
    std::memcpy(bytes.data() + size - kTrailer, &crc, 4);
  }
  std::unique_ptr<PfieldReader> rd;
  pf::fuzz::refused_or_read([&] { rd = std::make_unique<PfieldReader>(std::move(bytes), "/fuzz/field.pfield"); });
  if (!rd) return 0;
  pf::fuzz::refused_or_read([&] { read_pfield_meta(*rd); });
  size_t clusters = 0;
  pf::fuzz::refused_or_read([&] {
    if (rd->has(fourcc("DIRC"))) {
      DirectLight d = read_pfield_direct(*rd, 0);
      clusters = d.clusters().size();
      query(d);
    }
  });
  // The occluder layers (OCCL), checked against the direct part's cluster count as a field load does.
  pf::fuzz::refused_or_read([&] {
    if (rd->has(fourcc("OCCL"))) read_pfield_occluders(*rd, clusters);
  });
  pf::fuzz::refused_or_read([&] {
    if (rd->has(fourcc("INDR"))) query(IndirectLight::deserialise(rd->chunk(fourcc("INDR")), "/fuzz/field.pfield: chunk INDR"));
  });
  return 0;
}
