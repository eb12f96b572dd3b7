#include "core/probe_spill.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <stdlib.h>

#include "core/error.h"

namespace pf {
namespace {
namespace fs = std::filesystem;

// A fresh directory, removed at the end (core's tests do not link the testing helpers' namespace
// into their unity batch: it would shadow gtest's ::testing there).
struct ScratchDir {
  fs::path dir;
  ScratchDir() {
    std::string t = (fs::temp_directory_path() / "pf_spill_test_XXXXXX").string();
    dir = ::mkdtemp(t.data()) ? fs::path(t) : fs::path();
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  const fs::path& path() const { return dir; }
};

ProbeImage float_probe(int w, int h, float seed) {
  FloatPixels px(static_cast<size_t>(w) * h);
  for (size_t k = 0; k < px.size(); ++k) px[k] = Rgb(seed + k, seed - k * 0.5f, seed * k);
  return ProbeImage::from_float(w, h, std::move(px));
}

ProbeImage half_probe(int w, int h, uint16_t seed) {
  HalfPixels px(static_cast<size_t>(w) * h * 3);
  for (size_t k = 0; k < px.size(); ++k) px[k] = static_cast<uint16_t>((seed + 7 * k) & 0x7bff);  // finite halves
  return ProbeImage::from_half(w, h, std::move(px));
}

bool same_pixels(const ProbeImage& a, const ProbeImage& b) {
  if (a.width != b.width || a.height != b.height || a.is_half() != b.is_half()) return false;
  for (size_t k = 0; k < a.size(); ++k)
    if (!(a[k] == b[k])) return false;
  return true;
}

// RssFile of this process, in kB (/proc/self/status).
long rss_file_kb() {
  std::ifstream in("/proc/self/status");
  for (std::string key; in >> key;) {
    long v = 0;
    if (key == "RssFile:" && in >> v) return v;
  }
  return -1;
}

TEST(ProbeSpill, SlotsReadBackTheirPixelsAndLeaveNoFile) {
  ScratchDir tmp;
  const ProbeImage f = float_probe(64, 32, 3), h = half_probe(64, 32, 11);
  std::shared_ptr<ProbeSpill> spill = ProbeSpill::create(tmp.path(), 3, f.bytes());
  const ProbeImage sf = spill_probe(spill, 0, f), sh = spill_probe(spill, 2, h);
  EXPECT_TRUE(sf.is_spilled());
  EXPECT_TRUE(sh.is_spilled());
  EXPECT_TRUE(same_pixels(sf, f));
  EXPECT_TRUE(same_pixels(sh, h));
  // The file is unlinked from the start: nothing in the directory, whatever ends the process.
  EXPECT_TRUE(fs::is_empty(tmp.path()));
  // Copies and moves of a spilled image read the same slot; of an owned one, their own pixels.
  ProbeImage copy = sh, moved = std::move(copy);
  EXPECT_TRUE(same_pixels(moved, h));
  EXPECT_TRUE(copy.empty());
  ProbeImage owned = f, owned_moved;
  owned_moved = std::move(owned);
  EXPECT_FALSE(owned_moved.is_spilled());
  EXPECT_TRUE(same_pixels(owned_moved, f));
  // An image larger than a slot stays in memory (the capture's size check then names it).
  EXPECT_FALSE(spill_probe(spill, 1, float_probe(128, 64, 1)).is_spilled());
  // The spill stays open while an image of it lives.
  std::weak_ptr<ProbeSpill> weak = spill;
  spill.reset();
  EXPECT_FALSE(weak.expired());
  EXPECT_TRUE(same_pixels(sf, f));
}

TEST(ProbeSpill, ReleasedPagesLeaveTheProcess) {
  ScratchDir tmp;
  const int w = 1024, h = 512;  // 6 MB of floats
  const ProbeImage f = float_probe(w, h, 1);
  auto spill = ProbeSpill::create(tmp.path(), 1, f.bytes());
  const ProbeImage s = spill_probe(spill, 0, f);
  const long before = rss_file_kb();
  double sum = 0;
  for (size_t k = 0; k < s.size(); k += 256) sum += s[k].r;  // touches every page
  const long touched = rss_file_kb();
  s.release_pages();
  const long released = rss_file_kb();
  EXPECT_GT(sum, 0);
  EXPECT_GT(touched - before, 5000) << "reading the slot maps its pages";
  EXPECT_LT(released - before, 1000) << "release_pages gives them back";
  EXPECT_TRUE(same_pixels(s, f)) << "and they read the same afterwards";
}

TEST(ProbeSpill, AMissingDirectoryIsNamed) {
  ScratchDir tmp;
  try {
    ProbeSpill::create(tmp.path() / "no" / "such", 2, 1024);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no/such"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pf
