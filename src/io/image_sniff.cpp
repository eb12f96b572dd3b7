#include "io/image_sniff.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <fstream>
#include <functional>
#include <optional>
#include <vector>

#include "core/error.h"

namespace pf {
namespace fs = std::filesystem;

namespace {

constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
// libpng's default user limits (PNG_USER_WIDTH_MAX, PNG_USER_HEIGHT_MAX): above them it warns on
// stderr and then fails.
constexpr uint32_t kLibpngMaxSide = 1000000;

uint32_t be32(const uint8_t* p) {
  return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | uint32_t(p[3]);
}

// Reads n bytes at offset `at` of the file or buffer being checked (the caller bounds at + n).
using ReadAt = std::function<void(size_t at, size_t n, uint8_t* out)>;

// The bit depths libpng accepts for each colour type (PNG specification, table 11.1).
bool valid_depth(int color_type, int depth) {
  switch (color_type) {
    case 0: return depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16;
    case 3: return depth == 1 || depth == 2 || depth == 4 || depth == 8;
    case 2: case 4: case 6: return depth == 8 || depth == 16;
    default: return false;
  }
}

// Returns the colour type.
int check_ihdr(const uint8_t* d, uint32_t length, const std::function<Error(const std::string&)>& bad) {
  if (length != 13) throw bad("IHDR chunk has length " + std::to_string(length) + ", not 13");
  const uint32_t w = be32(d), h = be32(d + 4);
  if (w == 0 || h == 0) throw bad("IHDR says the image has no pixels");
  if (w > kLibpngMaxSide || h > kLibpngMaxSide)
    throw bad("IHDR size " + std::to_string(w) + "x" + std::to_string(h) + " is above libpng's limit of " +
              std::to_string(kLibpngMaxSide) + " a side");
  const int depth = d[8], color = d[9];
  if (!valid_depth(color, depth))
    throw bad("IHDR colour type " + std::to_string(color) + " with bit depth " + std::to_string(depth) + " is not valid");
  if (d[10] != 0 || d[11] != 0 || d[12] > 1) throw bad("IHDR compression, filter or interlace method is not valid");
  return color;
}

// Walks the chunks up to IEND: every length within the file, every type four ASCII letters, every
// CRC right, IHDR first and valid, no unknown critical chunk, a palette before the pixels of a
// palette image.
void check_png(size_t size, const ReadAt& read, const std::string& name) {
  auto bad = [&](const std::string& what) { return Error(name + ": damaged PNG: " + what); };
  std::vector<uint8_t> buf(1 << 16);
  size_t at = sizeof kPngSignature;
  bool first = true, have_plte = false, have_idat = false;
  int color = 0;
  for (;;) {
    if (size - at < 12) throw bad(at == size ? "no IEND chunk (the file is truncated)" : "truncated chunk at byte " + std::to_string(at));
    uint8_t head[8];
    read(at, 8, head);
    const uint32_t length = be32(head);
    const std::string type(reinterpret_cast<const char*>(head + 4), 4);
    if (!std::all_of(type.begin(), type.end(), [](char c) { return std::isalpha(static_cast<unsigned char>(c)); }))
      throw bad("invalid chunk type at byte " + std::to_string(at));
    if (length > 0x7fffffffu || length > size - at - 12)
      throw bad(type + " chunk at byte " + std::to_string(at) + " runs past the end of the file");
    uLong crc = crc32(crc32(0L, Z_NULL, 0), head + 4, 4);
    std::array<uint8_t, 13> ihdr{};
    for (size_t done = 0; done < length;) {
      const size_t n = std::min<size_t>(buf.size(), length - done);
      read(at + 8 + done, n, buf.data());
      if (done == 0 && type == "IHDR") std::memcpy(ihdr.data(), buf.data(), std::min<size_t>(n, ihdr.size()));
      crc = crc32(crc, buf.data(), static_cast<uInt>(n));
      done += n;
    }
    uint8_t stored[4];
    read(at + 8 + length, 4, stored);
    if (crc != be32(stored)) throw bad(type + " chunk at byte " + std::to_string(at) + " fails its CRC");
    if (first != (type == "IHDR")) throw bad(first ? "the first chunk is not IHDR" : "a second IHDR chunk");
    if (type == "IHDR") {
      color = check_ihdr(ihdr.data(), length, bad);
    } else if (type == "PLTE") {
      if (length == 0 || length % 3 != 0 || length > 768) throw bad("PLTE chunk has length " + std::to_string(length));
      have_plte = true;
    } else if (type == "IDAT") {
      if (color == 3 && !have_plte) throw bad("a palette image without a PLTE chunk before its pixels");
      have_idat = true;
    } else if (type == "IEND") {
      if (!have_idat) throw bad("no IDAT chunk");
      return;
    } else if (std::isupper(static_cast<unsigned char>(type[0]))) {
      throw bad("unknown critical chunk " + type);
    }
    first = false;
    at += 12 + length;
  }
}

uint32_t le32(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

// OpenEXR reads the value of a type it knows by the type, not by the size the file states: a
// fixed-size type takes its size, a channel list runs to its empty name, a preview takes 8 + 4 w h
// bytes. A stated size that disagrees puts OpenEXR's reading and the walk at different bytes, and
// OpenEXR then reads the rest of the header as something else: the probe fuzz target found a file
// whose channel list lost its end (the walk passed it), so that OpenEXR read the next bytes as an
// attribute of 1.9 GB (3.4 s of CPU under ASan, 4 x 1.9 GB mapped inside OpenImageIO's open). So
// those types' structure must fill exactly the size stated (the values themselves are not decoded).
int exr_fixed_size(const std::string& type) {
  static const std::array<std::pair<const char*, int>, 24> kSizes = {{
      {"box2i", 16}, {"box2f", 16}, {"int", 4}, {"float", 4}, {"double", 8}, {"v2i", 8}, {"v2f", 8},
      {"v2d", 16}, {"v3i", 12}, {"v3f", 12}, {"v3d", 24}, {"m33f", 36}, {"m33d", 72}, {"m44f", 64},
      {"m44d", 128}, {"chromaticities", 32}, {"compression", 1}, {"envmap", 1}, {"lineOrder", 1},
      {"deepImageState", 1}, {"keycode", 28}, {"timecode", 8}, {"rational", 8}, {"tiledesc", 9}}};
  for (const auto& [t, n] : kSizes)
    if (type == t) return n;
  return 0;
}

// OpenEXR sizes its line (or tile) buffers by the data window (or tile size) when the file is
// opened, before OpenImageIO hands us the header: a 670-byte file whose dataWindow said 983072x1
// pixels took 250 MB and 5.6 s (mostly page faults) in the probe fuzz target (2026-12-21). So the
// --max-pixels bound is applied here, to every part's window and tile size, from the header alone.
struct ExrExtent {
  const char* what;
  int64_t width, height;
};

template <class Bad>
void check_exr_extent(const ExrExtent& e, uint64_t max_pixels, const std::string& name, const Bad& bad) {
  if (e.width <= 0 || e.height <= 0)
    throw bad(std::string(e.what) + " " + std::to_string(e.width) + "x" + std::to_string(e.height) + " has no pixels");
  const uint64_t pixels = static_cast<uint64_t>(e.width) * static_cast<uint64_t>(e.height);  // each < 2^33
  if (pixels > max_pixels)
    throw Error(name + ": " + e.what + " " + std::to_string(e.width) + "x" + std::to_string(e.height) +
                " exceeds the limit of " + std::to_string(max_pixels) + " pixels (--max-pixels)");
}

// The extent a dataWindow (box2i: xmin ymin xmax ymax) or tiles (tiledesc: xSize ySize mode)
// attribute states; the walk has checked that the value has the type's size.
std::optional<ExrExtent> exr_extent(const std::string& attribute, const std::string& type, size_t at,
                                    const ReadAt& read) {
  if (attribute == "dataWindow" && type == "box2i") {
    uint8_t b[16];
    read(at, 16, b);
    auto i32 = [&](int k) { return static_cast<int64_t>(static_cast<int32_t>(le32(b + 4 * k))); };
    return ExrExtent{"image size", i32(2) - i32(0) + 1, i32(3) - i32(1) + 1};
  }
  if (attribute == "tiles" && type == "tiledesc") {
    uint8_t b[8];
    read(at, 8, b);
    return ExrExtent{"tile size", int64_t(le32(b)), int64_t(le32(b + 4))};
  }
  return std::nullopt;
}

template <class Bad>
void check_exr_value(const std::string& attribute, const std::string& type, size_t at, size_t n, size_t max_name,
                     const ReadAt& read, const Bad& bad) {
  auto mismatch = [&](const std::string& what) {
    return bad("attribute " + attribute + " (" + type + ") states " + std::to_string(n) + " bytes, " + what);
  };
  if (const int fixed = exr_fixed_size(type); fixed > 0 && n != static_cast<size_t>(fixed))
    throw mismatch("the type has " + std::to_string(fixed));
  if (type == "chlist") {  // entries: a name, then 16 bytes; an empty name ends the list
    size_t k = 0;
    for (;;) {
      size_t len = 0;
      uint8_t c = 1;
      while (k < n && len <= max_name) {
        read(at + k++, 1, &c);
        if (c == 0) break;
        ++len;
      }
      if (c != 0) throw mismatch("its channel list does not end within them");
      if (len == 0) break;
      k += 16;
    }
    if (k != n) throw mismatch("its channel list takes " + std::to_string(k));
  }
  if (type == "preview") {
    if (n < 8) throw mismatch("a preview takes at least 8");
    uint8_t wh[8];
    read(at, 8, wh);
    const uint64_t pixels = uint64_t(le32(wh)) * le32(wh + 4);  // < 2^64: no overflow
    if ((n - 8) % 4 != 0 || pixels != (n - 8) / 4)
      throw mismatch("its preview is " + std::to_string(le32(wh)) + "x" + std::to_string(le32(wh + 4)) + " pixels");
  }
}

// OpenEXR 3.1 reads every header attribute into a buffer of the size the file states before it
// notices that the file ends (a string attribute: std::string::resize to that size): a 1 kB file
// stating 1.6 GB for Exif:ImageHistory took 1.6 GB and over 5 s inside OpenImageIO's open (found by
// the probe fuzz target, 2026-12-20), and a capture opens its probes in parallel. So the header's
// structure is walked first: the preamble, then per attribute its name, its type name and its size,
// which must fit in the rest of the file; the values are skipped, not decoded. Multi-part files:
// every header, up to the empty one that ends the list.
void check_exr(size_t size, const ReadAt& read, const std::string& name, uint64_t max_pixels) {
  auto bad = [&](const std::string& what) { return Error(name + ": damaged OpenEXR header: " + what); };
  if (size < 8) throw bad("the file ends inside its 8-byte preamble");
  uint8_t pre[8];
  read(0, 8, pre);
  const uint32_t flags = le32(pre + 4);
  const bool multipart = (flags & 0x1000) != 0;
  const size_t max_name = (flags & 0x400) ? 255 : 31;  // long names flag
  size_t at = 8;
  auto read_string = [&](const char* what) {
    std::string s;
    const size_t start = at;
    for (;;) {
      if (at >= size) throw bad(std::string("the file ends inside an attribute ") + what + " at byte " + std::to_string(start));
      uint8_t c;
      read(at++, 1, &c);
      if (c == 0) return s;
      if (s.size() == max_name)
        throw bad(std::string("attribute ") + what + " at byte " + std::to_string(start) + " is longer than " +
                  std::to_string(max_name) + " bytes");
      s.push_back(static_cast<char>(c));
    }
  };
  for (;;) {
    bool empty = true;
    for (;;) {
      const std::string attribute = read_string("name");
      if (attribute.empty()) break;  // the end of this header
      empty = false;
      const std::string type = read_string("type");
      if (size - at < 4) throw bad("the file ends inside attribute " + attribute);
      uint8_t n4[4];
      read(at, 4, n4);
      at += 4;
      const int32_t n = static_cast<int32_t>(le32(n4));
      if (n < 0 || static_cast<uint64_t>(n) > size - at)
        throw bad("attribute " + attribute + " (" + type + ") states " + std::to_string(n) + " bytes, " +
                  std::to_string(size - at) + " remain in the file");
      check_exr_value(attribute, type, at, static_cast<size_t>(n), max_name, read, bad);
      if (const auto extent = exr_extent(attribute, type, at, read)) check_exr_extent(*extent, max_pixels, name, bad);
      at += static_cast<size_t>(n);
    }
    if (!multipart || empty) return;
  }
}

// The check once the kind of the bytes is known; `read` reaches the whole content.
void check_kind(ImageKind kind, size_t size, const ReadAt& read, const std::string& name, ImageKind named,
                uint64_t max_pixels) {
  if (named != ImageKind::unknown && kind != ImageKind::unknown && kind != named)
    throw Error(name + ": the content is " + image_kind_name(kind) + ", not " + image_kind_name(named) +
                " as the name says");
  if (kind == ImageKind::png) check_png(size, read, name);
  if (kind == ImageKind::exr) check_exr(size, read, name, max_pixels);
}

}  // namespace

ImageKind image_kind_of_bytes(const uint8_t* b, size_t n) {
  auto starts = [&](const char* magic, size_t len) { return n >= len && std::memcmp(b, magic, len) == 0; };
  if (n >= sizeof kPngSignature && std::memcmp(b, kPngSignature, sizeof kPngSignature) == 0) return ImageKind::png;
  if (starts("\x76\x2f\x31\x01", 4)) return ImageKind::exr;
  if (starts("\xff\xd8\xff", 3)) return ImageKind::jpeg;
  if (starts("II*\0", 4) || starts("MM\0*", 4) || starts("II+\0", 4) || starts("MM\0+", 4)) return ImageKind::tiff;
  if (starts("#?", 2)) return ImageKind::hdr;  // #?RADIANCE, #?RGBE
  return ImageKind::unknown;
}

ImageKind image_kind_of_name(const fs::path& name) {
  std::string ext = name.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".exr") return ImageKind::exr;
  if (ext == ".png") return ImageKind::png;
  if (ext == ".jpg" || ext == ".jpeg") return ImageKind::jpeg;
  if (ext == ".tif" || ext == ".tiff") return ImageKind::tiff;
  if (ext == ".hdr" || ext == ".rgbe") return ImageKind::hdr;
  return ImageKind::unknown;
}

const char* image_kind_name(ImageKind kind) {
  switch (kind) {
    case ImageKind::exr: return "OpenEXR";
    case ImageKind::png: return "PNG";
    case ImageKind::jpeg: return "JPEG";
    case ImageKind::tiff: return "TIFF";
    case ImageKind::hdr: return "Radiance HDR";
    case ImageKind::unknown: break;
  }
  return "unknown";
}

void check_image_bytes(const uint8_t* bytes, size_t size, const std::string& name, ImageKind named,
                       uint64_t max_pixels) {
  check_kind(image_kind_of_bytes(bytes, size), size,
             [bytes](size_t at, size_t n, uint8_t* out) { std::memcpy(out, bytes + at, n); }, name, named, max_pixels);
}

void check_image_file(const fs::path& path, uint64_t max_pixels) {
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  const uintmax_t size = fs::file_size(path, ec);
  if (!in || ec) throw Error(path.string() + ": cannot open image");
  // The walks read a few bytes at a time, mostly within the first kilobytes (an EXR header): those
  // come from one buffer. A seek on the stream drops its buffer, so a byte-wise walk through seeks
  // was a system call pair per byte: 7% of a `build --no-indirect` of 169 probes at 256x128.
  std::vector<uint8_t> first(static_cast<size_t>(std::min<uintmax_t>(size, 64 * 1024)));
  in.read(reinterpret_cast<char*>(first.data()), static_cast<std::streamsize>(first.size()));
  first.resize(static_cast<size_t>(in.gcount()));
  in.clear();
  uint8_t head[16] = {};
  const size_t got = std::min(first.size(), sizeof head);
  std::copy_n(first.begin(), got, head);
  auto read = [&](size_t at, size_t n, uint8_t* out) {
    if (at <= first.size() && n <= first.size() - at) {
      std::copy_n(first.begin() + static_cast<long>(at), n, out);
      return;
    }
    in.clear();
    in.seekg(static_cast<std::streamoff>(at));
    in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n));
    if (static_cast<size_t>(in.gcount()) != n) throw Error(path.string() + ": cannot read image (short read)");
  };
  check_kind(image_kind_of_bytes(head, got), static_cast<size_t>(size), read, path.string(), image_kind_of_name(path),
             max_pixels);
}

}  // namespace pf
