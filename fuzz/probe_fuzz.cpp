// The probe loader's own checks on top of OpenImageIO (io/image_io, capture/capture): the header
// limit (--max-pixels), channel handling, NaN/Inf and negative pixels, the projection's shape and the
// size shared with the other probes. The first byte picks the format OpenImageIO is asked for and the
// projection; the rest is the file, read from memory (OIIO IOProxy). A second, valid probe comes first
// so that size mismatches are reached.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "capture/capture.h"
#include "fuzz_common.h"
#include "io/image_io.h"
#include "io/manifest.h"

namespace {
const char* const kExtensions[] = {".exr", ".hdr", ".png", ".tif", ".jpg"};

std::vector<uint8_t> good_probe(int width, int height) {
  // A valid EXR, written once through OpenImageIO (the only files the target touches).
  pf::Image img(width, height);
  for (size_t i = 0; i < img.size(); ++i) img.pixels[i] = pf::Rgb(0.1f * (i % 7), 0.5f, 1.0f);
  std::string path = "/tmp/probefield_fuzz_good_" + std::to_string(::getpid()) + ".exr";
  pf::write_exr(path, img);
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(path);
  return bytes;
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pf::fuzz::init();
  // Small enough that no input decodes to more than a few MB within the fuzzer's memory limit.
  pf::set_max_image_pixels(512 * 512);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::vector<uint8_t> equirect = good_probe(32, 16), angular = good_probe(16, 16);
  if (size < 1) return 0;
  const bool is_angular = (data[0] / 5) % 2;
  const std::string name = std::string("/fuzz/probe") + kExtensions[data[0] % 5];
  std::map<std::string, std::vector<uint8_t>> files{{"/fuzz/good.exr", is_angular ? angular : equirect},
                                                    {name, std::vector<uint8_t>(data + 1, data + size)}};
  pf::set_memory_images(&files);
  pf::Manifest m;
  m.path = "/fuzz/manifest.json";
  m.projection = is_angular ? pf::Projection::Angular : pf::Projection::Equirect;
  m.probes.push_back({"good", pf::Vec3(0, 0, 0), "/fuzz/good.exr", {}, {}});
  m.probes.push_back({"fuzzed", pf::Vec3(100, 0, 0), name, {}, {}});
  pf::fuzz::refused_or_read([&] { pf::read_image_info(name); });
  pf::fuzz::refused_or_read([&] { pf::load_capture(m); });
  pf::set_memory_images(nullptr);
  return 0;
}
