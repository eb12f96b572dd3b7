#include "indirect/features.h"

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>

namespace pf {
namespace {

struct Face {
  Vec3 fwd, right, up;
};
// Six faces of a cube map in world axes.
constexpr Face kFaces[6] = {
    {{1, 0, 0}, {0, -1, 0}, {0, 0, 1}},  {{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}},
    {{0, 1, 0}, {1, 0, 0}, {0, 0, 1}},   {{0, -1, 0}, {-1, 0, 0}, {0, 0, 1}},
    {{0, 0, 1}, {0, -1, 0}, {-1, 0, 0}}, {{0, 0, -1}, {0, -1, 0}, {1, 0, 0}},
};

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

uint8_t tone(double y, const ToneCurve& t) {
  double l = std::log(std::max(y, 1e-12));
  double v = 255.0 * (l - t.log_lo) / std::max(t.log_hi - t.log_lo, 1e-9);
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
}

// RootSIFT (Arandjelovic & Zisserman 2012): Hellinger kernel on L1-normalised SIFT, which makes plain
// L2 distances between descriptors more discriminative.
void root_sift(float* d) {
  double s = 0;
  for (int k = 0; k < kDescriptorSize; ++k) s += std::abs(d[k]);
  if (s <= 0) return;
  for (int k = 0; k < kDescriptorSize; ++k) d[k] = static_cast<float>(std::sqrt(std::abs(d[k]) / s));
}

// Remap tables of the six widened faces of side T into a probe image padded by `pad` pixels, in
// OpenCV's fixed-point form (integer pixel + 1/32 fraction: the fast remap path).
struct FaceMaps {
  cv::Mat xy[6], frac[6];  // bilinear (fixed point)
  cv::Mat1f x[6], y[6];    // nearest (float: the fixed-point integer part would round down)
};

std::shared_ptr<const FaceMaps> make_face_maps(const SphereMap& map, int T, double ext, int pad, const Mat3* world_from_camera) {
  auto maps = std::make_shared<FaceMaps>();
  const Mat3 cam_from_world = world_from_camera ? world_from_camera->transposed() : Mat3();
  for (int fi = 0; fi < 6; ++fi) {
    const Face& f = kFaces[fi];
    cv::Mat1f mx(T, T), my(T, T);
    for (int j = 0; j < T; ++j)
      for (int i = 0; i < T; ++i) {
        double a = ((i + 0.5) / T * 2 - 1) * ext, b = -((j + 0.5) / T * 2 - 1) * ext;
        Vec3 d = normalize(f.fwd + f.right * a + f.up * b);
        Vec2 xy = map.coordinates(world_from_camera ? cam_from_world * d : d);
        mx(j, i) = static_cast<float>(xy.x - 0.5 + pad);
        my(j, i) = static_cast<float>(xy.y - 0.5 + pad);
      }
    cv::convertMaps(mx, my, maps->xy[fi], maps->frac[fi], CV_16SC2);
    maps->x[fi] = mx, maps->y[fi] = my;
  }
  return maps;
}

// The tables of unrotated probes depend only on the probe size, the face size and the margin:
// built once per capture, not once per probe.
std::shared_ptr<const FaceMaps> shared_face_maps(const SphereMap& map, int T, double ext, int pad) {
  static std::mutex mutex;
  static std::map<std::tuple<int, int, int, int, double, int>, std::shared_ptr<const FaceMaps>> cache;
  auto key = std::make_tuple(static_cast<int>(map.projection()), map.width(), map.height(), T, ext, pad);
  std::lock_guard lock(mutex);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  if (cache.size() > 8) cache.clear();
  auto maps = make_face_maps(map, T, ext, pad, nullptr);
  cache[key] = maps;
  return maps;
}

// Face size over probe width: 0.5 is 1.57x the equirect's sampling at a face centre. Measured
// (docs/indirect.md, "Build cost"): 0.42 and 0.35 cut the features stage 1.8x and 2.2x but move the
// L-shaped room's held-out indirect error by +4% and +3% and its p90 radial error past 5%.
constexpr double kFaceScale = 0.5;

// Largest default face (issue [10], docs/indirect.md "Face size at large probes"): measured on
// analytic rooms at 1024x512 and 2048x1024, faces of half the probe width cost 5-6x the features'
// time of this size at 2048 wide and their mesh and held-out indirect error are no better.
constexpr int kMaxFaceSize = 384;

int default_face_size(const FeatureOptions& opts, int probe_width) {
  if (opts.face_size > 0) return opts.face_size;
  return std::clamp(static_cast<int>(std::lround(probe_width * kFaceScale)), 32, kMaxFaceSize);
}

// The whole factor the probe is reduced by before its faces are sampled: the largest that divides
// both sides and leaves the probe at least twice the face size wide (1: not reduced).
int reduction_factor(int width, int height, int face) {
  for (int f = width / std::max(1, 2 * face); f > 1; --f)
    if (width % f == 0 && height % f == 0) return f;
  return 1;
}

// The image the faces are sampled from: the 8-bit tone-mapped probe (direct pixels replaced by the
// median of the others, and marked in `mask`), reduced (area average) by the largest whole factor
// that keeps it at least twice the face size wide, so a face samples it as a probe of that width
// (no aliasing of the render's or sensor's noise), then padded by `pad` so that remapping near the
// equirect seam wraps. `map` is the reduced image's projection (before padding).
struct FaceSource {
  cv::Mat1b image, mask;
  SphereMap map;
};
FaceSource face_source(const Probe& probe, const SphereMap& map, const PixelMask& mask,
                       const ToneCurve& tone_curve, int face, int pad) {
  const int W = map.width(), H = map.height();
  const bool equirect = map.projection() == Projection::Equirect;
  cv::Mat1b img(H, W), img_mask(H, W);
  std::vector<double> ys;
  for (size_t k = 0; k < probe.image.size(); ++k)
    if (mask.empty() || !mask[k]) ys.push_back(luminance(probe.image[k]));
  const uint8_t fill = tone(median_of(std::move(ys)), tone_curve);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const size_t k = size_t(r) * W + c;
      const bool direct = !mask.empty() && mask[k];
      img(r, c) = direct ? fill : tone(luminance(probe.image[k]), tone_curve);
      img_mask(r, c) = direct ? 255 : 0;
    }
  const int f = reduction_factor(W, H, face);
  if (f > 1) {
    cv::resize(img, img, cv::Size(W / f, H / f), 0, 0, cv::INTER_AREA);
    // A reduced pixel is direct if any of its pixels is.
    cv::resize(img_mask, img_mask, cv::Size(W / f, H / f), 0, 0, cv::INTER_AREA);
    cv::threshold(img_mask, img_mask, 0, 255, cv::THRESH_BINARY);
  }
  const int FW = img.cols, FH = img.rows;
  FaceSource out{cv::Mat1b(FH + 2 * pad, FW + 2 * pad), cv::Mat1b(FH + 2 * pad, FW + 2 * pad),
                 SphereMap(map.projection(), FW, FH)};
  for (int r = -pad; r < FH + pad; ++r)
    for (int c = -pad; c < FW + pad; ++c) {
      const int rr = std::clamp(r, 0, FH - 1);
      const int cc = equirect ? ((c % FW) + FW) % FW : std::clamp(c, 0, FW - 1);
      out.image(r + pad, c + pad) = img(rr, cc);
      out.mask(r + pad, c + pad) = img_mask(rr, cc);
    }
  return out;
}

}  // namespace

PixelMask dilate_mask(const PixelMask& mask, int width, int height, int r, bool wrap) {
  if (mask.empty() || r <= 0) return mask;
  // Each direct pixel sets its (2r+1)^2 box (columns wrapped or cut at the border, rows cut): the
  // same mask as a max filter over every pixel, at the cost of the direct pixels, which are few
  // (a filter of every pixel was 3 s of a 196-probe 2048x1024 build).
  PixelMask out(mask.size(), false);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      if (!mask[size_t(y) * width + x]) continue;
      for (int yy = std::max(0, y - r); yy <= std::min(height - 1, y + r); ++yy)
        for (int dx = -r; dx <= r; ++dx) {
          int xx = x + dx;
          if (wrap) xx = ((xx % width) + width) % width;
          else if (xx < 0 || xx >= width) continue;
          out[size_t(yy) * width + xx] = true;
        }
    }
  return out;
}

PixelMasks threshold_masks(const Capture& cap, double factor, int dilate) {
  PixelMasks masks(cap.probes.size());
  for (size_t i = 0; i < cap.probes.size(); ++i) {
    const ProbeImage& img = cap.probes[i].image;
    std::vector<double> y(img.size());
    for (size_t k = 0; k < img.size(); ++k) y[k] = luminance(img[k]);
    double thr = factor * std::max(median_of(y), 1e-12);
    masks[i].resize(img.size());
    for (size_t k = 0; k < img.size(); ++k) masks[i][k] = y[k] > thr;
    masks[i] = dilate_mask(masks[i], img.width, img.height, dilate, cap.map.projection() == Projection::Equirect);
  }
  return masks;
}

namespace {

// The tone curve's samples: log luminance of every 7th indirect pixel of each probe (offset by the
// probe's index), positive ones only, visited in a fixed order.
template <class F>
void for_each_tone_sample(const Capture& cap, const PixelMasks& masks, size_t i, F f) {
  const ProbeImage& img = cap.probes[i].image;
  const bool has_mask = i < masks.size() && !masks[i].empty();
  for (size_t k = i % 7; k < img.size(); k += 7) {
    if (has_mask && masks[i][k]) continue;
    const double y = luminance(img[k]);
    if (y > 0) f(std::log(y));
  }
  img.release_pages();
}

// Bins of log luminance covering every positive float (log of 1e-45 to 3.4e38), 64 a unit.
constexpr double kLogLo = -104, kLogHi = 89, kBinsPerUnit = 64;
constexpr int kLogBins = static_cast<int>((kLogHi - kLogLo) * kBinsPerUnit);
int log_bin(double v) { return std::clamp(static_cast<int>((v - kLogLo) * kBinsPerUnit), 0, kLogBins - 1); }

struct LogHistogram {
  std::vector<int64_t> count = std::vector<int64_t>(kLogBins, 0);
  std::vector<double> lo = std::vector<double>(kLogBins, INFINITY), hi = std::vector<double>(kLogBins, -INFINITY);
  void add(double v) {
    const int b = log_bin(v);
    ++count[b], lo[b] = std::min(lo[b], v), hi[b] = std::max(hi[b], v);
  }
  void merge(const LogHistogram& o) {
    for (int b = 0; b < kLogBins; ++b)
      count[b] += o.count[b], lo[b] = std::min(lo[b], o.lo[b]), hi[b] = std::max(hi[b], o.hi[b]);
  }
};

// The rank-th smallest of the samples (0-based) for each of `ranks`, exactly what sorting them all
// would give, from the histogram and one more pass that keeps only the samples of the ranks' bins.
// Why not sort: every 7th pixel of 81 probes at 2048x1024 is 24M doubles (194 MB), the build's
// peak, and a 2.5 s serial sort.
std::vector<double> samples_of_ranks(const Capture& cap, const PixelMasks& masks, const LogHistogram& h,
                                     std::vector<int64_t> ranks) {
  std::vector<int> bins(ranks.size());  // each rank's bin; the rank becomes its rank within the bin
  for (size_t q = 0; q < ranks.size(); ++q) {
    int b = 0;
    for (; b + 1 < kLogBins && ranks[q] >= h.count[b]; ++b) ranks[q] -= h.count[b];
    bins[q] = b;
  }
  auto wanted = [&](int b) { return std::find(bins.begin(), bins.end(), b) != bins.end() && h.lo[b] != h.hi[b]; };
  std::vector<std::vector<double>> in_bins(cap.probes.size());
  tbb::parallel_for(size_t(0), cap.probes.size(), [&](size_t i) {
    for_each_tone_sample(cap, masks, i, [&](double v) {
      if (wanted(log_bin(v))) in_bins[i].push_back(v);
    });
  });
  std::vector<double> out(ranks.size());
  for (size_t q = 0; q < ranks.size(); ++q) {
    const int b = bins[q];
    if (h.lo[b] == h.hi[b]) {  // every sample of the bin is this value
      out[q] = h.lo[b];
      continue;
    }
    std::vector<double> all;
    for (const auto& v : in_bins)
      for (double x : v)
        if (log_bin(x) == b) all.push_back(x);
    std::nth_element(all.begin(), all.begin() + ranks[q], all.end());
    out[q] = all[static_cast<size_t>(ranks[q])];
  }
  return out;
}

}  // namespace

ToneCurve fit_tone_curve(const Capture& cap, const PixelMasks& masks) {
  // Percentiles of log luminance over a subsample of the indirect pixels of all probes.
  // Counts, minima and maxima: the same for any split between threads.
  tbb::enumerable_thread_specific<LogHistogram> per;
  tbb::parallel_for(size_t(0), cap.probes.size(), [&](size_t i) {
    LogHistogram& local = per.local();
    for_each_tone_sample(cap, masks, i, [&](double v) { local.add(v); });
  });
  LogHistogram h;
  for (const auto& p : per) h.merge(p);
  int64_t n = 0;
  for (int64_t c : h.count) n += c;
  ToneCurve t;
  if (n == 0) return t;
  const std::vector<double> q = samples_of_ranks(cap, masks, h,
                                                 {static_cast<int64_t>(0.005 * static_cast<double>(n - 1)),
                                                  static_cast<int64_t>(0.995 * static_cast<double>(n - 1))});
  t.log_lo = q[0], t.log_hi = q[1];
  if (t.log_hi - t.log_lo < 1e-3) t.log_hi = t.log_lo + 1e-3;
  return t;
}

ProbeFeatures detect_features(const Probe& probe, const SphereMap& map, const PixelMask& mask,
                              const ToneCurve& tone_curve, const FeatureOptions& opts) {
  const int inner = default_face_size(opts, map.width());
  const int pad = 4;
  const FaceSource source = face_source(probe, map, mask, tone_curve, inner, pad);
  const cv::Mat1b &src = source.image, &src_mask = source.mask;
  const SphereMap& fmap = source.map;
  const double ext = 1.0 + opts.face_margin;
  const int T = static_cast<int>(std::lround(inner * ext));
  const float kp_size = static_cast<float>(6.0 * inner / 128.0);

  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(opts.max_dog_per_face);
  ProbeFeatures out;
  // Unrotated probes share one set of remap tables (the faces' pixel directions in the probe image).
  std::shared_ptr<const FaceMaps> maps = probe.rotated ? make_face_maps(fmap, T, ext, pad, &probe.world_from_camera)
                                                       : shared_face_maps(fmap, T, ext, pad);
  // All six faces first: the Harris threshold is relative to the strongest corner of the whole
  // probe, so a face with no texture (a plain floor) yields no noise corners.
  cv::Mat faces[6], keeps[6];
  double face_max[6] = {0, 0, 0, 0, 0, 0}, probe_max = 0;
  for (int fi = 0; fi < 6; ++fi) {
    const cv::Mat &mxy = maps->xy[fi], &mfrac = maps->frac[fi];
    cv::Mat face_mask;
    cv::remap(src, faces[fi], mxy, mfrac, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::remap(src_mask, face_mask, maps->x[fi], maps->y[fi], cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    // Render noise (path-traced or sensor) makes corners of its own; a slight blur removes most.
    if (opts.denoise_sigma_px > 0) cv::GaussianBlur(faces[fi], faces[fi], cv::Size(0, 0), opts.denoise_sigma_px);
    // Detection mask: away from direct pixels.
    if (opts.mask_margin_px > 0) {
      int k = 2 * opts.mask_margin_px + 1;
      cv::dilate(face_mask, face_mask, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
    }
    cv::bitwise_not(face_mask, keeps[fi]);
    if (opts.harris) {
      cv::Mat resp;
      cv::cornerHarris(faces[fi], resp, 3, 3, 0.04);
      cv::minMaxLoc(resp, nullptr, &face_max[fi], nullptr, nullptr, keeps[fi]);
      probe_max = std::max(probe_max, face_max[fi]);
    }
  }
  for (int fi = 0; fi < 6; ++fi) {
    const Face& f = kFaces[fi];
    const cv::Mat& face = faces[fi];
    const cv::Mat& keep = keeps[fi];
    std::vector<cv::KeyPoint> kps;
    std::vector<FeatureKind> kinds;
    if (opts.harris && face_max[fi] > opts.harris_quality * probe_max && probe_max > 0) {
      std::vector<cv::Point2f> corners;
      double quality = std::min(1.0, opts.harris_quality * probe_max / face_max[fi]);
      cv::goodFeaturesToTrack(face, corners, opts.max_harris_per_face, quality, 3.0, keep, 3, true, 0.04);
      if (!corners.empty())
        cv::cornerSubPix(face, corners, cv::Size(3, 3), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 20, 0.01));
      for (const auto& c : corners) {
        kps.emplace_back(c, kp_size, 0.f);
        kinds.push_back(FeatureKind::Harris);
      }
    }
    if (opts.dog) {
      std::vector<cv::KeyPoint> dog;
      sift->detect(face, dog, keep);
      // Upright descriptors (faces share the world frame across probes); one keypoint per location.
      std::sort(dog.begin(), dog.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
        return std::tie(a.pt.x, a.pt.y, a.size) < std::tie(b.pt.x, b.pt.y, b.size);
      });
      for (size_t k = 0; k < dog.size(); ++k) {
        if (k > 0 && dog[k].pt == dog[k - 1].pt && dog[k].size == dog[k - 1].size) continue;
        cv::KeyPoint kp = dog[k];
        kp.angle = 0;
        // Found on SIFT's doubled first octave (octave byte -1): described on octave 0's first layer
        // instead, so compute() builds no doubled pyramid (it starts at the lowest octave given).
        // The window in face pixels is the same; the image is blurred by sigma 1.6, not 0.8-1.6.
        if ((kp.octave & 255) == 255) kp.octave = 0;
        kps.push_back(kp);
        kinds.push_back(FeatureKind::Dog);
      }
    }
    // Keypoints in the margin belong to a neighbouring face: left out before describing them (a
    // third of the face's area; the descriptors of the others do not depend on them, as compute()
    // builds the same pyramid from the same first octave).
    auto owned = [&](const cv::KeyPoint& kp) {
      double a = ((kp.pt.x + 0.5) / T * 2 - 1) * ext, b = -((kp.pt.y + 0.5) / T * 2 - 1) * ext;
      return std::abs(a) <= 1 && std::abs(b) <= 1;
    };
    {
      size_t w = 0;
      for (size_t k = 0; k < kps.size(); ++k)
        if (owned(kps[k])) kps[w] = kps[k], kinds[w] = kinds[k], ++w;
      kps.resize(w), kinds.resize(w);
    }
    if (kps.empty()) continue;
    // compute() may drop keypoints; keep the kind of each survivor by its class_id.
    for (size_t k = 0; k < kps.size(); ++k) kps[k].class_id = static_cast<int>(k);
    cv::Mat desc;
    sift->compute(face, kps, desc);
    for (size_t k = 0; k < kps.size(); ++k) {
      double a = ((kps[k].pt.x + 0.5) / T * 2 - 1) * ext, b = -((kps[k].pt.y + 0.5) / T * 2 - 1) * ext;
      if (std::abs(a) > 1 || std::abs(b) > 1) continue;  // owned by another face
      out.dirs.push_back(normalize(f.fwd + f.right * a + f.up * b));
      out.kinds.push_back(kinds[kps[k].class_id]);
      size_t base = out.descriptors.size();
      out.descriptors.resize(base + kDescriptorSize);
      const float* row = desc.ptr<float>(static_cast<int>(k));
      std::copy(row, row + kDescriptorSize, out.descriptors.begin() + base);
      root_sift(out.descriptors.data() + base);
    }
  }
  return out;
}

}  // namespace pf
