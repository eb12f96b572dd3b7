#pragma once
// Held-out probe errors (issue [1], the numbers every accuracy result is reported with). With Y the
// Rec. 709 luminance, W a pixel's solid angle, p the prediction, t the truth and
// err(S) = sum_S W|Yp - Yt| / sum_S W Yt:
//  total    = err(all pixels)
//  D        = pixels where Yt or Yp exceeds 50x the plain median of Yt
//  direct   = sum_D W|Yp - Yt| / sum W Yt over pixels with Yt above that level (null: truth has none)
//  indirect = err over 4x4 blocks (W Y summed per block, trailing rows/columns dropped) holding no D
// Irradiance E_n = sum W Y max(0, n.w), n in +Z, +-X, +-Y, pooled over probes per normal.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/sphere_map.h"

namespace pf {

struct ProbeErrors {
  std::string id;
  double total = 0;
  std::optional<double> direct;
  double indirect = 0;
  std::array<double, 5> irradiance_pred{}, irradiance_true{};  // +Z, +X, -X, +Y, -Y
};

inline constexpr std::array<const char*, 5> kIrradianceNormals = {"+Z", "+X", "-X", "+Y", "-Y"};

// truth and prediction share `map`; world_from_camera turns pixel directions into world ones.
ProbeErrors probe_errors(const Image& prediction, const Image& truth, const SphereMap& map,
                         const Mat3& world_from_camera = Mat3::identity());

struct EvalSummary {
  std::vector<ProbeErrors> probes;
  double total = 0, indirect = 0;
  std::optional<double> direct;
  std::array<double, 5> irradiance{};
  double irradiance_mean = 0;
  std::optional<double> scale;  // the global scale applied to the predictions (eval --fit-scale)
};

EvalSummary summarise(std::vector<ProbeErrors> probes);
std::string eval_json(const EvalSummary& s);  // the `eval --json` document
std::string eval_table(const EvalSummary& s, const std::string& field_name);

// Irradiance at a probe position for each normal, from an image.
std::array<double, 5> probe_irradiance(const Image& img, const SphereMap& map,
                                       const Mat3& world_from_camera = Mat3::identity());

}  // namespace pf
