// Bracketed capture manifests (io/manifest "brackets", capture/hdr_merge): exposures from the
// manifest, per-probe bracket sets (sizes, bit depths, exposure counts), response recovery and the
// merge. The manifest is the input; the images it may name (b0.png, b1.png, b2.png: 8-bit brackets
// of one probe; b16.png: a 16-bit one; probe.exr: an HDR probe) are small valid files held in memory.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>

#include "capture/hdr_merge.h"
#include "fuzz_common.h"
#include "io/image_io.h"
#include "io/manifest.h"

namespace {
namespace fs = std::filesystem;

std::vector<uint8_t> slurp_and_remove(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  fs::remove(p);
  return bytes;
}

// An 8- or 16-bit PNG of a smooth gradient under exposure `gain`, written once through OpenImageIO.
std::vector<uint8_t> bracket_png(double gain, int bits) {
  const int w = 16, h = 8;
  std::vector<uint16_t> px(w * h * 3);
  const int max_code = (1 << bits) - 1;
  for (int i = 0; i < w * h * 3; ++i)
    px[i] = static_cast<uint16_t>(std::min(1.0, gain * (0.02 + (i % (w * 3)) / double(w * 3))) * max_code);
  fs::path p = "/tmp/probefield_fuzz_" + std::to_string(::getpid()) + ".png";
  OIIO::ImageSpec spec(w, h, 3, bits == 8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::UINT16);
  auto out = OIIO::ImageOutput::create(p.string());
  out->open(p.string(), spec);
  out->write_image(OIIO::TypeDesc::UINT16, px.data());
  out->close();
  return slurp_and_remove(p);
}

std::map<std::string, std::vector<uint8_t>> make_files() {
  std::map<std::string, std::vector<uint8_t>> files;
  files["/fuzz/b0.png"] = bracket_png(0.25, 8);
  files["/fuzz/b1.png"] = bracket_png(1, 8);
  files["/fuzz/b2.png"] = bracket_png(4, 8);
  files["/fuzz/b16.png"] = bracket_png(1, 16);
  pf::Image hdr(16, 8);
  for (size_t i = 0; i < hdr.size(); ++i) hdr.pixels[i] = pf::Rgb(0.5f + i % 5);
  fs::path p = "/tmp/probefield_fuzz_" + std::to_string(::getpid()) + ".exr";
  pf::write_exr(p, hdr);
  files["/fuzz/probe.exr"] = slurp_and_remove(p);
  return files;
}
}  // namespace

const std::map<std::string, std::vector<uint8_t>>* g_files = nullptr;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pf::fuzz::init();
  // Written before the first input, so that its time does not count against -timeout.
  static const auto files = make_files();
  g_files = &files;
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto& files = *g_files;
  const std::string text(reinterpret_cast<const char*>(data), size);
  pf::set_memory_images(&files);
  pf::fuzz::refused_or_read([&] {
    pf::Manifest m = pf::parse_manifest(text, "/fuzz/manifest.json", pf::ManifestKind::Positions);
    if (m.probes.size() > 8) return;  // each probe is a full merge: keep executions fast
    for (const auto& p : m.probes)
      if (p.image.empty() && p.brackets.empty()) return;  // a capture needs every probe's image
    // Fewer sample locations than a real capture's defaults: the brackets are 16x8 pixels, and the
    // default 2000 + 20000 made one execution take seconds under ASan (a timeout finding on the seed
    // three_brackets.json); the solver and merge run the same code paths either way.
    pf::MergeOptions options;
    options.response.samples = 200;
    options.response.robertson_samples = 1000;
    pf::merge_bracketed_capture(m, options);
  });
  pf::set_memory_images(nullptr);
  return 0;
}
