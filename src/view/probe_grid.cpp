#include "view/probe_grid.h"

#include <tbb/parallel_for.h>

#include <algorithm>

#include "core/error.h"
#include "core/progress.h"
#include "eval/probe_prediction.h"
#include "eval/report.h"

namespace pf {

Vec3 ProbeGridSpec::position(const CapturePlane& plane, int iu, int iv, int ih) const {
  auto lerp = [](double a, double b, int i, int n) { return n > 1 ? a + (b - a) * i / (n - 1) : 0.5 * (a + b); };
  return plane.from_plane({lerp(u0, u1, iu, nu), lerp(v0, v1, iv, nv)}, lerp(h0, h1, ih, nh));
}

ProbeGridSpec probe_grid_spec(const CapturePlaneStage& stage, const std::vector<double>& light_heights,
                              const ProbeGridOptions& o) {
  if (o.nu < 1 || o.nv < 1 || o.nh < 1 || o.nu * o.nv * o.nh > 4096)
    throw Error("view: the probe grid needs 1 to 4096 nodes, got " + std::to_string(o.nu) + "x" +
                std::to_string(o.nv) + "x" + std::to_string(o.nh));
  if (o.width < 8 || o.width > 1024 || o.height * 2 != o.width)
    throw Error("view: the grid's probe size must be 2N x N with 8 <= 2N <= 1024");
  double top = 0.5 * std::max(stage.width(), stage.depth());
  if (!light_heights.empty()) top = 0.5 * *std::min_element(light_heights.begin(), light_heights.end());
  return {o.nu, o.nv, o.nh, o.width, o.height, stage.u0, stage.u1, stage.v0, stage.v1, 0.0, std::max(top, 0.0)};
}

nlohmann::json probe_grid_json(const IlluminationField& field, const CapturePlane& plane, const ProbeGridSpec& g,
                               const ProbeGridOptions& opts) {
  const int nodes = g.nu * g.nv * g.nh;
  const SphereMap map(Projection::Equirect, g.width, g.height);
  const size_t px = size_t(g.width) * g.height;
  std::vector<unsigned char> bytes(size_t(nodes) * px * 4);
  PredictOptions po;
  po.spp = opts.spp;
  Progress progress("view: probe grid", nodes, opts.progress);
  // Nodes are independent; predict_probe itself is parallel over rows, so TBB balances both levels.
  tbb::parallel_for(0, nodes, [&](int n) {
    int iu = n % g.nu, iv = (n / g.nu) % g.nv, ih = n / (g.nu * g.nv);
    Image img = predict_probe(field, g.position(plane, iu, iv, ih), map, Mat3::identity(), po);
    rgb9e5_bytes(img, bytes.data() + size_t(n) * px * 4);
    progress.advance();
  });
  progress.done();
  return {{"width", g.width}, {"height", g.height}, {"nu", g.nu}, {"nv", g.nv}, {"nh", g.nh},
          {"spp", opts.spp > 0 ? opts.spp : field.default_probe_spp()},
          {"u", {g.u0, g.u1}}, {"v", {g.v0, g.v1}}, {"h", {g.h0, g.h1}},
          {"rgb9e5", base64_encode(bytes.data(), bytes.size())}};
}

}  // namespace pf
