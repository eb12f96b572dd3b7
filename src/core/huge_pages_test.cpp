#include "core/huge_pages.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace pf {
namespace {

std::string thp_mode() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  std::getline(in, line);
  return line;  // e.g. "always [madvise] never"
}

long vmstat(const std::string& key) {
  std::ifstream in("/proc/vmstat");
  std::string k;
  long v = 0;
  while (in >> k >> v)
    if (k == key) return v;
  return -1;
}

// AnonHugePages (kB) of the mapping that holds p, from /proc/self/smaps.
long anon_huge_kb_at(const void* p) {
  std::ifstream in("/proc/self/smaps");
  const auto addr = reinterpret_cast<uintptr_t>(p);
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= addr && addr < hi;
      continue;
    }
    long kb = 0;
    if (inside && std::sscanf(line.c_str(), "AnonHugePages: %ld kB", &kb) == 1) return kb;
  }
  return -1;
}

TEST(HugePages, LargeBlocksStartOnAHugePageAndHoldEveryByte) {
  for (size_t bytes : {kHugePageBytes, kHugePageBytes * 6, kHugePageBytes * 3 + 123}) {
    auto* p = static_cast<uint8_t*>(huge_page_allocate(bytes));
    EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % kHugePageBytes, 0u) << bytes;
    for (size_t i = 0; i < bytes; ++i) p[i] = static_cast<uint8_t>(i * 7);
    size_t wrong = 0;
    for (size_t i = 0; i < bytes; ++i) wrong += p[i] != static_cast<uint8_t>(i * 7);
    EXPECT_EQ(wrong, 0u) << bytes;
    huge_page_deallocate(p, bytes);
  }
}

TEST(HugePages, SmallBlocksAndVectorsWork) {
  std::vector<uint16_t, HugePageAllocator<uint16_t>> small(1000, 3), large(3 * 2048 * 1024, 5);
  EXPECT_EQ(small[999], 3);
  EXPECT_EQ(large.back(), 5);
  large.resize(large.size() * 2, 9);  // reallocation: copy into a new block, free the old one
  EXPECT_EQ(large[3 * 2048 * 1024 - 1], 5);
  EXPECT_EQ(large.back(), 9);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(large.data()) % kHugePageBytes, 0u);
}

// Where the kernel offers transparent huge pages, a touched large block is backed by them.
TEST(HugePages, TouchedLargeBlocksGetHugePagesWhereTheKernelHasThem) {
  const std::string mode = thp_mode();
  if (mode.empty() || mode.find("[never]") != std::string::npos)
    GTEST_SKIP() << "transparent huge pages are off here (" << mode << ")";
  const size_t bytes = kHugePageBytes * 4;
  const long fallback_before = vmstat("thp_fault_fallback");
  auto* p = static_cast<uint8_t*>(huge_page_allocate(bytes));
  for (size_t i = 0; i < bytes; i += 4096) p[i] = 1;
  const long huge_kb = anon_huge_kb_at(p);
  const long fallback_after = vmstat("thp_fault_fallback");
  huge_page_deallocate(p, bytes);
  if (huge_kb == 0 && fallback_after > fallback_before)
    GTEST_SKIP() << "the kernel had no free huge page (thp_fault_fallback rose)";
  EXPECT_GT(huge_kb, 0) << "THP mode " << mode;
}

// Probe-sized blocks share regions: each holds its own bytes whatever the order of frees, and a
// freed slot is handed out again before the region grows.
TEST(HugePages, PooledBlocksHoldTheirBytesAndAreReused) {
  const size_t bytes = 700 * 1024 + 13;  // a 512x256 half probe is 768 KB
  std::vector<uint8_t*> blocks;
  for (int b = 0; b < 60; ++b) {  // more than one 32 MB region
    auto* p = static_cast<uint8_t*>(huge_page_allocate(bytes));
    for (size_t i = 0; i < bytes; ++i) p[i] = static_cast<uint8_t>(i * 7 + b);
    blocks.push_back(p);
  }
  size_t wrong = 0;
  for (int b = 0; b < 60; ++b)
    for (size_t i = 0; i < bytes; ++i) wrong += blocks[b][i] != static_cast<uint8_t>(i * 7 + b);
  EXPECT_EQ(wrong, 0u);
  for (int b = 0; b < 60; b += 2) huge_page_deallocate(blocks[b], bytes);
  auto* again = static_cast<uint8_t*>(huge_page_allocate(bytes));
  bool reused = false;
  for (int b = 0; b < 60; b += 2) reused |= again == blocks[b];
  EXPECT_TRUE(reused) << "a freed slot before a new one";
  huge_page_deallocate(again, bytes);
  for (int b = 1; b < 60; b += 2) {
    for (size_t i = 0; i < bytes; i += 4096) wrong += blocks[b][i] != static_cast<uint8_t>(i * 7 + b);
    huge_page_deallocate(blocks[b], bytes);
  }
  EXPECT_EQ(wrong, 0u);
}

// Where the kernel offers transparent huge pages, a region of touched probe-sized blocks is backed
// by them (a 512x256 float probe took 384 faults in 4 KB pages).
TEST(HugePages, TouchedPooledBlocksGetHugePagesWhereTheKernelHasThem) {
  const std::string mode = thp_mode();
  if (mode.empty() || mode.find("[never]") != std::string::npos)
    GTEST_SKIP() << "transparent huge pages are off here (" << mode << ")";
  const size_t bytes = 512 * 256 * 12;
  const long fallback_before = vmstat("thp_fault_fallback");
  std::vector<uint8_t*> blocks;
  for (int b = 0; b < 4; ++b) {
    blocks.push_back(static_cast<uint8_t*>(huge_page_allocate(bytes)));
    for (size_t i = 0; i < bytes; i += 4096) blocks.back()[i] = 1;
  }
  const long huge_kb = anon_huge_kb_at(blocks[1]);
  const long fallback_after = vmstat("thp_fault_fallback");
  for (auto* p : blocks) huge_page_deallocate(p, bytes);
  if (huge_kb == 0 && fallback_after > fallback_before)
    GTEST_SKIP() << "the kernel had no free huge page (thp_fault_fallback rose)";
  EXPECT_GE(huge_kb, 4096) << "THP mode " << mode;
}

}  // namespace
}  // namespace pf
