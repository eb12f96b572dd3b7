// probefield lights FIELD.pfield [--json]: the direct light clusters of a field.
#include <fmt/format.h>

#include <algorithm>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "core/error.h"
#include "field/nonuniform_field.h"

namespace pf::cli {
namespace {

int run_lights(const std::string& path, bool json) {
  PfieldReader rd(path);
  PfieldMeta meta = read_pfield_meta(rd);
  DirectLight d = read_pfield_direct(rd, meta.probes);
  std::vector<const DirectCluster*> cl = clusters_by_power(d);
  if (json) {
    nlohmann::ordered_json j = lights_document(d, meta.units);
    fmt::print("{}\n", j.dump());
    return 0;
  }
  fmt::print("{} lights ({}), threshold luminance {:.4g}\n", cl.size(), meta.units, meta.threshold);
  for (size_t i = 0; i < cl.size(); ++i) {
    const auto* c = cl[i];
    fmt::print("  {:2d}  position ({:.2f}, {:.2f}, {:.2f})  hull {:.4g}  power ({:.4g}, {:.4g}, {:.4g})  rays {}  points {}  probes {}",
               i, c->position.x, c->position.y, c->position.z, c->hull_area, c->power.r, c->power.g, c->power.b,
               c->rays, c->points.size(), c->probes_seeing);
    if (c->oriented)
      fmt::print("  normal ({:.3f}, {:.3f}, {:.3f})", -c->frame.normal.x, -c->frame.normal.y, -c->frame.normal.z);
    fmt::print("\n");
  }
  return 0;
}

Registrar register_lights("lights", "list the direct light clusters of a .pfield (position, normal of extended emitters, hull area, power, rays, points; --json adds the extent polygon)",
              [](CLI::App& sub) -> Runner {
                auto path = std::make_shared<std::string>();
                auto json = std::make_shared<bool>(false);
                sub.add_option("field", *path, "field (.pfield)")->required();
                sub.add_flag("--json", *json, "JSON on standard output");
                return [path, json] { return run_lights(*path, *json); };
              });

}  // namespace
}  // namespace pf::cli
