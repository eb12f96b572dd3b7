#include "field/nonuniform_field.h"
#include "indirect/indirect_light.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "direct/direct_builder.h"
#include "field/probe_fields.h"
#include "segment/fill.h"

namespace pf {
namespace fs = std::filesystem;

NonUniformField::NonUniformField(std::shared_ptr<const DirectLight> direct,
                                 std::shared_ptr<const IlluminationField> indirect, double p_direct)
    : direct_(std::move(direct)), indirect_(std::move(indirect)), p_direct_(std::clamp(p_direct, 0.0, 1.0)) {
  if (direct_->empty()) p_direct_ = 0;
}

Rgb NonUniformField::Li(const Vec3& x, const Vec3& w) const { return direct_->Li(x, w) + indirect_->Li(x, w); }

void NonUniformField::Li(std::span<const Vec3> x, std::span<const Vec3> w, std::span<Rgb> out) const {
  indirect_->Li(x, w, out);
  for (size_t i = 0; i < out.size(); ++i) out[i] += direct_->Li(x[i], w[i]);
}

std::optional<LightSample> NonUniformField::Sample(const Vec3& x, const Vec3& n, Vec2 u) const {
  std::optional<Vec3> w;
  if (u.x < p_direct_) {
    auto s = direct_->Sample(x, Vec2(std::min(u.x / p_direct_, 1.0 - 1e-12), u.y));
    if (s) w = s->w;
  } else {
    double q = 1 - p_direct_;
    auto s = indirect_->Sample(x, n, Vec2(std::min((u.x - p_direct_) / q, 1.0 - 1e-12), u.y));
    if (s) w = s->w;
  }
  if (!w) return std::nullopt;
  LightSample s;
  s.w = *w;
  s.pdf = Pdf(x, n, *w);
  if (!(s.pdf > 0)) return std::nullopt;
  s.L = Li(x, *w);
  return s;
}

double NonUniformField::Pdf(const Vec3& x, const Vec3& n, const Vec3& w) const {
  double p = 0;
  if (p_direct_ > 0) p += p_direct_ * direct_->Pdf(x, w);
  if (p_direct_ < 1) p += (1 - p_direct_) * indirect_->Pdf(x, n, w);
  return p;
}

namespace {

template <class Img>
double power_of(const Img& img, const SphereMap& map) {
  double power = 0;
  for (int r = 0; r < img.height; ++r) {
    double row = 0;
    for (int c = 0; c < img.width; ++c) row += luminance(img.at(c, r)) * map.pixel_solid_angle(c, r);
    power += row;
  }
  return power;
}

}  // namespace

double probe_power(const Image& img, const SphereMap& map) { return power_of(img, map); }
double probe_power(const ProbeImage& img, const SphereMap& map) { return power_of(img, map); }

double mean_power(const std::vector<double>& per_probe) {
  double s = 0;
  for (double v : per_probe) s += v;
  return per_probe.empty() ? 0 : s / static_cast<double>(per_probe.size());
}

double capture_power(const Capture& cap) {
  std::vector<double> per(cap.probes.size(), 0);
  tbb::parallel_for(size_t(0), cap.probes.size(), [&](size_t i) { per[i] = probe_power(cap.probes[i].image, cap.map); });
  return mean_power(per);
}

size_t write_pfield(const fs::path& path, const Capture& cap, const DirectBuildResult& b, double indirect_power,
                    PfieldWriter writer, const nlohmann::json& occluder_report) {
  nlohmann::json meta;
  std::error_code ec;
  fs::path mp = cap.manifest.path.empty() ? fs::path() : fs::absolute(cap.manifest.path, ec);
  meta["manifest"] = mp.string();
  meta["units"] = cap.manifest.units;
  meta["threshold"] = std::isfinite(b.split.threshold) ? nlohmann::json(b.split.threshold) : nlohmann::json(nullptr);
  meta["has_direct"] = b.split.has_direct && !b.direct.empty();
  meta["probes"] = cap.probes.size();
  meta["width"] = cap.width();
  meta["height"] = cap.height();
  meta["dropped_blobs"] = b.dropped_blobs;
  meta["direct_power"] = b.direct.total_power();
  meta["indirect_power"] = indirect_power;
  // The camera response the probes were merged with (bracketed manifests; capture/hdr_merge.h).
  if (cap.manifest.extra.contains("merged_response")) meta["response"] = cap.manifest.extra["merged_response"];
  const auto& h = b.split.histogram;
  nlohmann::json rep;
  rep["histogram"] = {{"log10_min", h.log_min}, {"log10_max", h.log_max}, {"counts", h.counts},
                      {"crest", h.crest}, {"trough", h.trough}, {"second_crest", h.second_crest}};
  rep["threshold_overridden"] = b.split.threshold_overridden;
  rep["direct_pixels"] = b.direct_rays;
  rep["direct_pixels_used"] = b.rays_used;
  rep["dropped_rays"] = b.dropped_rays;
  rep["dropped_power_share"] = dropped_share(b);
  rep["blobs"] = b.blobs;
  rep["points_before_decimation"] = b.points_before_decimation;
  rep["points"] = b.points;
  if (!occluder_report.is_null()) rep["occluders"] = occluder_report;
  // Not in OCCL, whose layout older readers check to the byte: a reader without it casts today's
  // softer shadows from the whole extent.
  if (const OccluderSet* occ = b.direct.occluders(); occ && !occ->empty()) {
    nlohmann::json scales = nlohmann::json::array();
    for (const auto& l : occ->layers) scales.push_back({l.cluster, l.emitter_scale});
    meta["occluder_emitter_scale"] = scales;
  }
  // No timings here: the same capture gives the same file, byte for byte.
  meta["report"] = rep;
  // Every chunk of the file is one a reader must understand (a reader that does not know one refuses
  // the file rather than silently ignoring, say, a response curve the field's values depend on). A
  // chunk added later that old readers may skip would simply not be listed.
  std::vector<std::string> required = writer.chunk_names();
  for (const char* id : {"META", "DIRC"})
    if (std::find(required.begin(), required.end(), id) == required.end()) required.push_back(id);
  meta["required_chunks"] = required;
  std::string text = meta.dump();
  writer.add_chunk(fourcc("META"), std::vector<uint8_t>(text.begin(), text.end()));
  ByteWriter dw;
  b.direct.serialize(dw);
  writer.add_chunk(fourcc("DIRC"), std::move(dw.data()));
  return writer.write(path);
}

namespace {
// The chunks this build understands. A file naming another one in META's "required_chunks" was
// written by a newer probefield whose field depends on it: refused with a message saying so.
const std::vector<std::string> kKnownChunks = {"META", "DIRC", "INDR", "OCCL", "OCOR"};

void check_required_chunks(const PfieldReader& rd, const nlohmann::json& j, const std::string& ctx) {
  if (!j.contains("required_chunks") || !j["required_chunks"].is_array())
    throw Error(ctx + ": version 2 file without a required_chunks list (corrupt)");
  for (const auto& id : j["required_chunks"]) {
    if (!id.is_string()) throw Error(ctx + ": required_chunks holds a non-string (corrupt)");
    const std::string s = id.get<std::string>();
    if (std::find(kKnownChunks.begin(), kKnownChunks.end(), s) == kKnownChunks.end())
      throw Error(rd.path().string() + ": needs chunk '" + s +
                  "', which this build of probefield does not know (written by a newer version?)");
    if (s.size() != 4 || !rd.has(FourCC{s[0], s[1], s[2], s[3]}))
      throw Error(rd.path().string() + ": required chunk '" + s + "' is missing (corrupt)");
  }
}
// META's "occluder_emitter_scale": [[cluster, scale], ...] (absent in files before it: 1).
void apply_emitter_scales(const PfieldReader& rd, OccluderSet* s) {
  auto bytes = rd.chunk(fourcc("META"));
  nlohmann::json j = nlohmann::json::parse(bytes.begin(), bytes.end(), nullptr, false);
  if (!j.is_object() || !j.contains("occluder_emitter_scale")) return;
  const auto& a = j["occluder_emitter_scale"];
  const std::string bad = rd.path().string() + ": chunk META: malformed occluder_emitter_scale (corrupt)";
  if (!a.is_array()) throw Error(bad);
  for (const auto& e : a) {
    if (!e.is_array() || e.size() != 2 || !e[0].is_number_integer() || !e[1].is_number()) throw Error(bad);
    const double v = e[1].get<double>();
    if (!(v >= 0 && v <= 1)) throw Error(bad);
    for (auto& l : s->layers)
      if (l.cluster == e[0].get<int>()) l.emitter_scale = v;
  }
}
}  // namespace

PfieldMeta read_pfield_meta(const PfieldReader& rd) {
  auto bytes = rd.chunk(fourcc("META"));
  const std::string ctx = rd.path().string() + ": chunk META";
  nlohmann::json j = nlohmann::json::parse(bytes.begin(), bytes.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw Error(ctx + ": not valid JSON (corrupt)");
  PfieldMeta m;
  try {
    m.manifest = j.at("manifest").get<std::string>();
    m.units = j.at("units").get<std::string>();
    m.threshold = j.at("threshold").is_null() ? INFINITY : j.at("threshold").get<double>();
    m.has_direct = j.at("has_direct").get<bool>();
    m.probes = j.at("probes").get<size_t>();
    m.width = j.at("width").get<int>();
    m.height = j.at("height").get<int>();
    m.dropped_blobs = j.at("dropped_blobs").get<std::vector<std::pair<int, int>>>();
    m.direct_power = j.at("direct_power").get<double>();
    m.indirect_power = j.at("indirect_power").get<double>();
    if (j.contains("report")) m.report = j["report"];
    if (j.contains("response")) m.response = j["response"];
  } catch (const nlohmann::json::exception& e) {
    throw Error(ctx + ": missing or malformed field (" + std::string(e.what()) + ")");
  }
  if (!(m.threshold > 0)) throw Error(ctx + ": threshold must be positive (corrupt)");
  if (rd.version() >= 2) check_required_chunks(rd, j, ctx);
  return m;
}

namespace {
// "OCOR": the clusters whose layers lie under an oriented plane (u32 count, u32 indices). Its
// presence is what an older reader refuses; this one checks that it names oriented clusters with
// layers.
void check_oriented_layers(const PfieldReader& rd, const DirectLight& d) {
  const std::string bad = rd.path().string() + ": chunk OCOR: ";
  ByteReader r = rd.reader(fourcc("OCOR"));
  const uint32_t n = r.u32();
  if (n == 0 || n > d.clusters().size()) throw Error(bad + "bad cluster count (corrupt)");
  const OccluderSet* occ = d.occluders();
  for (uint32_t k = 0; k < n; ++k) {
    const uint32_t c = r.u32();
    const bool layered = occ && std::any_of(occ->layers.begin(), occ->layers.end(),
                                            [&](const OccluderLayer& l) { return l.cluster == static_cast<int>(c); });
    if (c >= d.clusters().size() || !d.clusters()[c].oriented || !layered)
      throw Error(bad + "cluster " + std::to_string(c) + " is not an oriented cluster with a layer (corrupt)");
  }
  if (r.remaining() != 0) throw Error(bad + "trailing bytes (corrupt)");
}
}  // namespace

DirectLight read_pfield_direct(const PfieldReader& rd, size_t probes) {
  ByteReader r = rd.reader(fourcc("DIRC"));
  DirectLight d = DirectLight::deserialize(r, probes, rd.version());
  if (rd.has(fourcc("OCCL")))
    d.set_occluders(std::make_shared<const OccluderSet>(read_pfield_occluders(rd, d.clusters().size())));
  if (rd.has(fourcc("OCOR"))) check_oriented_layers(rd, d);
  return d;
}

OccluderSet read_pfield_occluders(const PfieldReader& rd, size_t clusters) {
  if (!rd.has(fourcc("OCCL"))) return {};
  ByteReader r = rd.reader(fourcc("OCCL"));
  OccluderSet s = OccluderSet::deserialize(r, clusters);
  apply_emitter_scales(rd, &s);
  return s;
}

std::shared_ptr<const Capture> load_pfield_capture(const PfieldReader& rd, const PfieldMeta& m, bool images) {
  if (m.manifest.empty() || !fs::exists(m.manifest))
    throw Error(rd.path().string() + ": the capture it was built from (" + m.manifest.string() +
                ") is not there any more (moved or deleted); rebuild with probefield build");
  CaptureLoadOptions lo;
  lo.load_images = images;
  auto cap = std::make_shared<Capture>(load_capture(m.manifest, lo));
  if (cap->probes.size() != m.probes || cap->width() != m.width || cap->height() != m.height)
    throw Error(rd.path().string() + ": the capture " + m.manifest.string() +
                " changed since the field was built (probe count or size differ); rebuild with probefield build");
  return cap;
}

std::unique_ptr<NonUniformField> open_nonuniform_field(const PfieldReader& rd, const PfieldMeta& m,
                                                       std::shared_ptr<const Capture> cap) {
  auto direct = std::make_shared<DirectLight>(read_pfield_direct(rd, cap->probes.size()));
  std::shared_ptr<const IlluminationField> indirect;
  if (rd.has(fourcc("INDR"))) {
    // The bounding mesh with its HDR texture (indirect/indirect_light.h).
    indirect = std::make_shared<IndirectLight>(
        IndirectLight::deserialise(rd.chunk(fourcc("INDR")), rd.path().string() + ": chunk INDR"));
  } else if (m.has_direct && std::isfinite(m.threshold)) {
    auto masks = used_direct_masks(*cap, m.threshold, m.dropped_blobs);
    auto icap = std::make_shared<Capture>(indirect_capture(*cap, masks, true));
    indirect = std::make_shared<UniformLightField>(icap);
  } else {
    indirect = std::make_shared<UniformLightField>(cap);
  }
  double total = m.direct_power + m.indirect_power;
  // The direct part gets its share of the power, kept within [0.1, 0.9] so neither part is starved.
  double p = total > 0 ? std::clamp(m.direct_power / total, 0.1, 0.9) : 0.0;
  if (direct->empty()) p = 0;
  return std::make_unique<NonUniformField>(std::move(direct), std::move(indirect), p);
}

}  // namespace pf

namespace pf {

std::vector<const DirectCluster*> clusters_by_power(const DirectLight& direct) {
  std::vector<const DirectCluster*> cl;
  for (const auto& c : direct.clusters()) cl.push_back(&c);
  std::stable_sort(cl.begin(), cl.end(),
                   [](const DirectCluster* a, const DirectCluster* b) { return luminance(a->power) > luminance(b->power); });
  return cl;
}

nlohmann::ordered_json lights_document(const DirectLight& direct, const std::string& units) {
  nlohmann::ordered_json j;
  j["units"] = units;
  j["lights"] = nlohmann::ordered_json::array();
  for (const auto* c : clusters_by_power(direct)) {
    nlohmann::ordered_json l;
    l["position"] = {c->position.x, c->position.y, c->position.z};
    l["plane"] = c->oriented ? "oriented" : "parallel";
    // The emitter faces the probes: its normal is the plane normal reversed.
    if (c->oriented) l["normal"] = {-c->frame.normal.x, -c->frame.normal.y, -c->frame.normal.z};
    l["extent"] = nlohmann::ordered_json::array();
    for (const auto& e : c->extent) l["extent"].push_back({e.x, e.y, e.z});
    l["hull_area"] = c->hull_area;
    l["power"] = {c->power.r, c->power.g, c->power.b};
    l["rays"] = c->rays;
    l["points"] = c->points.size();
    j["lights"].push_back(l);
  }
  return j;
}

}  // namespace pf
