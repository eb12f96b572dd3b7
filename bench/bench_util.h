#pragma once
// Shared by the benchmark programs: where the Blender data set is.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "indirect/synthetic_room.h"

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

// The room of the capture-size benchmarks (BuildAtSize): an L-shaped textured room of 2.7 x 2.9 m
// with four ceiling lights.
inline SyntheticRoom bench_room() {
  SyntheticRoom room;
  room.a_lo = Vec3(-1400, -1100, -250), room.a_hi = Vec3(1300, 900, 1700);
  room.b_lo = Vec3(-1400, 900, -250), room.b_hi = Vec3(100, 1800, 1700);
  room.tile = 130;
  room.lights = {{{-200, 150, 1699}, 45, {520, 490, 450}},
                 {{350, -300, 1699}, 35, {450, 470, 520}},
                 {{600, 400, 1699}, 30, {600, 560, 500}},
                 {{-700, -500, 1699}, 50, {400, 400, 420}}};
  return room;
}

}  // namespace pf::bench
