#pragma once
// What an image's first bytes say it is, checked before OpenImageIO opens it. Two reasons:
//  - OpenImageIO picks its reader by the extension and falls back to any reader that accepts the
//    bytes, so a PNG named .exr is read as a PNG: we refuse content that contradicts the name.
//  - OpenImageIO 2.4's PNG reader lets libpng print its own "libpng error: ..." line on stderr
//    before returning the error (its error handler returns, so libpng's default one also runs),
//    which breaks the one-line error rule. The PNG chunk structure (signature, IHDR, lengths,
//    CRCs, IEND) is checked here first, so damaged PNGs get our one line and libpng never sees them.
//    A PNG whose chunks are intact but whose compressed pixels are not can still reach libpng.
//  - OpenEXR 3.1 allocates what a header attribute's size says before reading it: an OpenEXR
//    header's attributes (name, type, size) are walked first, and every size must fit in the file;
//    and it sizes its line buffers by the data window, so --max-pixels is applied to it here.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace pf {

enum class ImageKind { unknown, exr, png, jpeg, tiff, hdr };

// By magic bytes; unknown when the bytes match none of the kinds.
ImageKind image_kind_of_bytes(const uint8_t* bytes, size_t size);
// By extension (case-insensitive); unknown for any other extension.
ImageKind image_kind_of_name(const std::filesystem::path& name);
const char* image_kind_name(ImageKind kind);

// Throws pf::Error naming `name` when the bytes are a known kind other than `named` (unknown
// `named`: any kind is accepted), or are a PNG whose chunk structure is broken, or an OpenEXR file
// whose header attributes state more bytes than the file holds or whose data window or tile size
// has more than `max_pixels` pixels (OpenEXR allocates by them when it opens the file).
void check_image_bytes(const uint8_t* bytes, size_t size, const std::string& name, ImageKind named,
                       uint64_t max_pixels = UINT64_MAX);

// The same for a file: reads its first bytes, and the whole file (PNG) or header (OpenEXR).
void check_image_file(const std::filesystem::path& path, uint64_t max_pixels = UINT64_MAX);

}  // namespace pf
