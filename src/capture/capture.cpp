#include "capture/capture.h"

#include <Eigen/Dense>
#include <tbb/parallel_for.h>

#include <cmath>
#include <exception>
#include <mutex>

#include <spdlog/spdlog.h>

#include "capture/hdr_merge.h"
#include "core/error.h"
#include "core/probe_spill.h"
#include "core/progress.h"
#include "io/image_io.h"

namespace pf {
namespace fs = std::filesystem;

bool CapturePlane::intersect_line(const Vec3& x, const Vec3& w, Vec2* q, double height) const {
  double denom = dot(w, normal);
  if (std::abs(denom) < 1e-9) return false;
  double t = (height - dot(x - origin, normal)) / denom;
  Vec3 p = x + w * t;
  *q = to_plane(p);
  return true;
}

CapturePlane fit_capture_plane(const std::vector<Vec3>& positions) {
  CapturePlane plane;
  if (positions.empty()) return plane;
  Vec3 c;
  for (const auto& p : positions) c += p;
  c = c / static_cast<double>(positions.size());
  plane.origin = c;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double scale = 0;
  for (const auto& p : positions) {
    Eigen::Vector3d d(p.x - c.x, p.y - c.y, p.z - c.z);
    cov += d * d.transpose();
    scale = std::max(scale, d.norm());
  }
  if (positions.size() < 3 || scale == 0) return plane;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Vector3d ev = es.eigenvalues();  // ascending
  // Collinear (second eigenvalue ~0): no plane is defined; keep +Z through the centroid.
  if (ev(1) <= 1e-12 * ev(2)) return plane;
  Eigen::Vector3d n = es.eigenvectors().col(0);
  Vec3 normal(n(0), n(1), n(2));
  if (normal.z < 0 || (normal.z == 0 && (normal.y < 0 || (normal.y == 0 && normal.x < 0)))) normal = -normal;
  plane.normal = normalize(normal);
  // e1: world +X projected into the plane (or +Y if the plane is perpendicular to X).
  Vec3 ref = std::abs(plane.normal.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  plane.e1 = normalize(ref - plane.normal * dot(ref, plane.normal));
  plane.e2 = cross(plane.normal, plane.e1);
  plane.degenerate = false;
  return plane;
}

const Probe* Capture::find(const std::string& id) const {
  for (const auto& p : probes)
    if (p.id == id) return &p;
  return nullptr;
}

size_t Capture::raw_bytes() const { return half_rgb_bytes(probes.size(), map.width(), map.height()); }

namespace {

void finish(Capture& cap) {
  std::vector<Vec3> pos;
  for (const auto& p : cap.probes) pos.push_back(p.position);
  cap.plane = fit_capture_plane(pos);
}

void check_size(const Manifest& m, const SphereMap& map, const ProbeImage& img, const ProbeEntry& e,
                const fs::path& file) {
  if (img.width != map.width() || img.height != map.height())
    throw Error(m.path.string() + ": probe " + e.id + " (" + file.string() + "): size " +
                std::to_string(img.width) + "x" + std::to_string(img.height) + " differs from " +
                std::to_string(map.width()) + "x" + std::to_string(map.height()) + " of the other probes");
}

void check_projection_shape(const Manifest& m, int w, int h, const fs::path& file) {
  if (m.projection == Projection::Equirect && w != 2 * h)
    throw Error(file.string() + ": equirect probes must be twice as wide as tall, got " + std::to_string(w) +
                "x" + std::to_string(h));
  if (m.projection == Projection::Angular && w != h)
    throw Error(file.string() + ": angular-map probes must be square, got " + std::to_string(w) + "x" +
                std::to_string(h));
}

// The first probe's file (its first bracket for a bracketed probe): its header gives the capture's size.
fs::path first_image(const Manifest& m) {
  if (m.probes.empty()) return {};
  const ProbeEntry& e = m.probes[0];
  return !e.image.empty() ? e.image : e.brackets.empty() ? fs::path() : e.brackets[0].image;
}

// The scratch file the probes go to when opts.spill: a slot a probe, each the size of the first
// probe's file as float RGB.
std::shared_ptr<ProbeSpill> make_spill(const Manifest& m, const CaptureLoadOptions& opts) {
  const fs::path file = first_image(m);
  if (!opts.spill || file.empty()) return nullptr;
  const ImageInfo info = read_image_info(file);
  auto spill = ProbeSpill::create(opts.spill_dir, m.probes.size(), size_t(info.width) * info.height * sizeof(Rgb));
  if (spill->on_tmpfs())
    spdlog::warn("{}: the probes' scratch file is on tmpfs, so it is held in memory; give a directory on a disk "
                 "(build --scratch DIR)", spill->dir().string());
  return spill;
}

}  // namespace

Capture load_capture(const Manifest& manifest, const CaptureLoadOptions& opts) {
  Capture cap;
  cap.manifest = manifest;
  if (manifest.bracketed() && opts.load_images) {
    MergeOptions mo;
    mo.response_file = opts.response;
    mo.response.smoothness = opts.smoothness;
    mo.spill = make_spill(manifest, opts);
    return merge_bracketed_capture(manifest, mo);
  }
  if (!opts.load_images) {
    for (const auto& e : manifest.probes) {
      Probe p{e.id, e.position, {}, e.world_from_camera, !e.world_from_camera.is_identity()};
      cap.probes.push_back(std::move(p));
    }
    const fs::path file = first_image(manifest);
    if (!file.empty()) {
      ImageInfo info = read_image_info(file);
      cap.map = SphereMap(manifest.projection, info.width, info.height);
    }
    finish(cap);
    return cap;
  }
  const size_t n = manifest.probes.size();
  std::vector<ProbeImage> images(n);
  std::vector<std::exception_ptr> errors(n);
  const std::shared_ptr<ProbeSpill> spill = make_spill(manifest, opts);
  Progress bar("load probes", static_cast<int64_t>(n));
  // A probe per core; OpenEXR's own pool on top of that made the load 8-15% slower.
  const ScopedExrThreads a_file_a_thread(-1);
  tbb::parallel_for(size_t(0), n, [&](size_t i) {
    try {
      images[i] = spill_probe(spill, i, read_probe_image(manifest.probes[i].image));
    } catch (...) {
      errors[i] = std::current_exception();
    }
    bar.advance();
  });
  bar.done();
  // Report the first bad probe in manifest order, whatever the thread count.
  for (size_t i = 0; i < n; ++i) {
    if (!errors[i]) continue;
    try {
      std::rethrow_exception(errors[i]);
    } catch (const Error& e) {
      throw Error(std::string(e.what()) + " (probe " + manifest.probes[i].id + ")");
    }
  }
  return make_capture(manifest, std::move(images));
}

bool probes_spilled(const Capture& cap) { return !cap.probes.empty() && cap.probes[0].image.is_spilled(); }

void release_probe_pages(const Capture& cap) {
  // Every probe of a capture is in the same file: one call for all of them.
  if (const ProbeSpill* s = cap.probes.empty() ? nullptr : cap.probes[0].image.spill()) s->release_all();
}

size_t estimate_raw_bytes(const Manifest& manifest) {
  const fs::path file = first_image(manifest);
  if (file.empty()) return 0;
  const ImageInfo info = read_image_info(file);
  return half_rgb_bytes(manifest.probes.size(), info.width, info.height);
}

Capture load_capture(const fs::path& manifest_path, const CaptureLoadOptions& opts) {
  return load_capture(load_manifest(manifest_path, ManifestKind::Capture), opts);
}

Capture make_capture(Manifest manifest, std::vector<Image> images) {
  std::vector<ProbeImage> probes;
  probes.reserve(images.size());
  for (auto& img : images) {
    probes.emplace_back(img);  // a copy into probe memory: each float image goes once it is copied
    img = Image();
  }
  return make_capture(std::move(manifest), std::move(probes));
}

Capture make_capture(Manifest manifest, std::vector<ProbeImage> images) {
  Capture cap;
  if (images.size() != manifest.probes.size())
    throw Error(manifest.path.string() + ": " + std::to_string(images.size()) + " images for " +
                std::to_string(manifest.probes.size()) + " probes");
  if (images.empty()) throw Error(manifest.path.string() + ": the manifest has no probes");
  const fs::path first = manifest.probes[0].image;
  check_projection_shape(manifest, images[0].width, images[0].height, first);
  cap.map = SphereMap(manifest.projection, images[0].width, images[0].height);
  for (size_t i = 0; i < images.size(); ++i) {
    const ProbeEntry& e = manifest.probes[i];
    check_size(manifest, cap.map, images[i], e, e.image);
    Probe p{e.id, e.position, std::move(images[i]), e.world_from_camera, !e.world_from_camera.is_identity()};
    cap.probes.push_back(std::move(p));
  }
  cap.manifest = std::move(manifest);
  finish(cap);
  return cap;
}

}  // namespace pf
