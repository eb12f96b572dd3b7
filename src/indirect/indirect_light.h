#pragma once
// The indirect part of the non-uniform field (paper 3.2): the room as a luminous bounding mesh with
// an HDR texture. Li(x, w) follows the ray from x to the mesh (Embree) and reads the texture there, so
// every point of the stage sees the walls from the right place (no parallax ghosts, no light at
// infinity). Only crossings that leave the mesh count, so a point just outside it (a virtual ground a
// hair below the reconstructed floor) sees the room, not the back of the floor. Sample draws either
// the mesh's luminance (texture importance seen from the mesh centre, carried to x by the area
// Jacobian, summed over every crossing of the ray so the density is exact) or a cosine (uniform
// without a normal) direction; Pdf is the exact mixture density.
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "capture/capture.h"
#include "core/image.h"
#include "core/pixel_mask.h"
#include "core/sampling.h"
#include "field/illumination_field.h"
#include "indirect/bounding_mesh.h"
#include "indirect/features.h"
#include "indirect/mesh_texture.h"
#include "indirect/mesh_tracer.h"
#include "indirect/stereo.h"

namespace pf {

struct IndirectOptions {
  FeatureOptions features;
  MatchOptions match;
  MeshOptions mesh;
  TextureOptions texture;
  // Probes whose features are detected and matched (stereo's featured_probes; <= 0: all); the
  // texture reads every probe. Chosen by measurement (docs/indirect.md, "Which probes are
  // featured"): on 9x9 captures at 512x256, 36 of 81 cut the features 2.2x and the stereo 2.7x and moved the
  // held-out indirect error of the rendered window room by +0.9%, of two_lights (49 probes) by 0.0%,
  // of an analytic room by +1.3% and of the L-shaped room by +4.5%.
  int max_feature_probes = 36;
  int mask_dilate = 1;            // direct masks grown by this many pixels before use
  double texture_sampling = 0.5;  // Sample's probability of drawing from the texture importance
  // Without an explicit texture size: the probes' resolution, reduced (by 1/8 steps, >= 64 wide)
  // until the indirect payload is at most this fraction of the capture's raw probe bytes.
  double size_budget = 0.035;
  bool progress = true;
  // Stereo points this says are not the room's (issue 12: the occluders in front of the lights)
  // are left out of the bounding mesh; empty: every point is kept.
  std::function<bool(const Vec3&)> exclude_point;
};

struct IndirectReport {
  StereoStats stereo;
  TextureStats texture;
  double seconds_features = 0, seconds_stereo = 0, seconds_mesh = 0, seconds_texture = 0;
  size_t excluded_points = 0;  // stereo points left out by IndirectOptions::exclude_point
};

class IndirectLight final : public IlluminationField {
 public:
  IndirectLight(TriMesh mesh, Vec3 centre, MeshKind kind, std::string mesh_report, int tex_width, int tex_height,
                std::vector<uint32_t> texels_rgb9e5, double texture_sampling = 0.5);

  Rgb Li(const Vec3& x, const Vec3& w) const override;
  // Batch form: Embree packets of 16 rays.
  void Li(std::span<const Vec3> x, std::span<const Vec3> w, std::span<Rgb> out) const override;
  std::optional<LightSample> Sample(const Vec3& x, const Vec3& n, Vec2 u) const override;
  double Pdf(const Vec3& x, const Vec3& n, const Vec3& w) const override;
  std::string name() const override { return "indirect"; }

  const TriMesh& mesh() const { return mesh_; }
  const Vec3& centre() const { return centre_; }
  MeshKind kind() const { return kind_; }
  bool is_fallback() const { return kind_ != MeshKind::Reconstructed; }
  const std::string& mesh_report() const { return mesh_report_; }
  const Image& texture() const { return texture_; }  // equirect around centre(), decoded
  // Sum of luminance x solid angle of the texture seen from the centre: the incident indirect power
  // there, comparable with a probe's sum over its pixels.
  double power() const;
  // Radiance leaving the mesh at surface point s (texture looked up by the direction from the centre).
  Rgb radiance_at(const Vec3& s) const;
  // Distance from the centre to the mesh along unit direction d (0 when missed).
  double depth(const Vec3& d) const;

  // The "INDR" chunk payload of a .pfield: versioned, little-endian; deserialise validates every
  // count and index and throws pf::Error naming `what` on a corrupt payload.
  std::vector<uint8_t> serialise() const;
  static IndirectLight deserialise(std::span<const uint8_t> bytes, const std::string& what = "indirect chunk");

  IndirectReport report;  // build statistics (not serialised)

 private:
  double pdf_texture(const Vec3& x, const Vec3& w) const;
  Rgb lookup_direction(const Vec3& dir) const;
  bool first_exit(const Vec3& x, const Vec3& w, double t0, double* t) const;
  TriMesh mesh_;
  Vec3 centre_;
  MeshKind kind_;
  std::string mesh_report_;
  std::vector<uint32_t> texels_;
  Image texture_;
  SphereMap tex_map_;
  Distribution2D dist_;
  double alpha_ = 0.5;
  double scale_ = 1;  // scene size, for ray offsets
  MeshTracer tracer_;
  std::vector<Vec3> normals_;  // outward unit normal per triangle
};

// Builds the indirect part from a capture and its direct masks (per probe, true = direct; empty = none).
IndirectLight build_indirect(const Capture& cap, const PixelMasks& masks, const IndirectOptions& opts = {});
// The same, growing the masks in place instead of beside a copy.
IndirectLight build_indirect(const Capture& cap, PixelMasks&& masks, const IndirectOptions& opts = {});
// From byte masks (the split's, 1 = direct).
IndirectLight build_indirect(const Capture& cap, const std::vector<std::vector<uint8_t>>& masks,
                             const IndirectOptions& opts = {});

// Writes the mesh as PLY (binary, with per-vertex colour from the texture, tone-mapped) or as OBJ with
// the texture beside it as EXR (UVs = equirect coordinates of the direction from the centre, seam
// triangles wrapped). Chooses by extension (.ply | .obj); throws pf::Error on others.
void write_mesh(const IndirectLight& light, const std::string& path);

}  // namespace pf
