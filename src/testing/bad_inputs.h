#pragma once
// A generator of bad inputs (issue [12]): small captures, positions files, responses, scenes and
// .pfield files, each damaged one way, with the CLI commands that must refuse them. Every case is
// its own folder under the root, so an error naming the file names the case. cli/cli_test.cpp runs
// them all; fuzz/seed_corpora.sh turns them into fuzz seeds.
#include <filesystem>
#include <string>
#include <vector>

namespace pf::testing {

struct BadInputCase {
  std::string name;                             // the case folder's name, e.g. "nan_pixels"
  std::vector<std::vector<std::string>> runs;   // CLI argument lists; each must refuse the input
  std::string needle;                           // the one error line must contain it (the problem)
  std::filesystem::path named;                  // ... and this file's name
  std::vector<std::filesystem::path> outputs;   // files the runs would write: none may appear
  // A damaged file that may still be valid (payload bytes changed and the checksum repaired): the
  // runs may then succeed, but must never crash or print more than one error line.
  bool may_succeed = false;
};

// Captures (truncated/garbage EXR, NaN/Inf pixels, mismatched sizes, missing file, duplicate ids and
// positions, NaN position, bad JSON, no probes, unknown units/projection, non-rotation
// world_from_camera, over --max-pixels), positions files, responses and glTF scenes.
std::vector<BadInputCase> write_bad_capture_cases(const std::filesystem::path& root);

// Damaged copies of a valid .pfield (built from `manifest`, which stays where it is): truncated at
// every chunk boundary and inside each chunk, flipped bytes in the header, chunk ids, lengths and
// payloads, a wrong checksum; plus payload bytes flipped with the checksum repaired (may_succeed).
std::vector<BadInputCase> write_bad_pfield_cases(const std::filesystem::path& good_pfield,
                                                 const std::filesystem::path& root);

// The good capture every capture case starts from: four 32x16 equirect probes with a bright spot,
// DIR/manifest.json and DIR/probes/p00N.exr. Returns the manifest path.
std::filesystem::path write_small_capture(const std::filesystem::path& dir);

}  // namespace pf::testing
