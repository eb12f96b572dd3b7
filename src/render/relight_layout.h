#pragma once
// The relight layout of ../shared/data/two_lights/relight for any built-in scene: a diffuse sphere
// (albedo 0.8) and a mirror sphere (r 40 mm) on a 1 m ground square (albedo 0.5) 100 mm below the
// capture plane, seen by a 40-degree camera from 600 mm in front and 150 mm above the plane.
// write_relight_folder writes that folder: scene.gltf + scene.bin (only the virtual objects and the
// camera, metres, Y-up: glTF (x, y, z) = world (x, z, -y) / 1000), camera.json (mm) and truth.exr,
// the path-traced render of the objects inserted into the real scene.
#include <filesystem>
#include <nlohmann/json.hpp>
#include "core/vec.h"
#include "render/camera.h"
#include "render/scene.h"
#include "render/scene_registry.h"

namespace pf::render {

struct RelightLayout {
  Vec3 diffuse_centre, mirror_centre;
  double radius = 40;
  double diffuse_albedo = 0.8;
  Vec3 ground_centre;
  double ground_size = 1000;
  double ground_albedo = 0.5;
  Vec3 camera_position, camera_target, camera_up{0, 0, 1};
  double fov_y_deg = 40;

  // The data set's layout moved to a stage centred at (cx, cy) with its capture plane at z = plane_z.
  static RelightLayout around(double cx, double cy, double plane_z);
  PerspectiveCamera camera(int width, int height) const;
};

// Adds the virtual objects to `scene` (mm); the ground only when `with_ground`.
void add_relight_objects(Scene* scene, const RelightLayout& layout, bool with_ground);

// Writes path (a .gltf; its buffer goes to the .bin of the same stem beside it): the two spheres, the
// ground square and the camera (aspect width / height). Throws pf::Error naming the file.
void write_relight_gltf(const std::filesystem::path& path, const RelightLayout& layout, double aspect);

struct RelightFolderOptions {
  std::filesystem::path dir;  // the folder to write (replaced when complete)
  int width = 320, height = 240;
  int spp = 1024;
  int max_depth = 4;
  uint64_t seed = 1;
};

// Renders and writes the folder for a built-in scene; returns truth.json's "relight" section. The
// real floor plays the ground in the truth render when it coincides with it (the data set's rule),
// otherwise the ground square is inserted too. Caustics are off, as in the data set's truth.
nlohmann::json write_relight_folder(const BuiltinScene& scene, const RelightLayout& layout,
                                    const RelightFolderOptions& opts);

}  // namespace pf::render
