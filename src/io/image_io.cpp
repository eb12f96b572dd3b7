#include "io/image_io.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "core/error.h"
#include "io/atomic_file.h"
#include "io/image_bytes.h"
#include "io/image_sniff.h"

namespace pf {
namespace fs = std::filesystem;
using OIIO::ImageInput;
using OIIO::ImageOutput;
using OIIO::ImageSpec;
using OIIO::TypeDesc;

namespace {

std::string first_line(std::string s) {
  auto nl = s.find('\n');
  if (nl != std::string::npos) s.resize(nl);
  return s.empty() ? std::string("unreadable image") : s;
}

std::atomic<uint64_t> g_max_pixels{kDefaultMaxImagePixels};
const std::map<std::string, std::vector<uint8_t>>* g_memory_images = nullptr;

// An open image and, when it is read from memory, the proxy OpenImageIO reads through (which must
// outlive the ImageInput).
struct Input {
  std::unique_ptr<OIIO::Filesystem::IOMemReader> proxy;
  std::unique_ptr<ImageInput> in;
  ImageInput* operator->() const { return in.get(); }
};

void check_header(const ImageSpec& spec, const std::string& name);

// Opens the file and checks its header before anything is decoded: a small compressed file can
// rightly decode to gigabytes, so the pixel count is bounded (--max-pixels) from the header alone.
// Codes are read as stored: OpenImageIO would otherwise premultiply colour by alpha in PNGs and
// TIFFs, which changes a bracket's codes (and glTF's straight-alpha textures).
// A memory proxy goes in the same configuration (OpenImageIO ignores its own proxy argument when a
// configuration is given).
ImageSpec read_config(OIIO::Filesystem::IOProxy* proxy = nullptr) {
  ImageSpec c;
  c.attribute("oiio:UnassociatedAlpha", 1);
  if (proxy) c.attribute("oiio:ioproxy", TypeDesc::PTR, &proxy);
  return c;
}

Input open_input(const fs::path& path) {
  Input input;
  if (g_memory_images) {
    auto it = g_memory_images->find(path.string());
    if (it == g_memory_images->end()) throw Error(path.string() + ": image not found");
    check_image_bytes(it->second.data(), it->second.size(), path.string(), image_kind_of_name(path),
                      g_max_pixels.load());
    input.proxy = std::make_unique<OIIO::Filesystem::IOMemReader>(it->second.data(), it->second.size());
    const ImageSpec config = read_config(input.proxy.get());
    input.in = ImageInput::open(path.string(), &config);
  } else {
    if (!fs::exists(path)) throw Error(path.string() + ": image not found");
    if (!fs::is_regular_file(path)) throw Error(path.string() + ": not a file");
    check_image_file(path, g_max_pixels.load());
    const ImageSpec config = read_config();
    input.in = ImageInput::open(path.string(), &config);
  }
  if (!input.in) throw Error(path.string() + ": cannot read image: " + first_line(OIIO::geterror()));
  check_header(input.in->spec(), path.string());
  return input;
}

void check_header(const ImageSpec& spec, const std::string& name) {
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) throw Error(name + ": image has no pixels");
  if (spec.depth > 1) throw Error(name + ": volume images are not supported");
  const uint64_t pixels = static_cast<uint64_t>(spec.width) * static_cast<uint64_t>(spec.height);
  if (pixels > g_max_pixels.load())
    throw Error(name + ": image size " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                " exceeds the limit of " + std::to_string(g_max_pixels.load()) + " pixels (--max-pixels)");
  // OpenImageIO 2.4 decodes a striped TIFF a strip at a time into a buffer of RowsPerStrip rows, even
  // when the strip states more rows than the image has: a 296-byte TIFF of 64544x3 pixels stating
  // 28265 rows a strip asked for 5.5 GB (probe fuzz target, 2026-12-21). So the strip is bounded as
  // the image is, where it states far more rows than the image has: writers round a strip up (OpenImageIO
  // writes 32 rows for a 16-row image), so up to twice the height, or 128 rows, always passes. (A
  // RowsPerStrip of 2^32-1, "one strip", reads as -1 here and is left alone.)
  const int64_t strip_rows = spec.get_int_attribute("tiff:RowsPerStrip", 0);
  if (strip_rows > 2 * std::max(spec.height, 64) &&
      static_cast<uint64_t>(spec.width) * static_cast<uint64_t>(strip_rows) > g_max_pixels.load())
    throw Error(name + ": TIFF strip of " + std::to_string(spec.width) + "x" + std::to_string(strip_rows) +
                " pixels (RowsPerStrip over the image's " + std::to_string(spec.height) + " rows) exceeds the limit of " +
                std::to_string(g_max_pixels.load()) + " pixels (--max-pixels)");
}

ImageInfo info_from_spec(const ImageSpec& spec, const std::string& format) {
  ImageInfo info;
  info.width = spec.width;
  info.height = spec.height;
  info.channels = spec.nchannels;
  info.format = format;
  info.is_float = spec.format.basetype == TypeDesc::HALF || spec.format.basetype == TypeDesc::FLOAT ||
                  spec.format.basetype == TypeDesc::DOUBLE;
  info.bits = static_cast<int>(spec.format.size() * 8);
  int bps = spec.get_int_attribute("oiio:BitsPerSample", 0);
  if (bps > 0) info.bits = bps;
  info.exposure_time = spec.get_float_attribute("ExposureTime", 0.0f);
  return info;
}

// Counts non-finite values and clamps negative ones to 0, in one branch-free pass the compiler
// vectorises (a per-pixel branchy loop cost as much as a quarter of a half-float EXR decode).
std::pair<size_t, size_t> validate_and_clamp(float* v, size_t n) {
  size_t nonfinite = 0, negatives = 0;
  constexpr float kMax = std::numeric_limits<float>::max();
  for (size_t i = 0; i < n; ++i) {
    const float x = v[i];
    nonfinite += !(std::abs(x) <= kMax);  // NaN and +-Inf
    negatives += x < 0;
    v[i] = x < 0 ? 0.0f : x;
  }
  return {nonfinite, negatives};
}

}  // namespace

void set_max_image_pixels(uint64_t pixels) { g_max_pixels = pixels; }
uint64_t max_image_pixels() { return g_max_pixels.load(); }
void set_memory_images(const std::map<std::string, std::vector<uint8_t>>* images) { g_memory_images = images; }

ImageInfo read_image_info(const fs::path& path) {
  auto in = open_input(path);
  return info_from_spec(in->spec(), in->format_name());
}

namespace {

void report_checks(const fs::path& path, size_t nonfinite, size_t negatives) {
  if (nonfinite)
    throw Error(path.string() + ": " + std::to_string(nonfinite) + " NaN or Inf pixel values");
  if (negatives)
    spdlog::warn("{}: clamped {} negative pixel values to 0", path.string(), negatives);
}

// Channels 0-2 of the image into data, rows contiguous, as `type`. For a scanline OpenEXR file
// whose three channels are stored as `type` this is OpenEXR's own read (read_native_scanlines):
// read_image would go through a conversion buffer of up to 64 MB that OpenImageIO allocates for every
// file (the file states per-channel formats, so it is not "native" to read_image), fresh from the
// kernel each time: 384 page faults per 512x256 float probe, and a copy. Other files use read_image.
bool read_rgb(Input& in, TypeDesc type, void* data) {
  const ImageSpec& spec = in->spec();
  bool native = std::string(in->format_name()) == "openexr" && spec.tile_width == 0 && spec.nchannels >= 3;
  for (int c = 0; native && c < 3; ++c) native = spec.channelformat(c) == type;
  if (native) return in->read_native_scanlines(0, 0, spec.y, spec.y + spec.height, spec.z, 0, 3, data);
  return in->read_image(0, 0, 0, 3, type, data);
}

// RGB(A) is decoded straight into px (channels 0-2; Rgb is three packed floats), grey is decoded into
// the red channel and replicated: no second buffer, one pass over the pixels after.
void decode_float_into(Input& in, const fs::path& path, Rgb* pixels, size_t n) {
  const ImageSpec& spec = in->spec();
  float* px = &pixels[0].r;
  const bool rgb = spec.nchannels >= 3;
  if (!(rgb ? read_rgb(in, TypeDesc::FLOAT, px) : in->read_image(0, 0, 0, 1, TypeDesc::FLOAT, px, sizeof(Rgb))))
    throw Error(path.string() + ": cannot decode image: " + first_line(in->geterror()));
  in->close();
  if (!rgb)
    for (size_t k = 0; k < n; ++k) pixels[k].g = pixels[k].b = pixels[k].r;
  const auto [nonfinite, negatives] = validate_and_clamp(px, n * 3);
  report_checks(path, nonfinite, negatives);
}

Image decode_float(Input& in, const fs::path& path) {
  Image img(in->spec().width, in->spec().height);
  decode_float_into(in, path, img.pixels.data(), img.size());
  return img;
}

ProbeImage decode_float_probe(Input& in, const fs::path& path) {
  const int w = in->spec().width, h = in->spec().height;
  FloatPixels px(static_cast<size_t>(w) * h);
  decode_float_into(in, path, px.data(), px.size());
  return ProbeImage::from_float(w, h, std::move(px));
}

// The colour channels (0-2, or the one grey channel) all stored as half.
bool stored_as_half(const ImageSpec& spec) {
  const int n = spec.nchannels >= 3 ? 3 : 1;
  for (int c = 0; c < n; ++c)
    if (spec.channelformat(c).basetype != TypeDesc::HALF) return false;
  return true;
}

// validate_and_clamp on half bit patterns: exponent all ones is NaN or Inf; the sign bit with a
// non-zero magnitude is negative (-0 is left as it is, as x < 0 leaves it for floats).
std::pair<size_t, size_t> validate_and_clamp_half(uint16_t* v, size_t n) {
  size_t nonfinite = 0, negatives = 0;
  for (size_t i = 0; i < n; ++i) {
    const uint16_t h = v[i];
    const bool negative = h > 0x8000;
    nonfinite += (h & 0x7c00) == 0x7c00;
    negatives += negative;
    v[i] = negative ? 0 : h;
  }
  return {nonfinite, negatives};
}

ProbeImage decode_half(Input& in, const fs::path& path) {
  const ImageSpec& spec = in->spec();
  const size_t n = static_cast<size_t>(spec.width) * spec.height;
  HalfPixels px(3 * n);
  const bool rgb = spec.nchannels >= 3;
  if (!(rgb ? read_rgb(in, TypeDesc::HALF, px.data())
            : in->read_image(0, 0, 0, 1, TypeDesc::HALF, px.data(), 3 * sizeof(uint16_t))))
    throw Error(path.string() + ": cannot decode image: " + first_line(in->geterror()));
  in->close();
  if (!rgb)
    for (size_t k = 0; k < n; ++k) px[3 * k + 1] = px[3 * k + 2] = px[3 * k];
  const auto [nonfinite, negatives] = validate_and_clamp_half(px.data(), px.size());
  report_checks(path, nonfinite, negatives);
  return ProbeImage::from_half(spec.width, spec.height, std::move(px));
}

}  // namespace

Image read_image(const fs::path& path, ImageInfo* info_out) {
  auto in = open_input(path);
  if (info_out) *info_out = info_from_spec(in->spec(), in->format_name());
  return decode_float(in, path);
}

ProbeImage read_probe_image(const fs::path& path, ImageInfo* info_out) {
  auto in = open_input(path);
  if (info_out) *info_out = info_from_spec(in->spec(), in->format_name());
  if (stored_as_half(in->spec())) return decode_half(in, path);
  return decode_float_probe(in, path);
}

ScopedExrThreads::ScopedExrThreads(int threads) {
  OIIO::getattribute("exr_threads", saved_);
  OIIO::attribute("exr_threads", threads);
}

ScopedExrThreads::~ScopedExrThreads() { OIIO::attribute("exr_threads", saved_); }

Image8 decode_image_8bit(const uint8_t* bytes, size_t size, const std::string& name) {
  // OpenImageIO picks its reader by the name's extension: give it the one the magic bytes say.
  const bool png = size >= 4 && bytes[0] == 0x89 && bytes[1] == 'P';
  const bool jpeg = size >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8;
  if (!png && !jpeg) throw Error(name + ": not a PNG or JPEG image");
  check_image_bytes(bytes, size, name, ImageKind::unknown, g_max_pixels.load());
  OIIO::Filesystem::IOMemReader proxy(bytes, size);
  const ImageSpec config = read_config(&proxy);
  auto in = ImageInput::open(png ? "texture.png" : "texture.jpg", &config);
  if (!in) throw Error(name + ": cannot read image: " + first_line(OIIO::geterror()));
  check_header(in->spec(), name);
  Image8 out;
  out.width = in->spec().width;
  out.height = in->spec().height;
  out.channels = std::min(in->spec().nchannels, 4);
  out.pixels.resize(static_cast<size_t>(out.width) * out.height * out.channels);
  if (!in->read_image(0, 0, 0, out.channels, TypeDesc::UINT8, out.pixels.data()))
    throw Error(name + ": cannot decode image: " + first_line(in->geterror()));
  return out;
}

std::vector<uint16_t> read_image_codes(const fs::path& path, ImageInfo* info_out) {
  auto in = open_input(path);
  const ImageSpec& spec = in->spec();
  ImageInfo info = info_from_spec(spec, in->format_name());
  if (info.is_float) throw Error(path.string() + ": expected an 8- or 16-bit image, got floating point");
  const int nc = std::min(spec.nchannels, 3);
  TypeDesc type = spec.format.size() <= 1 ? TypeDesc::UINT8 : TypeDesc::UINT16;
  std::vector<uint16_t> out(static_cast<size_t>(spec.width) * spec.height * 3);
  if (type == TypeDesc::UINT8) {
    std::vector<uint8_t> buf(static_cast<size_t>(spec.width) * spec.height * nc);
    if (!in->read_image(0, 0, 0, nc, type, buf.data()))
      throw Error(path.string() + ": cannot decode image: " + first_line(in->geterror()));
    for (size_t i = 0; i < out.size() / 3; ++i)
      for (int k = 0; k < 3; ++k) out[i * 3 + k] = buf[i * nc + (nc >= 3 ? k : 0)];  // grey (+ alpha): grey
    info.bits = 8;
  } else {
    std::vector<uint16_t> buf(static_cast<size_t>(spec.width) * spec.height * nc);
    if (!in->read_image(0, 0, 0, nc, type, buf.data()))
      throw Error(path.string() + ": cannot decode image: " + first_line(in->geterror()));
    for (size_t i = 0; i < out.size() / 3; ++i)
      for (int k = 0; k < 3; ++k) out[i * 3 + k] = buf[i * nc + (nc >= 3 ? k : 0)];  // grey (+ alpha): grey
    info.bits = 16;
  }
  if (info_out) *info_out = info;
  return out;
}

namespace {
void add_attributes(ImageSpec& spec, const Attributes& attrs) {
  for (const auto& [key, value] : attrs) {
    std::visit(
        [&, k = key](const auto& v) {
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, int>) {
            spec.attribute(k, v);
          } else if constexpr (std::is_same_v<T, float>) {
            spec.attribute(k, v);
          } else if constexpr (std::is_same_v<T, std::string>) {
            spec.attribute(k, v);
          } else {
            spec.attribute(k, TypeDesc(TypeDesc::FLOAT, static_cast<int>(v.size())), v.data());
          }
        },
        value);
  }
}

void write_with_oiio(const fs::path& final_path, const fs::path& tmp, const ImageSpec& spec,
                     TypeDesc type, const void* data) {
  auto out = ImageOutput::create(tmp.string());
  if (!out) throw Error(final_path.string() + ": cannot write: " + first_line(OIIO::geterror()));
  if (!out->open(tmp.string(), spec) || !out->write_image(type, data) || !out->close())
    throw Error(final_path.string() + ": cannot write: " + first_line(out->geterror()));
}
}  // namespace

void write_exr(const fs::path& path, const Image& img, const Attributes& attrs) {
  ImageSpec spec(img.width, img.height, 3, TypeDesc::FLOAT);
  spec.channelnames = {"R", "G", "B"};
  spec.attribute("compression", "zip");
  add_attributes(spec, attrs);
  write_atomically(path, [&](const fs::path& tmp) {
    write_with_oiio(path, tmp, spec, TypeDesc::FLOAT, img.pixels.data());
  });
}

uint8_t srgb_encode_8bit(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  float s = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
  return static_cast<uint8_t>(std::lround(std::clamp(s, 0.0f, 1.0f) * 255.0f));
}

namespace {
std::vector<uint8_t> srgb_codes(const Image& img, double exposure) {
  const float scale = static_cast<float>(std::exp2(exposure));
  std::vector<uint8_t> px(img.size() * 3);
  for (size_t i = 0; i < img.size(); ++i)
    for (int k = 0; k < 3; ++k) px[i * 3 + k] = srgb_encode_8bit(img.pixels[i][k] * scale);
  return px;
}

// OpenImageIO writes into memory through an IOProxy; `name` only picks the format by extension.
std::vector<uint8_t> encode_with_oiio(const char* name, const ImageSpec& spec, TypeDesc type, const void* data) {
  OIIO::Filesystem::IOVecOutput mem;
  auto out = ImageOutput::create(name, &mem);
  if (!out || !out->open(name, spec) || !out->write_image(type, data) || !out->close())
    throw Error(std::string("cannot encode ") + name + " in memory: " +
                first_line(out ? out->geterror() : OIIO::geterror()));
  return mem.buffer();
}
}  // namespace

std::vector<uint8_t> exr_bytes(const Image& img, const Attributes& attrs) {
  ImageSpec spec(img.width, img.height, 3, TypeDesc::FLOAT);
  spec.channelnames = {"R", "G", "B"};
  spec.attribute("compression", "zip");
  add_attributes(spec, attrs);
  return encode_with_oiio("image.exr", spec, TypeDesc::FLOAT, img.pixels.data());
}

std::vector<uint8_t> png_bytes(const Image& img, double exposure) {
  std::vector<uint8_t> px = srgb_codes(img, exposure);
  return encode_with_oiio("image.png", ImageSpec(img.width, img.height, 3, TypeDesc::UINT8), TypeDesc::UINT8,
                          px.data());
}

void write_png(const fs::path& path, const Image& img, double exposure) {
  std::vector<uint8_t> px = srgb_codes(img, exposure);
  ImageSpec spec(img.width, img.height, 3, TypeDesc::UINT8);
  write_atomically(path, [&](const fs::path& tmp) {
    write_with_oiio(path, tmp, spec, TypeDesc::UINT8, px.data());
  });
}

std::map<std::string, std::string> read_image_attributes(const fs::path& path) {
  auto in = open_input(path);
  std::map<std::string, std::string> out;
  for (const auto& p : in->spec().extra_attribs) out[p.name().string()] = p.get_string();
  return out;
}

}  // namespace pf
