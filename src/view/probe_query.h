#pragma once
// The query of the probe server's GET /probe: x, y, z (world position, the capture's units), w (the
// image width; the height follows the capture's projection, as `probefield probe --size` would),
// format (png | exr), exposure (stops, PNG only), spp and seed (as `probefield probe`). Parsed
// strictly: a missing, malformed, duplicated, out-of-range or unknown parameter is an error whose
// one-line message the server answers with HTTP 400.
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "core/vec.h"

namespace pf {

struct ProbeQuery {
  Vec3 position;
  int width = 256;
  enum class Format { Png, Exr } format = Format::Png;
  double exposure = 0;
  int spp = 0;  // 0: the field's default
  uint64_t seed = 0;
};

// Either the query or the reason it was refused.
struct ProbeQueryResult {
  std::optional<ProbeQuery> query;
  std::string error;
};

ProbeQueryResult parse_probe_query(const std::multimap<std::string, std::string>& params);

}  // namespace pf
