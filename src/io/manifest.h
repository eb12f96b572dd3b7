#pragma once
// Capture manifests and positions files (DEVELOPERS.md):
//   {"units":"mm","projection":"equirect","world_from_camera":[[...],[...],[...]],
//    "probes":[{"id":"p000","position":[x,y,z],"image":"probes/p000.exr"}, ...]}
// A positions file is the same JSON without images (held-out lists, capture plans). A probe may give
// "brackets" (bracketed LDR exposures) instead of "image"; see capture/hdr_merge.h.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/sphere_map.h"
#include "core/vec.h"

namespace pf {

struct Bracket {
  std::filesystem::path image;    // resolved against the manifest's folder
  std::optional<double> exposure; // seconds; from EXIF when absent
};

struct ProbeEntry {
  std::string id;
  Vec3 position;                        // in the manifest's units
  std::filesystem::path image;          // resolved; empty for positions files and bracketed probes
  std::vector<Bracket> brackets;
  Mat3 world_from_camera;               // per probe, else the capture's, else identity
};

enum class ManifestKind {
  Capture,    // every probe needs an image (or brackets) that exists
  Positions,  // images optional; held-out lists give them, capture plans do not
};

struct Manifest {
  std::filesystem::path path;  // the file it was read from (empty when built in memory)
  std::string units = "mm";
  double mm_per_unit = 1.0;
  Projection projection = Projection::Equirect;
  std::vector<ProbeEntry> probes;
  nlohmann::json extra;  // unknown top-level keys, kept for tools that extend the format

  bool has_images() const;
  bool bracketed() const;
  const ProbeEntry* find(const std::string& id) const;
};

// Throws pf::Error with one line naming the file (and the probe) and the problem.
Manifest load_manifest(const std::filesystem::path& path, ManifestKind kind = ManifestKind::Capture);
Manifest parse_manifest(const std::string& text, const std::filesystem::path& path, ManifestKind kind);
std::optional<double> units_to_mm(const std::string& units);

// Serialises positions (and images relative to the file's folder when present).
nlohmann::json manifest_to_json(const Manifest& m, const std::filesystem::path& relative_to);
void save_manifest(const Manifest& m, const std::filesystem::path& path);

}  // namespace pf
