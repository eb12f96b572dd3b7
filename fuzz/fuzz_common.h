#pragma once
// Shared by the fuzz targets. The rule each target checks: whatever the bytes, the parser returns or
// throws pf::Error (the one-line message naming the file); any other exception, a crash, a sanitizer
// report, a leak or a hang is a finding. No target touches the file system: files a format names
// (manifests, buffers, images) come from memory.
#include <spdlog/spdlog.h>
#include <tbb/global_control.h>

#include <memory>

#include "core/error.h"

namespace pf::fuzz {

// Logging off (warnings are expected on bad input) and one worker thread (deterministic runs).
inline void init() {
  spdlog::set_level(spdlog::level::off);
  static auto one_thread = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, 1);
}

template <class F>
void refused_or_read(F&& f) {
  try {
    f();
  } catch (const pf::Error&) {
  }
}

}  // namespace pf::fuzz
