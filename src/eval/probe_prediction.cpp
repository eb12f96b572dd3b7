#include "eval/probe_prediction.h"

#include <tbb/parallel_for.h>

#include <cmath>

#include "core/rng.h"

namespace pf {

Image predict_probe(const IlluminationField& field, const Vec3& position, const SphereMap& map,
                    const Mat3& world_from_camera, const PredictOptions& opts) {
  const int spp = opts.spp > 0 ? opts.spp : field.default_probe_spp();
  const int strata = std::max(1, static_cast<int>(std::lround(std::sqrt(static_cast<double>(spp)))));
  const bool rotated = !world_from_camera.is_identity();
  Image out(map.width(), map.height());
  tbb::parallel_for(0, map.height(), [&](int r) {
    std::vector<Vec3> xs, ws;
    std::vector<double> jac;
    std::vector<Rgb> li;
    for (int c = 0; c < map.width(); ++c) {
      xs.clear(), ws.clear(), jac.clear();
      if (spp == 1) {
        if (auto d = map.direction(c + 0.5, r + 0.5)) {
          ws.push_back(rotated ? world_from_camera * *d : *d);
          jac.push_back(1.0);
        }
      } else {
        // Stratified jittered samples over the pixel; the per-pixel stream makes the result
        // independent of the thread that computes it.
        Rng rng(hash_ids(static_cast<uint64_t>(r) * map.width() + c, opts.seed), opts.seed);
        for (int s = 0; s < spp; ++s) {
          int sx = s % strata, sy = (s / strata) % strata;
          double fx = (sx + rng.uniform()) / strata, fy = (sy + rng.uniform()) / strata;
          double x = c + fx, y = r + fy;
          Vec3 d;
          double j;
          if (!map.direction_jacobian(x, y, &d, &j) || j <= 0) continue;
          ws.push_back(rotated ? world_from_camera * d : d);
          jac.push_back(j);
        }
      }
      if (ws.empty()) continue;
      xs.assign(ws.size(), position);
      li.resize(ws.size());
      field.Li(xs, ws, li);
      double wsum = 0;
      double acc[3] = {0, 0, 0};
      for (size_t i = 0; i < li.size(); ++i) {
        wsum += jac[i];
        for (int k = 0; k < 3; ++k) acc[k] += jac[i] * li[i][k];
      }
      out.at(c, r) = Rgb(static_cast<float>(acc[0] / wsum), static_cast<float>(acc[1] / wsum),
                         static_cast<float>(acc[2] / wsum));
    }
  });
  return out;
}

}  // namespace pf
