#include "indirect/indirect_light.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "core/error.h"
#include "core/progress.h"
#include "io/atomic_file.h"
#include "io/image_io.h"

namespace pf {
namespace {

static_assert(std::endian::native == std::endian::little, "the payload writer assumes a little-endian host");

constexpr char kMagic[4] = {'P', 'F', 'I', 'N'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kMaxTexSide = 1 << 14;
// The mesh and its centre go to Embree as floats; Embree asserts (aborts) on a ray whose origin is not
// finite or beyond ~1.8e18, and the pfield fuzz target found a file whose centre, finite as a double,
// became infinite as a float. 1e9 capture units is 1000 km in mm: no capture comes near it.
constexpr double kMaxCoordinate = 1e9;
bool within_coordinate_bound(const Vec3& v) {
  return std::abs(v.x) <= kMaxCoordinate && std::abs(v.y) <= kMaxCoordinate && std::abs(v.z) <= kMaxCoordinate;
}
// No far limit for a ray (not kInf: direct/plane_fit.cpp has one, and the unity build of
// scripts/sanitize.sh compiles both files as one).
constexpr double kNoFarLimit = std::numeric_limits<double>::infinity();

class Writer {
 public:
  template <class T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
  std::vector<uint8_t> bytes;
};

class Reader {
 public:
  Reader(std::span<const uint8_t> b, const std::string& what) : b_(b), what_(what) {}
  template <class T>
  T get() {
    if (pos_ + sizeof(T) > b_.size()) throw Error(what_ + ": truncated indirect payload");
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  size_t remaining() const { return b_.size() - pos_; }
  const std::string& what() const { return what_; }

 private:
  std::span<const uint8_t> b_;
  size_t pos_ = 0;
  std::string what_;
};

// atan2 by a degree-9 odd minimax polynomial on [0, 1] (error below 1e-5 rad, a thousandth of a
// texel at 256 wide) and octant folding: libm's atan2f is a tenth of Li's time.
inline float fast_atan2(float y, float x) {
  float ax = std::abs(x), ay = std::abs(y);
  float mx = std::max(ax, ay), mn = std::min(ax, ay);
  if (mx == 0) return 0;
  float a = mn / mx, s = a * a;
  float r = a * (0.99986600f + s * (-0.33029950f + s * (0.18014100f + s * (-0.08513300f + s * 0.02083510f))));
  if (ay > ax) r = 1.57079637f - r;
  if (x < 0) r = 3.14159274f - r;
  return y < 0 ? -r : r;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

IndirectLight::IndirectLight(TriMesh mesh, Vec3 centre, MeshKind kind, std::string mesh_report, int tex_width,
                             int tex_height, std::vector<uint32_t> texels, double texture_sampling)
    : mesh_(std::move(mesh)),
      centre_(centre),
      kind_(kind),
      mesh_report_(std::move(mesh_report)),
      texels_(std::move(texels)),
      texture_(tex_width, tex_height),
      tex_map_(Projection::Equirect, tex_width, tex_height),
      alpha_(std::clamp(texture_sampling, 0.0, 1.0)) {
  for (size_t i = 0; i < texels_.size(); ++i) texture_.pixels[i] = decode_rgb9e5(texels_[i]);
  std::vector<double> weights(texels_.size());
  double total = 0;
  for (int r = 0; r < tex_height; ++r) {
    double s = std::sin(kPi * (r + 0.5) / tex_height);
    for (int c = 0; c < tex_width; ++c) {
      size_t k = size_t(r) * tex_width + c;
      weights[k] = luminance(texture_.pixels[k]) * s;
      total += weights[k];
    }
  }
  if (total > 0) dist_ = Distribution2D(weights, tex_width, tex_height);
  else alpha_ = 0;
  for (const auto& v : mesh_.vertices) scale_ = std::max(scale_, length(v - centre_));
  normals_.reserve(mesh_.triangles.size());
  for (const auto& t : mesh_.triangles)
    normals_.push_back(normalize(cross(mesh_.vertices[t[1]] - mesh_.vertices[t[0]], mesh_.vertices[t[2]] - mesh_.vertices[t[0]])));
  tracer_ = MeshTracer(mesh_);
}

// Bilinear equirect lookup of the texture along an unnormalised direction: the hot path of Li, in
// float with two polynomial atan2 (SphereMap::lookup's double acos/atan2 and modulo wraps cost a
// third of Li).
Rgb IndirectLight::lookup_direction(const Vec3& dir) const {
  const int W = texture_.width, H = texture_.height;
  float dx = static_cast<float>(dir.x), dy = static_cast<float>(dir.y), dz = static_cast<float>(dir.z);
  float theta = fast_atan2(std::sqrt(dx * dx + dy * dy), dz);
  float phi = fast_atan2(dy, dx);
  float fx = 0.5f * W * (1.0f - phi * static_cast<float>(kInvPi)) - 0.5f;
  float fy = H * theta * static_cast<float>(kInvPi) - 0.5f;
  float x0f = std::floor(fx), y0f = std::floor(fy);
  float tx = fx - x0f, ty = fy - y0f;
  int x0 = static_cast<int>(x0f), y0 = static_cast<int>(y0f);
  int x1 = x0 + 1, y1 = y0 + 1;
  if (x0 < 0) x0 += W;
  if (x1 >= W) x1 -= W;
  if (x0 >= W) x0 -= W;
  if (x1 < 0) x1 += W;
  y0 = std::clamp(y0, 0, H - 1);
  y1 = std::clamp(y1, 0, H - 1);
  const Rgb* row0 = texture_.pixels.data() + size_t(y0) * W;
  const Rgb* row1 = texture_.pixels.data() + size_t(y1) * W;
  return (row0[x0] * (1 - tx) + row0[x1] * tx) * (1 - ty) + (row1[x0] * (1 - tx) + row1[x1] * tx) * ty;
}

double IndirectLight::power() const {
  double sum = 0;
  for (int r = 0; r < texture_.height; ++r) {
    double row = 0;
    for (int c = 0; c < texture_.width; ++c) row += luminance(texture_.at(c, r));
    sum += row * tex_map_.pixel_solid_angle(0, r);
  }
  return sum;
}

Rgb IndirectLight::radiance_at(const Vec3& s) const { return lookup_direction(s - centre_); }

double IndirectLight::depth(const Vec3& d) const {
  MeshHit h;
  return tracer_.intersect(centre_, d, 0, kNoFarLimit, &h) ? h.t : 0.0;
}

bool IndirectLight::first_exit(const Vec3& x, const Vec3& w, double t0, double* t) const {
  // A point outside the room (a virtual ground a hair below the reconstructed floor) looks through
  // the back of the surface it faces: only crossings leaving the mesh (outward normal along w) count.
  for (int k = 0; k < 16; ++k) {
    MeshHit h;
    if (!tracer_.intersect(x, w, t0, kNoFarLimit, &h)) return false;
    if (dot(normals_[h.triangle], w) >= 0) {
      *t = h.t;
      return true;
    }
    t0 = h.t * (1 + 1e-5) + 1e-6 * scale_;
  }
  return false;
}

Rgb IndirectLight::Li(const Vec3& x, const Vec3& w) const {
  double t;
  if (first_exit(x, w, 0, &t)) return radiance_at(x + w * t);
  // Outside the mesh looking away from it (or a ray grazing an edge): the texture as distant light.
  return lookup_direction(w);
}

void IndirectLight::Li(std::span<const Vec3> x, std::span<const Vec3> w, std::span<Rgb> out) const {
  double t[16];
  int tri[16];
  for (size_t b = 0; b < out.size(); b += 16) {
    int n = static_cast<int>(std::min<size_t>(16, out.size() - b));
    tracer_.intersect16(x.data() + b, w.data() + b, n, t, tri);
    for (int i = 0; i < n; ++i) {
      const Vec3 &xi = x[b + i], &wi = w[b + i];
      if (t[i] >= 0 && dot(normals_[tri[i]], wi) < 0 &&
          !first_exit(xi, wi, t[i] * (1 + 1e-5) + 1e-6 * scale_, &t[i]))
        t[i] = -1;  // entered the mesh from outside and never left it again
      out[b + i] = t[i] >= 0 ? radiance_at(xi + wi * t[i]) : lookup_direction(wi);
    }
  }
}

double IndirectLight::pdf_texture(const Vec3& x, const Vec3& w) const {
  if (alpha_ <= 0) return 0;
  // Every crossing of the ray with the mesh is a surface point the texture strategy may have drawn
  // (through the direction from the centre, unique since the mesh is star-shaped).
  double sum = 0, t0 = 0;
  int prev = -1;
  for (int k = 0; k < 64; ++k) {
    MeshHit h;
    if (!tracer_.intersect(x, w, t0, kNoFarLimit, &h)) break;
    t0 = h.t * (1 + 1e-5) + 1e-6 * scale_;
    if (h.triangle == prev) continue;
    prev = h.triangle;
    Vec3 s = x + w * h.t;
    Vec3 dc = s - centre_;
    double rc = length(dc);
    if (rc <= 0) continue;
    dc = dc / rc;
    const auto& t = mesh_.triangles[h.triangle];
    Vec3 n = normalize(cross(mesh_.vertices[t[1]] - mesh_.vertices[t[0]], mesh_.vertices[t[2]] - mesh_.vertices[t[0]]));
    double cos_x = std::abs(dot(n, w)), cos_c = std::abs(dot(n, dc));
    if (cos_x < 1e-9) continue;
    Vec2 xy = tex_map_.coordinates(dc);
    double jac = tex_map_.jacobian(xy.x, xy.y);
    if (jac <= 0) continue;
    sum += dist_.pdf(xy.x, xy.y) / jac * (h.t * h.t) / (rc * rc) * cos_c / cos_x;
  }
  return sum;
}

std::optional<LightSample> IndirectLight::Sample(const Vec3& x, const Vec3& n, Vec2 u) const {
  Vec3 w;
  const bool has_n = length_squared(n) > 0.25;
  if (u.x < alpha_) {
    u.x = std::min(u.x / alpha_, 1.0 - 1e-12);
    double pimg;
    Vec2 xy = dist_.sample(u, &pimg);
    auto d = tex_map_.direction(xy.x, xy.y);
    if (!d) return std::nullopt;
    MeshHit h;
    if (!tracer_.intersect(centre_, *d, 0, kNoFarLimit, &h)) return std::nullopt;
    Vec3 v = centre_ + *d * h.t - x;
    double l = length(v);
    if (!(l > 1e-9 * scale_)) return std::nullopt;
    w = v / l;
  } else {
    u.x = std::min((u.x - alpha_) / (1 - alpha_), 1.0 - 1e-12);
    if (has_n) {
      Vec3 t, b;
      coordinate_system(n, &t, &b);
      Vec3 l = sample_cosine_hemisphere(u);
      w = normalize(t * l.x + b * l.y + n * l.z);
    } else {
      w = sample_uniform_sphere(u);
    }
  }
  double pdf = Pdf(x, n, w);
  if (!(pdf > 0)) return std::nullopt;
  return LightSample{w, Li(x, w), pdf};
}

double IndirectLight::Pdf(const Vec3& x, const Vec3& n, const Vec3& w) const {
  const bool has_n = length_squared(n) > 0.25;
  double base = has_n ? std::max(0.0, dot(n, w)) * kInvPi : kUniformSpherePdf;
  return (1 - alpha_) * base + (alpha_ > 0 ? alpha_ * pdf_texture(x, w) : 0.0);
}

std::vector<uint8_t> IndirectLight::serialise() const {
  Writer w;
  for (char c : kMagic) w.put(c);
  w.put(kVersion);
  w.put(static_cast<uint32_t>(kind_));
  w.put(centre_.x), w.put(centre_.y), w.put(centre_.z);
  w.put(alpha_);
  w.put(static_cast<uint32_t>(mesh_.vertices.size()));
  w.put(static_cast<uint32_t>(mesh_.triangles.size()));
  w.put(static_cast<uint32_t>(texture_.width));
  w.put(static_cast<uint32_t>(texture_.height));
  w.put(static_cast<uint32_t>(mesh_report_.size()));
  for (char c : mesh_report_) w.put(c);
  for (const auto& v : mesh_.vertices)
    w.put(static_cast<float>(v.x)), w.put(static_cast<float>(v.y)), w.put(static_cast<float>(v.z));
  for (const auto& t : mesh_.triangles)
    for (int k : t) w.put(static_cast<uint32_t>(k));
  for (uint32_t t : texels_) w.put(t);
  return std::move(w.bytes);
}

IndirectLight IndirectLight::deserialise(std::span<const uint8_t> bytes, const std::string& what) {
  Reader r(bytes, what);
  for (char c : kMagic)
    if (r.get<char>() != c) throw Error(what + ": not an indirect payload (bad magic)");
  uint32_t version = r.get<uint32_t>();
  if (version != kVersion) throw Error(fmt::format("{}: indirect payload version {} (this build reads {})", what, version, kVersion));
  uint32_t kind = r.get<uint32_t>();
  if (kind > 2) throw Error(fmt::format("{}: unknown mesh kind {}", what, kind));
  Vec3 c;
  c.x = r.get<double>(), c.y = r.get<double>(), c.z = r.get<double>();
  double alpha = r.get<double>();
  if (!within_coordinate_bound(c) || !(alpha >= 0 && alpha <= 1)) throw Error(what + ": bad indirect header values");
  uint32_t nv = r.get<uint32_t>(), nt = r.get<uint32_t>(), tw = r.get<uint32_t>(), th = r.get<uint32_t>();
  uint32_t nrep = r.get<uint32_t>();
  if (nv < 4 || nt < 4 || tw == 0 || th == 0 || tw > kMaxTexSide || th > kMaxTexSide)
    throw Error(fmt::format("{}: bad indirect counts ({} vertices, {} triangles, texture {}x{})", what, nv, nt, tw, th));
  uint64_t need = uint64_t(nrep) + uint64_t(nv) * 12 + uint64_t(nt) * 12 + uint64_t(tw) * th * 4;
  if (need != r.remaining())
    throw Error(fmt::format("{}: indirect payload holds {} bytes after its header, counts need {}", what, r.remaining(), need));
  std::string report(nrep, ' ');
  for (auto& ch : report) ch = r.get<char>();
  TriMesh m;
  m.vertices.resize(nv);
  for (auto& v : m.vertices) {
    v.x = r.get<float>(), v.y = r.get<float>(), v.z = r.get<float>();
    if (!within_coordinate_bound(v))
      throw Error(fmt::format("{}: mesh vertex ({}, {}, {}) not finite or beyond {:g} capture units", what, v.x, v.y,
                              v.z, kMaxCoordinate));
  }
  m.triangles.resize(nt);
  for (auto& t : m.triangles)
    for (int& k : t) {
      uint32_t i = r.get<uint32_t>();
      if (i >= nv) throw Error(fmt::format("{}: triangle index {} out of range ({} vertices)", what, i, nv));
      k = static_cast<int>(i);
    }
  std::vector<uint32_t> texels(size_t(tw) * th);
  for (auto& t : texels) t = r.get<uint32_t>();
  return IndirectLight(std::move(m), c, static_cast<MeshKind>(kind), std::move(report), static_cast<int>(tw),
                       static_cast<int>(th), std::move(texels), alpha);
}

namespace {

// Removes the points `exclude` names (and their view counts); returns how many.
size_t drop_points(StereoPoints* sp, const std::function<bool(const Vec3&)>& exclude) {
  size_t kept = 0;
  for (size_t i = 0; i < sp->points.size(); ++i) {
    if (exclude(sp->points[i])) continue;
    sp->points[kept] = sp->points[i];
    if (i < sp->views.size()) sp->views[kept] = sp->views[i];
    ++kept;
  }
  const size_t dropped = sp->points.size() - kept;
  sp->points.resize(kept);
  if (sp->views.size() > kept) sp->views.resize(kept);
  return dropped;
}

// The probes `which` of cap without their pixels (stereo reads positions, the projection and the
// plane; the plane stays the whole capture's).
Capture positions_of(const Capture& cap, const std::vector<int>& which) {
  Capture out{cap.manifest, cap.map, {}, cap.plane};
  for (int i : which) {
    const Probe& p = cap.probes[static_cast<size_t>(i)];
    out.probes.push_back(Probe{p.id, p.position, {}, p.world_from_camera, p.rotated});
  }
  return out;
}

}  // namespace

IndirectLight build_indirect(const Capture& cap, const std::vector<std::vector<uint8_t>>& masks,
                             const IndirectOptions& opts) {
  return build_indirect(cap, to_pixel_masks(masks), opts);
}

IndirectLight build_indirect(const Capture& cap, const PixelMasks& masks, const IndirectOptions& opts) {
  return build_indirect(cap, PixelMasks(masks), opts);
}

IndirectLight build_indirect(const Capture& cap, PixelMasks&& masks, const IndirectOptions& opts) {
  if (cap.probes.empty()) throw Error(cap.manifest.path.string() + ": no probes to build the indirect part from");
  const bool wrap = cap.map.projection() == Projection::Equirect;
  masks.resize(cap.probes.size());
  for (size_t i = 0; i < cap.probes.size(); ++i)
    if (!masks[i].empty() && masks[i].size() != cap.probes[i].image.size())
      throw Error(fmt::format("direct mask of probe {} has {} pixels, the image {}", cap.probes[i].id,
                              masks[i].size(), cap.probes[i].image.size()));
  tbb::parallel_for(size_t(0), masks.size(), [&](size_t i) {
    if (!masks[i].empty()) masks[i] = dilate_mask(masks[i], cap.width(), cap.height(), opts.mask_dilate, wrap);
  });
  IndirectReport rep;
  auto t0 = std::chrono::steady_clock::now();
  ToneCurve tone = fit_tone_curve(cap, masks);
  const std::vector<int> featured = featured_probes(cap, opts.max_feature_probes);
  std::vector<ProbeFeatures> feats(featured.size());
  {
    Progress prog("indirect: features", static_cast<int64_t>(featured.size()), opts.progress);
    tbb::parallel_for(size_t(0), featured.size(), [&](size_t k) {
      const size_t i = static_cast<size_t>(featured[k]);
      feats[k] = detect_features(cap.probes[i], cap.map, masks[i], tone, opts.features);
      cap.probes[i].image.release_pages();
      prog.advance();
    });
    prog.done();
  }
  rep.seconds_features = seconds_since(t0);
  t0 = std::chrono::steady_clock::now();
  StereoPoints sp = triangulate_features(positions_of(cap, featured), feats, opts.match, opts.progress);
  std::vector<ProbeFeatures>().swap(feats);  // the descriptors' heap goes to the texture (81 probes at 2048: 100 MB)
  rep.stereo = sp.stats;
  rep.seconds_stereo = seconds_since(t0);
  spdlog::info("indirect: {} features, {} probe pairs, {} pair matches, {} tracks, {} points (median residual {:.2f} px)",
               sp.stats.features, sp.stats.pairs, sp.stats.pair_matches, sp.stats.tracks, sp.stats.points,
               sp.stats.median_residual_px);
  if (opts.exclude_point) rep.excluded_points = drop_points(&sp, opts.exclude_point);
  t0 = std::chrono::steady_clock::now();
  MeshOptions mopt = opts.mesh;
  mopt.progress = opts.progress;
  BoundingMesh bm = build_bounding_mesh(sp.points, cap, masks, mopt);
  rep.seconds_mesh = seconds_since(t0);
  if (bm.kind == MeshKind::Reconstructed) spdlog::info("indirect: mesh {}", bm.report);
  else spdlog::warn("indirect: {}", bm.report);
  t0 = std::chrono::steady_clock::now();
  MeshTracer tracer(bm.mesh);
  TextureOptions topt = opts.texture;
  topt.progress = opts.progress;
  if (topt.width <= 0 && cap.map.projection() == Projection::Equirect) {
    // Default resolution: the probes', reduced until the payload fits the size budget (a sparse
    // capture has few raw bytes, and the texture alone is as large as one probe).
    const double budget = opts.size_budget * static_cast<double>(cap.raw_bytes());
    const double mesh_bytes = 12.0 * (bm.mesh.vertices.size() + bm.mesh.triangles.size()) + 128;
    int w = cap.width();
    while (w > 64 && mesh_bytes + 4.0 * w * (w / 2) > budget) w = std::max(64, (w * 7 / 8) / 8 * 8);
    topt.width = w, topt.height = w / 2;
  }
  Image tex = project_texture(cap, masks, bm.mesh, tracer, bm.centre, topt, &rep.texture);
  std::vector<uint32_t> texels(tex.size());
  for (size_t k = 0; k < tex.size(); ++k) texels[k] = encode_rgb9e5(tex.pixels[k]);
  rep.seconds_texture = seconds_since(t0);
  spdlog::info("indirect: texture {}x{}, {} texels filled from their surroundings, {:.1f} probe samples a texel",
               tex.width, tex.height, rep.texture.filled, rep.texture.mean_samples);
  IndirectLight light(std::move(bm.mesh), bm.centre, bm.kind, bm.report, tex.width, tex.height, std::move(texels),
                      opts.texture_sampling);
  light.report = rep;
  return light;
}

namespace {
uint8_t to_srgb8(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  float s = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1 / 2.4f) - 0.055f;
  return static_cast<uint8_t>(std::lround(255 * s));
}
}  // namespace

void write_mesh(const IndirectLight& light, const std::string& path_str) {
  namespace fs = std::filesystem;
  fs::path path(path_str);
  std::string ext = path.extension().string();
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  const TriMesh& m = light.mesh();
  if (ext == ".ply") {
    // Vertex colours: texture radiance with an exposure that maps the mean to 0.18.
    double mean = 0;
    for (const auto& p : light.texture().pixels) mean += luminance(p);
    mean /= std::max<size_t>(1, light.texture().size());
    float expo = mean > 0 ? static_cast<float>(0.18 / mean) : 1.0f;
    std::string header = fmt::format(
        "ply\nformat binary_little_endian 1.0\ncomment probefield indirect bounding mesh ({})\n"
        "element vertex {}\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        light.mesh_report(), m.vertices.size(), m.triangles.size());
    write_atomically(path, [&](const fs::path& tmp) {
      std::ofstream out(tmp, std::ios::binary);
      out.write(header.data(), static_cast<std::streamsize>(header.size()));
      for (const auto& v : m.vertices) {
        float xyz[3] = {static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z)};
        out.write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
        Rgb c = light.radiance_at(v) * expo;
        uint8_t rgb[3] = {to_srgb8(c.r), to_srgb8(c.g), to_srgb8(c.b)};
        out.write(reinterpret_cast<const char*>(rgb), 3);
      }
      for (const auto& t : m.triangles) {
        uint8_t n = 3;
        out.write(reinterpret_cast<const char*>(&n), 1);
        int32_t idx[3] = {t[0], t[1], t[2]};
        out.write(reinterpret_cast<const char*>(idx), sizeof(idx));
      }
      out.close();  // a failed flush must fail the write
      if (!out) throw Error(path_str + ": cannot write");
    });
    return;
  }
  if (ext == ".obj") {
    fs::path tex_path = path;
    tex_path.replace_extension(".exr");
    fs::path mtl_path = path;
    mtl_path.replace_extension(".mtl");
    const Image& tex = light.texture();
    SphereMap map(Projection::Equirect, tex.width, tex.height);
    std::string obj = fmt::format("# probefield indirect bounding mesh ({})\nmtllib {}\nusemtl room\n", light.mesh_report(),
                                  mtl_path.filename().string());
    for (const auto& v : m.vertices) obj += fmt::format("v {:.6g} {:.6g} {:.6g}\n", v.x, v.y, v.z);
    // UVs per corner; a triangle across the seam gets its small u's shifted by one (texture repeats).
    for (const auto& t : m.triangles) {
      double u[3], v[3];
      for (int k = 0; k < 3; ++k) {
        Vec2 xy = map.coordinates(normalize(m.vertices[t[k]] - light.centre()));
        u[k] = xy.x / tex.width, v[k] = 1 - xy.y / tex.height;
      }
      double hi = std::max({u[0], u[1], u[2]});
      for (int k = 0; k < 3; ++k) {
        if (hi - u[k] > 0.5) u[k] += 1;
        obj += fmt::format("vt {:.6f} {:.6f}\n", u[k], v[k]);
      }
    }
    for (size_t i = 0; i < m.triangles.size(); ++i) {
      const auto& t = m.triangles[i];
      obj += fmt::format("f {}/{} {}/{} {}/{}\n", t[0] + 1, 3 * i + 1, t[1] + 1, 3 * i + 2, t[2] + 1, 3 * i + 3);
    }
    write_exr(tex_path, tex);
    write_text_atomically(mtl_path, fmt::format("newmtl room\nKd 1 1 1\nKa 0 0 0\nillum 1\nmap_Ke {0}\nmap_Kd {0}\n",
                                                tex_path.filename().string()));
    write_text_atomically(path, obj);
    return;
  }
  throw Error(path_str + ": unknown mesh format (use .ply or .obj)");
}

}  // namespace pf
