#pragma once
// The demo: a built-in real scene (lights at several heights, an occluder with holes over the
// stage, a textured room), a simulated capture of it, and virtual objects (diffuse sphere, mirror
// sphere, twisted matte shape on a ground plane) rendered with every field the factory offers,
// beside the ground truth: the real scene rendered with the objects inserted.
#include <filesystem>
#include <string>
#include <vector>
#include "render/scene.h"

namespace pf::render {

struct DemoOptions {
  std::filesystem::path out_dir = "probefield_demo";
  int grid = 5;                       // grid x grid probes over the stage
  int probe_width = 128;              // probes are probe_width x probe_width/2
  int probe_spp = 16;
  int width = 160, height = 120;      // renders
  int spp = 256, truth_spp = 256;
  uint64_t seed = 1;
};

struct DemoField {
  std::string name;
  bool available = false;
  std::string note;                   // why it was skipped
  double rel_rmse = 0, mean_ratio = 0, seconds = 0;
  std::filesystem::path image;
};

struct DemoResult {
  std::filesystem::path capture, side_by_side, truth;
  std::vector<DemoField> fields;
  double seconds = 0;
};

// Adds the demo's virtual objects; with_ground adds the ground square (the real table plays it in
// the ground truth).
void add_demo_objects(Scene* scene, bool with_ground);
// A square prism twisted about its vertical axis: side, height, total twist (radians), base centre.
Mesh twisted_prism(const Vec3& base_center, double side, double height, double twist, int slices);

DemoResult run_demo(const DemoOptions& opts);

}  // namespace pf::render
