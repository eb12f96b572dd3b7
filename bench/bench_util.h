#pragma once
// Shared by the benchmark programs: where the Blender data set is.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"

namespace pf::bench {

inline std::filesystem::path data_dir() {
  if (const char* env = std::getenv("PROBEFIELD_DATA"); env && *env) return env;
  return std::filesystem::path(PROBEFIELD_SOURCE_DIR) / ".." / "shared" / "data";
}

// Random points over the two_lights stage (some above and below the capture plane, z in [-80, 80] mm)
// and uniform random directions: the query set of every field's Li benchmark.
inline void random_stage_rays(int n, std::vector<Vec3>* xs, std::vector<Vec3>* ws) {
  xs->resize(n), ws->resize(n);
  Rng rng(7, 11);
  for (int i = 0; i < n; ++i) {
    (*xs)[i] = Vec3(-250 + 500 * rng.uniform(), -250 + 500 * rng.uniform(), -80 + 160 * rng.uniform());
    (*ws)[i] = sample_uniform_sphere(Vec2(rng.uniform(), rng.uniform()));
  }
}

}  // namespace pf::bench
