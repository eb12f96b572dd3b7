#pragma once
// The .pfield container (docs/pfield-format.md): little-endian, versioned,
//   header:  magic "PFLD" | u32 version | u32 chunk count | u64 payload bytes
//   chunks:  fourcc (4 bytes) | u64 length | payload (length bytes)     ... repeated
//   trailer: u32 CRC-32 (IEEE) of everything before it
// Every count and offset is checked against the file size before use: a corrupt or truncated file is
// a pf::Error naming the file, never a crash. Components add their own chunks (e.g. "DIRC" for the
// direct part, "INDR" for the indirect part) without touching the container.
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/error.h"

namespace pf {

// Version 2: META lists the chunks a reader must understand ("required_chunks"); the direct part
// stores each cluster's plane frame and hull polygon. Version 1 files still load.
inline constexpr uint32_t kPfieldVersion = 2;

using FourCC = std::array<char, 4>;
inline FourCC fourcc(const char (&s)[5]) { return {s[0], s[1], s[2], s[3]}; }
std::string fourcc_string(const FourCC& f);

uint32_t crc32(std::span<const uint8_t> bytes, uint32_t crc = 0);

// Little-endian serialisation helpers for chunk payloads.
class ByteWriter {
 public:
  void u8(uint8_t v) { buf_.push_back(v); }
  void u32(uint32_t v) { raw(&v, 4); }
  void u64(uint64_t v) { raw(&v, 8); }
  void i32(int32_t v) { raw(&v, 4); }
  void f32(float v) { raw(&v, 4); }
  void f64(double v) { raw(&v, 8); }
  void f16(float v);
  void str(const std::string& s) { u32(static_cast<uint32_t>(s.size())); raw(s.data(), s.size()); }
  void bytes(std::span<const uint8_t> b) { buf_.insert(buf_.end(), b.begin(), b.end()); }
  std::vector<uint8_t>& data() { return buf_; }

 private:
  void raw(const void* p, size_t n);  // host is little-endian (checked at compile time in the .cpp)
  std::vector<uint8_t> buf_;
};

// Reads a chunk payload; every read is bounds-checked and throws pf::Error("<file>: <chunk>
// truncated") past the end.
class ByteReader {
 public:
  ByteReader(std::span<const uint8_t> b, std::string context) : b_(b), ctx_(std::move(context)) {}
  uint8_t u8();
  uint32_t u32();
  uint64_t u64();
  int32_t i32();
  float f32();
  double f64();
  float f16();
  std::string str(size_t max_len = 1 << 20);
  // A count of items of item_bytes each that must still fit in the payload (guards allocations).
  uint64_t count(uint64_t item_bytes);
  size_t remaining() const { return b_.size() - pos_; }
  [[noreturn]] void fail(const std::string& what) const;
  const std::string& context() const { return ctx_; }

 private:
  void need(size_t n);
  std::span<const uint8_t> b_;
  size_t pos_ = 0;
  std::string ctx_;
};

class PfieldWriter {
 public:
  void add_chunk(const FourCC& id, std::vector<uint8_t> payload);
  // Writes atomically (io/atomic_file.h). Returns the file size in bytes.
  size_t write(const std::filesystem::path& path) const;
  size_t chunk_bytes(const FourCC& id) const;
  std::vector<std::string> chunk_names() const;
  // The header's version (default the current one; tests write version 1 files to check that
  // readers still load them).
  void set_version(uint32_t v) { version_ = v; }

 private:
  uint32_t version_ = kPfieldVersion;
  std::vector<std::pair<FourCC, std::vector<uint8_t>>> chunks_;
};

class PfieldReader {
 public:
  explicit PfieldReader(const std::filesystem::path& path);  // reads and validates the whole file
  // Validates bytes already in memory; `name` stands for the file in errors (the fuzz target).
  PfieldReader(std::vector<uint8_t> bytes, const std::filesystem::path& name);
  bool has(const FourCC& id) const;
  // The payload of a chunk; throws pf::Error naming the file when it is absent.
  std::span<const uint8_t> chunk(const FourCC& id) const;
  ByteReader reader(const FourCC& id) const { return ByteReader(chunk(id), path_.string() + ": chunk " + fourcc_string(id)); }
  std::vector<std::pair<std::string, size_t>> chunk_sizes() const;
  const std::filesystem::path& path() const { return path_; }
  uint32_t version() const { return version_; }
  size_t file_bytes() const { return data_.size(); }

 private:
  void parse();
  std::filesystem::path path_;
  std::vector<uint8_t> data_;
  uint32_t version_ = 0;
  std::vector<std::pair<FourCC, std::span<const uint8_t>>> chunks_;
};

}  // namespace pf
