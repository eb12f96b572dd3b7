#pragma once
// `probefield report`: one self-contained HTML page that shows what a field is made of and how well
// it predicts held-out probes. Plots are Vega-Lite specifications rendered in the page by the
// Vega-Lite bundle that the build embeds (third_party/vega, see docs/report.md); images are inlined
// as base64 PNG. The page loads nothing from the network.
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"

namespace pf {

struct ReportOptions {
  std::filesystem::path source;                     // a .pfield, or a capture manifest
  std::optional<std::filesystem::path> heldout;     // held-out probes with images (eval section)
  std::optional<std::filesystem::path> whiteboard;  // top-down image of a white board on the stage
  // The board's extent on the stage (x0, y0, x1, y1) in the capture's units; default: the
  // bounding rectangle of the probe positions (row 0 = +Y edge, column 0 = -X edge).
  std::optional<std::array<double, 4>> whiteboard_extent;
  int spp = 0;     // samples per pixel of the predictions (0: each field's default, as `eval`)
  uint64_t seed = 0;
  bool progress = false;
};

// Builds the page; throws pf::Error (naming the file) on bad input.
std::string make_report_html(const ReportOptions& opts);

// An 8-bit sRGB PNG of img * scale, in memory (through OpenImageIO), and as a data: URI.
std::vector<unsigned char> encode_png(const Image& img, float scale);
std::string png_data_uri(const Image& img, float scale);
// The display scale that maps the median luminance of img to `key` (1 when the median is 0).
float auto_exposure(const Image& img, float key = 0.25f);
std::string base64_encode(const unsigned char* data, size_t n);

}  // namespace pf
