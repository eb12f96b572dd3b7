#pragma once
// Images encoded in memory instead of written to a file (the probe server answers with them): the
// same float EXR with attributes as write_exr and the same 8-bit sRGB PNG as write_png
// (value x 2^exposure). Implemented in image_io.cpp beside the file writers they mirror.
#include <cstdint>
#include <vector>

#include "io/image_io.h"

namespace pf {

std::vector<uint8_t> exr_bytes(const Image& img, const Attributes& attrs = {});
std::vector<uint8_t> png_bytes(const Image& img, double exposure = 0.0);

}  // namespace pf
