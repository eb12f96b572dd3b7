#pragma once
// Shared by the benchmark programs: where the Blender data set is.
#include <cstdlib>
#include <filesystem>
#include <string>

namespace pf::bench {

inline std::filesystem::path data_dir() {
  if (const char* env = std::getenv("PROBEFIELD_DATA"); env && *env) return env;
  return std::filesystem::path(PROBEFIELD_SOURCE_DIR) / ".." / "shared" / "data";
}

}  // namespace pf::bench
