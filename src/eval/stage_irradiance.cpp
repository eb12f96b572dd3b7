#include "eval/stage_irradiance.h"

#include <tbb/parallel_for.h>

#include <cmath>

#include "core/progress.h"
#include "core/rng.h"
#include "core/sampling.h"

namespace pf {
namespace {

double power_heuristic(double a, double b) { return a * a / (a * a + b * b); }

// The capture plane's point above (or below) stage position q = (x, y).
Vec3 on_plane(const CapturePlane& plane, Vec2 q) {
  const Vec3& n = plane.normal;
  const double z = plane.origin.z - (n.x * (q.x - plane.origin.x) + n.y * (q.y - plane.origin.y)) / n.z;
  return Vec3(q.x, q.y, z);
}

}  // namespace

double irradiance_at(const IlluminationField& f, const Vec3& x, const Vec3& n, int n_dirs, uint64_t rng_seq,
                     uint64_t seed) {
  Rng rng(rng_seq, seed);
  Vec3 t, b;
  coordinate_system(n, &t, &b);
  // Each strategy's directions stratified on a k x k jittered grid of the unit square.
  const int k = std::max(1, static_cast<int>(std::lround(std::sqrt(n_dirs / 2.0))));
  const int half = k * k;
  double sum = 0;
  for (int i = 0; i < half; ++i) {
    const Vec2 cell((i % k), (i / k)), ju = uniform2(rng), jv = uniform2(rng);
    const Vec2 u((cell.x + ju.x) / k, (cell.y + ju.y) / k), v((cell.x + jv.x) / k, (cell.y + jv.y) / k);
    if (auto s = f.Sample(x, n, u); s && s->pdf > 0) {
      const double cos = dot(s->w, n);
      if (cos > 0) sum += luminance(s->L) * cos / s->pdf * power_heuristic(s->pdf, cos / kPi);
    }
    const Vec3 l = sample_cosine_hemisphere(v);
    const Vec3 w = t * l.x + b * l.y + n * l.z;
    const double cos = l.z, pdf_c = cos / kPi;
    if (pdf_c > 0) sum += luminance(f.Li(x, w)) * cos / pdf_c * power_heuristic(pdf_c, f.Pdf(x, n, w));
  }
  return sum / half;
}

StageIrradiance stage_irradiance(const IlluminationField& f, const CapturePlane& plane, const Board& full,
                                 const StageIrradianceOptions& o) {
  const Board board = downsample_board(full, o.max_size);
  StageIrradiance out;
  out.width = board.width, out.height = board.height, out.spp = o.spp;
  out.field.assign(static_cast<size_t>(board.width) * board.height, 0.0);
  std::vector<double> spread(out.field.size());
  Progress progress("stage irradiance", board.height, o.progress);
  tbb::parallel_for(0, board.height, [&](int r) {
    for (int c = 0; c < board.width; ++c) {
      const size_t i = static_cast<size_t>(r) * board.width + c;
      const Vec3 x = on_plane(plane, board.to_stage(c + 0.5, r + 0.5));
      // Two independent halves: their spread measures what the estimate's own noise adds.
      const double a = irradiance_at(f, x, plane.normal, o.spp / 2, 2 * i, o.seed);
      const double b = irradiance_at(f, x, plane.normal, o.spp / 2, 2 * i + 1, o.seed);
      out.field[i] = 0.5 * (a + b);
      spread[i] = 0.5 * std::abs(a - b);
    }
    progress.advance();
  });
  progress.done();
  double num = 0, den = 0, sf = 0, noise = 0;
  for (size_t i = 0; i < out.field.size(); ++i) {
    num += std::abs(out.field[i] - board.E[i]), den += board.E[i], sf += out.field[i];
    noise += spread[i] / std::sqrt(2.0);  // the mean of the halves has half their difference's variance
  }
  out.error = den > 0 ? num / den : 0;
  out.noise = den > 0 ? noise / den : 0;
  out.mean_field = sf / out.field.size();
  out.mean_board = den / out.field.size();
  return out;
}

}  // namespace pf
