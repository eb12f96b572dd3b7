#include "io/pfield.h"

#include <Imath/half.h>

#include <bit>
#include <fstream>
#include <iterator>

#include "io/atomic_file.h"

namespace pf {
namespace fs = std::filesystem;
static_assert(std::endian::native == std::endian::little, "the .pfield writer assumes a little-endian host");

namespace {
constexpr char kMagic[4] = {'P', 'F', 'L', 'D'};
constexpr size_t kHeaderBytes = 4 + 4 + 4 + 8;
constexpr size_t kChunkHeaderBytes = 4 + 8;

struct CrcTable {
  uint32_t t[256];
  CrcTable() {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
  }
};
}  // namespace

// CRC-32 (IEEE 802.3, as zlib's): a dozen lines, so no dependency for it.
uint32_t crc32(std::span<const uint8_t> bytes, uint32_t crc) {
  static const CrcTable table;
  crc = ~crc;
  for (uint8_t b : bytes) crc = table.t[(crc ^ b) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

std::string fourcc_string(const FourCC& f) {
  std::string s(f.begin(), f.end());
  for (char& c : s)
    if (c < 32 || c > 126) c = '?';
  return s;
}

void ByteWriter::raw(const void* p, size_t n) {
  const auto* b = static_cast<const uint8_t*>(p);
  buf_.insert(buf_.end(), b, b + n);
}
void ByteWriter::f16(float v) {
  Imath::half h(v);
  uint16_t bits = h.bits();
  raw(&bits, 2);
}

void ByteReader::fail(const std::string& what) const { throw Error(ctx_ + ": " + what); }
void ByteReader::need(size_t n) {
  if (n > b_.size() - pos_) fail("truncated or corrupt (read past the end of the chunk)");
}
#define PF_READ(T)            \
  T v;                        \
  need(sizeof(T));            \
  std::memcpy(&v, b_.data() + pos_, sizeof(T)); \
  pos_ += sizeof(T);          \
  return v
uint8_t ByteReader::u8() { PF_READ(uint8_t); }
uint32_t ByteReader::u32() { PF_READ(uint32_t); }
uint64_t ByteReader::u64() { PF_READ(uint64_t); }
int32_t ByteReader::i32() { PF_READ(int32_t); }
float ByteReader::f32() { PF_READ(float); }
double ByteReader::f64() { PF_READ(double); }
#undef PF_READ
float ByteReader::f16() {
  need(2);
  uint16_t bits;
  std::memcpy(&bits, b_.data() + pos_, 2);
  pos_ += 2;
  Imath::half h;
  h.setBits(bits);
  return static_cast<float>(h);
}
std::string ByteReader::str(size_t max_len) {
  uint32_t n = u32();
  if (n > max_len) fail("string of " + std::to_string(n) + " bytes is implausible (corrupt)");
  need(n);
  std::string s(reinterpret_cast<const char*>(b_.data() + pos_), n);
  pos_ += n;
  return s;
}
uint64_t ByteReader::count(uint64_t item_bytes) {
  uint64_t n = u64();
  if (item_bytes > 0 && n > remaining() / item_bytes)
    fail("count " + std::to_string(n) + " does not fit in the chunk (corrupt or truncated)");
  return n;
}

void PfieldWriter::add_chunk(const FourCC& id, std::vector<uint8_t> payload) {
  for (auto& c : chunks_)
    if (c.first == id) {
      c.second = std::move(payload);
      return;
    }
  chunks_.emplace_back(id, std::move(payload));
}

size_t PfieldWriter::chunk_bytes(const FourCC& id) const {
  for (const auto& c : chunks_)
    if (c.first == id) return c.second.size();
  return 0;
}

std::vector<std::string> PfieldWriter::chunk_names() const {
  std::vector<std::string> out;
  for (const auto& c : chunks_) out.push_back(fourcc_string(c.first));
  return out;
}

size_t PfieldWriter::write(const fs::path& path) const {
  ByteWriter w;
  uint64_t payload = 0;
  for (const auto& c : chunks_) payload += kChunkHeaderBytes + c.second.size();
  for (char ch : kMagic) w.u8(static_cast<uint8_t>(ch));
  w.u32(version_);
  w.u32(static_cast<uint32_t>(chunks_.size()));
  w.u64(payload);
  for (const auto& c : chunks_) {
    for (char ch : c.first) w.u8(static_cast<uint8_t>(ch));
    w.u64(c.second.size());
    w.bytes(c.second);
  }
  w.u32(crc32(w.data()));
  const auto& bytes = w.data();
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    f.close();  // a failed flush (disk full) must fail the write, not leave a short file
    if (!f) throw Error(path.string() + ": cannot write");
  });
  return bytes.size();
}

PfieldReader::PfieldReader(const fs::path& path) : path_(path) {
  const std::string p = path.string();
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(p + ": cannot open");
  data_.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  parse();
}

PfieldReader::PfieldReader(std::vector<uint8_t> bytes, const fs::path& name) : path_(name), data_(std::move(bytes)) {
  parse();
}

void PfieldReader::parse() {
  const std::string p = path_.string();
  if (data_.size() < kHeaderBytes + 4 || std::memcmp(data_.data(), kMagic, 4) != 0)
    throw Error(p + ": not a .pfield file (bad magic or too short)");
  ByteReader h(std::span<const uint8_t>(data_).subspan(4, kHeaderBytes - 4), p + ": header");
  version_ = h.u32();
  uint32_t nchunks = h.u32();
  uint64_t payload = h.u64();
  if (version_ == 0 || version_ > kPfieldVersion)
    throw Error(p + ": .pfield version " + std::to_string(version_) + " is not supported (this build reads up to " +
                std::to_string(kPfieldVersion) + ")");
  if (payload != data_.size() - kHeaderBytes - 4)
    throw Error(p + ": truncated or corrupt (header says " + std::to_string(payload) + " payload bytes, file holds " +
                std::to_string(data_.size() - kHeaderBytes - 4) + ")");
  uint32_t stored;
  std::memcpy(&stored, data_.data() + data_.size() - 4, 4);
  if (crc32(std::span<const uint8_t>(data_).first(data_.size() - 4)) != stored)
    throw Error(p + ": corrupt (checksum mismatch)");
  size_t pos = kHeaderBytes, end = data_.size() - 4;
  for (uint32_t i = 0; i < nchunks; ++i) {
    if (end - pos < kChunkHeaderBytes) throw Error(p + ": corrupt (chunk table runs past the end)");
    FourCC id;
    std::memcpy(id.data(), data_.data() + pos, 4);
    uint64_t len;
    std::memcpy(&len, data_.data() + pos + 4, 8);
    pos += kChunkHeaderBytes;
    if (len > end - pos) throw Error(p + ": corrupt (chunk " + fourcc_string(id) + " runs past the end)");
    chunks_.emplace_back(id, std::span<const uint8_t>(data_).subspan(pos, len));
    pos += len;
  }
  if (pos != end) throw Error(p + ": corrupt (bytes after the last chunk)");
}

bool PfieldReader::has(const FourCC& id) const {
  for (const auto& c : chunks_)
    if (c.first == id) return true;
  return false;
}

std::span<const uint8_t> PfieldReader::chunk(const FourCC& id) const {
  for (const auto& c : chunks_)
    if (c.first == id) return c.second;
  throw Error(path_.string() + ": chunk " + fourcc_string(id) + " missing");
}

std::vector<std::pair<std::string, size_t>> PfieldReader::chunk_sizes() const {
  std::vector<std::pair<std::string, size_t>> out;
  for (const auto& c : chunks_) out.emplace_back(fourcc_string(c.first), c.second.size());
  return out;
}

}  // namespace pf
