#include "field/field_builder.h"

#include <algorithm>

#include <tbb/parallel_for.h>

#include "core/error.h"
#include "core/progress.h"
#include "io/pfield.h"
#include "field/nonuniform_field.h"
#include "segment/fill.h"

namespace pf {
namespace {

// capture_power of indirect_capture(cap, masks), one probe at a time: the filled copy of a probe
// lives only while its power is summed, not a second copy of the whole capture.
double filled_power(const Capture& cap, const PixelMasks& masks, bool progress) {
  std::vector<double> per(cap.probes.size(), 0);
  Progress bar("indirect fill", static_cast<int64_t>(per.size()), progress);
  tbb::parallel_for(size_t(0), per.size(), [&](size_t i) {
    const ProbeImage& img = cap.probes[i].image;
    per[i] = i < masks.size() && !masks[i].empty() ? probe_power(fill_direct_pixels(img, masks[i]), cap.map)
                                                   : probe_power(img, cap.map);
    img.release_pages();
    bar.advance();
  });
  bar.done();
  return mean_power(per);
}

}  // namespace

FieldBuildResult build_field(const Capture& cap, const std::filesystem::path& output, const FieldBuildOptions& o) {
  if (output.extension() != ".pfield") throw Error("build: the output must end in .pfield: " + output.string());
  using Clock = std::chrono::steady_clock;
  auto secs = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  FieldBuildResult r;
  auto t1 = Clock::now();
  r.direct = build_direct(cap, o.direct);
  r.seconds_direct = secs(t1);
  // Occluders first: their unshadowed samples are the direct part the file stores.
  PfieldWriter writer;
  OccluderSet occluders;
  if (o.occluders) {
    auto t4 = Clock::now();
    OccluderOptions oo = o.occluder_options;
    oo.progress = o.direct.progress;
    OccluderBuildResult occ = build_occluders(cap, r.direct.direct, r.direct.split.threshold, oo);
    r.direct.direct = std::move(occ.direct);
    occluders = occ.occluders;
    r.occluder_report = std::move(occ.report);
    release_probe_pages(cap);  // the sweeps read the directions around each light, in any order
    if (!occ.occluders.empty()) {
      ByteWriter ow;
      occ.occluders.serialize(ow);
      writer.add_chunk(fourcc("OCCL"), std::move(ow.data()));
      // Layers of oriented clusters (an extended light on a plane of its own, above every layer)
      // are cast by this build's query only: the chunk that lists them is required, so an older
      // reader refuses the file instead of dropping their shadows after the samples were unshadowed.
      std::vector<uint32_t> oriented;
      for (const auto& l : occ.occluders.layers)
        if (r.direct.direct.clusters()[l.cluster].oriented) oriented.push_back(static_cast<uint32_t>(l.cluster));
      if (!oriented.empty()) {
        ByteWriter cw;
        cw.u32(static_cast<uint32_t>(oriented.size()));
        for (uint32_t c : oriented) cw.u32(c);
        writer.add_chunk(fourcc("OCOR"), std::move(cw.data()));
      }
    }
    r.seconds_occluders = secs(t4);
  }
  // The indirect part's power (it sets how often the field samples each part): the bounding mesh's
  // texture seen from its centre, or, without the mesh, the probes with their direct pixels filled
  // (that fill is what the uniform indirect part reads at load time; on 100 probes of 1024 x 512 it
  // takes longer than the whole direct part, so a mesh build does not pay it).
  double ipower = 0;
  // Indirect part: the bounding mesh with its HDR texture ("INDR" chunk), built from the pixels the
  // direct part does not hold.
  if (o.indirect) {
    auto t3 = Clock::now();
    IndirectOptions io = o.indirect_options;
    if (o.size_target > 0 && cap.raw_bytes() > 0) {
      ByteWriter w;
      r.direct.direct.serialize(w);
      const double direct_fraction =
          static_cast<double>(w.data().size()) / static_cast<double>(cap.raw_bytes());
      io.size_budget = std::max(0.01, o.size_target - direct_fraction - 0.003);
    }
    // Leaves and plates in front of the lights are not the room: their stereo points stay out of
    // the bounding mesh.
    if (!occluders.empty()) io.exclude_point = [&](const Vec3& p) { return occluders.holds(cap.plane, p); };
    // The masks are not needed after this: the indirect part grows them in place.
    r.indirect.emplace(build_indirect(cap, std::move(r.direct.used_masks), io));
    writer.add_chunk(fourcc("INDR"), r.indirect->serialise());
    ipower = r.indirect->power();
    r.seconds_indirect = secs(t3);
  } else {
    auto t2 = Clock::now();
    ipower = filled_power(cap, r.direct.used_masks, o.direct.progress);
    r.seconds_fill = secs(t2);
  }
  r.file_bytes = write_pfield(output, cap, r.direct, ipower, std::move(writer), r.occluder_report);
  PfieldReader rd(output);
  r.direct_bytes = rd.chunk(fourcc("DIRC")).size();
  if (rd.has(fourcc("INDR"))) r.indirect_bytes = rd.chunk(fourcc("INDR")).size();
  if (rd.has(fourcc("OCCL"))) r.occluder_bytes = rd.chunk(fourcc("OCCL")).size();
  return r;
}

}  // namespace pf
