#pragma once
// `probefield build` as a library call: capture -> direct part (split, virtual planes, sample-ray
// structure) + indirect part (bounding mesh with HDR texture) -> .pfield. The CLI, the Python module
// and the demo all build through here, so a field built anywhere is the same file.
#include <chrono>
#include <filesystem>
#include <optional>

#include "capture/capture.h"
#include "direct/direct_builder.h"
#include "indirect/indirect_light.h"
#include "occluders/occluder_builder.h"

namespace pf {

struct FieldBuildOptions {
  DirectBuildOptions direct;
  bool indirect = true;  // false: the .pfield's indirect part is the uniform field over the capture
  IndirectOptions indirect_options;
  // Whole field / raw probe bytes to stay under (issue [4]'s 5%): when > 0, the indirect part's
  // budget (indirect_options.size_budget, which picks the default texture resolution) is what the
  // built direct part leaves of it, less 0.3% for headers and the mesh estimate's slack.
  // The occluders (issue 12) come on top of it, within 1% of the raw bytes by their grid's size
  // cap, so the indirect texture keeps its share and the whole file stays within 6%.
  double size_target = 0.05;
  // Issue 12: an opacity layer per cluster for the occluders between the capture plane and the
  // light (chunk OCCL); false (`build --no-occluders`) gives the field without them.
  bool occluders = true;
  OccluderOptions occluder_options;
};

struct FieldBuildResult {
  DirectBuildResult direct;  // its used_masks are moved into the indirect build (empty when one was built)
  std::optional<IndirectLight> indirect;
  nlohmann::json occluder_report;  // build_occluders' report (empty without occluders)
  size_t file_bytes = 0, direct_bytes = 0, indirect_bytes = 0, occluder_bytes = 0;
  double seconds_direct = 0, seconds_fill = 0, seconds_indirect = 0, seconds_occluders = 0;
};

// Builds and writes `output` (atomically). Throws pf::Error on bad input.
FieldBuildResult build_field(const Capture& capture, const std::filesystem::path& output,
                             const FieldBuildOptions& options);

}  // namespace pf
