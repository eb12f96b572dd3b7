// Camera response files (capture/response): parsed, then used to merge a small bracket set of the
// curve's own bit depth, as `probefield merge --response` does.
#include <cstdint>
#include <string>

#include "capture/hdr_merge.h"
#include "capture/response.h"
#include "fuzz_common.h"

namespace {
pf::BracketImages brackets(int bits) {
  pf::BracketImages set;
  set.width = 8, set.height = 4, set.bits = bits;
  const int max_code = (1 << bits) - 1;
  for (int e = 0; e < 3; ++e) {
    std::vector<uint16_t> codes(8 * 4 * 3);
    for (size_t i = 0; i < codes.size(); ++i) codes[i] = static_cast<uint16_t>((i * 37 + e * 101) * max_code / 400 % (max_code + 1));
    set.codes.push_back(codes);
    set.exposures.push_back(0.01 * (1 << (2 * e)));
    set.files.push_back("/fuzz/b" + std::to_string(e) + ".png");
  }
  return set;
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pf::fuzz::init();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const pf::BracketImages set8 = brackets(8), set16 = brackets(16);
  const std::string text(reinterpret_cast<const char*>(data), size);
  pf::fuzz::refused_or_read([&] {
    pf::ResponseCurve curve = pf::parse_response(text, "/fuzz/response.json");
    pf::HdrMerger merger(curve);
    merger.merge(curve.bits == 8 ? set8 : set16);
  });
  return 0;
}
