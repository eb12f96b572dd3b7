#pragma once
// All image I/O goes through OpenImageIO. Reading validates what the rest of the project assumes:
// finite pixels (NaN/Inf is an error naming the file), non-negative radiance (negatives, common in
// real HDR files, are clamped with one warning naming the file and the count).
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include "core/image.h"
#include "core/probe_image.h"

namespace pf {

struct ImageInfo {
  int width = 0, height = 0, channels = 0;
  std::string format;       // OIIO's format name, e.g. "openexr"
  bool is_float = false;    // stored as half/float (HDR) rather than integer codes
  int bits = 0;             // bits per channel as stored
  double exposure_time = 0; // EXIF ExposureTime, 0 when absent
};

// Every read checks the header first: width x height above this bound is an error naming the file,
// before any pixel is decoded (the CLI's --max-pixels). The default admits 16384x8192 probes.
inline constexpr uint64_t kDefaultMaxImagePixels = uint64_t(16384) * 8192;
void set_max_image_pixels(uint64_t pixels);
uint64_t max_image_pixels();

// Fuzz and test support: while set, every read takes the image from these bytes (keyed by the path
// as given) instead of the file system; nullptr restores file access. Not to be changed mid-read.
void set_memory_images(const std::map<std::string, std::vector<uint8_t>>* images);

ImageInfo read_image_info(const std::filesystem::path& path);

// Reads RGB (grey is replicated, alpha dropped) as linear floats. Integer formats are returned as
// their codes normalised to [0, 1] without any transfer-function decoding (for HDR merging).
Image read_image(const std::filesystem::path& path, ImageInfo* info = nullptr);
// The same checks and values, held as the file stores them: half-float files stay half
// (core/probe_image.h). What the capture loader reads probes with.
ProbeImage read_probe_image(const std::filesystem::path& path, ImageInfo* info = nullptr);

// OpenImageIO's "exr_threads" while it lives, then the value before: -1 decodes each OpenEXR file on
// the calling thread, 0 (OpenImageIO's default) on OpenEXR's own pool of a worker a core. For loops
// that already decode a file per core, where that pool only oversubscribes the cores and ignores
// `--threads`. Process-wide, as the attribute is.
class ScopedExrThreads {
 public:
  explicit ScopedExrThreads(int threads);
  ~ScopedExrThreads();
  ScopedExrThreads(const ScopedExrThreads&) = delete;
  ScopedExrThreads& operator=(const ScopedExrThreads&) = delete;

 private:
  int saved_ = 0;
};

// Raw integer codes of an 8/16-bit image, channel-interleaved RGB, for response recovery.
std::vector<uint16_t> read_image_codes(const std::filesystem::path& path, ImageInfo* info);

// An 8-bit image held in memory (glTF textures), decoded by OpenImageIO with the same header checks
// and pixel limit as files; at most 4 channels. `name` stands for the file in errors.
struct Image8 {
  int width = 0, height = 0, channels = 0;
  std::vector<uint8_t> pixels;  // channel-interleaved
};
Image8 decode_image_8bit(const uint8_t* bytes, size_t size, const std::string& name);

using Attribute = std::variant<int, float, std::string, std::vector<float>>;
using Attributes = std::map<std::string, Attribute>;

// Float EXR with attributes (probe id, position, projection...). Written to a temporary name in
// the same folder and renamed when complete, so a failure never leaves a partial file.
void write_exr(const std::filesystem::path& path, const Image& img, const Attributes& attrs = {});
// 8-bit sRGB preview: value * 2^exposure, clamped, sRGB-encoded.
void write_png(const std::filesystem::path& path, const Image& img, double exposure = 0.0);
// Reads back one attribute of an image (for tests and info).
std::map<std::string, std::string> read_image_attributes(const std::filesystem::path& path);

uint8_t srgb_encode_8bit(float linear);

}  // namespace pf
