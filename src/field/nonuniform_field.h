#pragma once
// The paper's non-uniform illumination field: L(x, w) = L_direct(x, w) + L_indirect(x, w).
//  - direct: the clustered sample-ray structure of direct/direct_light.h (virtual planes,
//    representative points with per-probe directional samples, Delaunay resampling);
//  - indirect: any IlluminationField over the probes' indirect pixels (direct pixels filled from
//    their surroundings so no light is counted twice). Until the mesh-based indirect part lands it is
//    the uniform field (Unger 2003) over the filled probes.
// Sample picks the direct part with probability direct_probability (its share of the power, clamped)
// and the indirect part otherwise; Pdf is the matching mixture, exact.
#include <memory>

#include "direct/direct_light.h"
#include "field/illumination_field.h"

namespace pf {

class NonUniformField final : public IlluminationField {
 public:
  NonUniformField(std::shared_ptr<const DirectLight> direct, std::shared_ptr<const IlluminationField> indirect,
                  double direct_probability);
  Rgb Li(const Vec3& x, const Vec3& w) const override;
  void Li(std::span<const Vec3> x, std::span<const Vec3> w, std::span<Rgb> out) const override;
  std::optional<LightSample> Sample(const Vec3& x, const Vec3& n, Vec2 u) const override;
  double Pdf(const Vec3& x, const Vec3& n, const Vec3& w) const override;
  std::string name() const override { return "nonuniform"; }
  // Lights smaller than a pixel are common: average 16 stratified samples per output pixel.
  int default_probe_spp() const override { return 16; }

  const DirectLight& direct() const { return *direct_; }
  const IlluminationField& indirect() const { return *indirect_; }
  double direct_probability() const { return p_direct_; }

 private:
  std::shared_ptr<const DirectLight> direct_;
  std::shared_ptr<const IlluminationField> indirect_;
  double p_direct_;
};

}  // namespace pf

// ---- .pfield files holding a non-uniform field (chunks META + DIRC; docs/pfield-format.md) ----
#include <filesystem>

#include <nlohmann/json.hpp>

#include "capture/capture.h"
#include "io/pfield.h"

namespace pf {

struct DirectBuildResult;

struct PfieldMeta {
  std::filesystem::path manifest;  // absolute path of the capture's manifest
  std::string units = "mm";
  double threshold = 0;            // luminance (infinity encoded as null: no direct light)
  bool has_direct = false;
  size_t probes = 0;
  int width = 0, height = 0;
  std::vector<std::pair<int, int>> dropped_blobs;
  double direct_power = 0, indirect_power = 0;  // luminance power (mean over probes of sum Y x solid angle)
  nlohmann::json report;                        // histogram, timings, counts (informative)
  nlohmann::json response;  // the camera response of a bracketed capture (capture/response.h JSON), else null
};

// Writes META + DIRC (+ any extra chunks the caller adds to the writer first). Returns the file size.
// occluder_report: build_occluders' report, stored as META report "occluders" when not null.
size_t write_pfield(const std::filesystem::path& path, const Capture& capture, const DirectBuildResult& build,
                    double indirect_power, PfieldWriter writer = {}, const nlohmann::json& occluder_report = {});
PfieldMeta read_pfield_meta(const PfieldReader& reader);
// The direct part, with its occluders (chunk OCCL) attached when the file has them.
DirectLight read_pfield_direct(const PfieldReader& reader, size_t probes);
// The OCCL chunk alone (empty set when absent).
OccluderSet read_pfield_occluders(const PfieldReader& reader, size_t clusters);
// Loads the capture the .pfield records (clear error when it moved or changed); images false: its
// positions and one probe's header only, no pixels decoded.
std::shared_ptr<const Capture> load_pfield_capture(const PfieldReader& reader, const PfieldMeta& meta,
                                                   bool images = true);
// Opens the non-uniform field: direct part from the file, indirect part = uniform field over the
// capture's filled indirect pixels.
std::unique_ptr<NonUniformField> open_nonuniform_field(const PfieldReader& reader, const PfieldMeta& meta,
                                                       std::shared_ptr<const Capture> capture);
// Mean over probes of sum luminance x solid angle.
double capture_power(const Capture& capture);
// One probe's term of capture_power, and their mean in probe order (the same sum).
double probe_power(const Image& image, const SphereMap& map);
double probe_power(const ProbeImage& image, const SphereMap& map);
double mean_power(const std::vector<double>& per_probe);
// The clusters sorted by luminance power, largest first (stable).
std::vector<const DirectCluster*> clusters_by_power(const DirectLight& direct);
// `probefield lights --json`: {"units":U,"lights":[{"position","plane","normal" (oriented),"extent","hull_area","power","rays","points"}]}.
nlohmann::ordered_json lights_document(const DirectLight& direct, const std::string& units);

}  // namespace pf
