#include "view/probe_query.h"

#include <charconv>
#include <cmath>
#include <set>

namespace pf {
namespace {

bool parse_double(const std::string& s, double* out) {
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, *out);
  return ec == std::errc() && p == end && !s.empty() && std::isfinite(*out);
}

template <typename T>
bool parse_int(const std::string& s, T* out) {
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, *out);
  return ec == std::errc() && p == end && !s.empty();
}

std::string shown(const std::string& v) {
  std::string out;
  for (char c : v.substr(0, 40)) out += (c >= 32 && c < 127) ? c : '?';  // keep the reason one printable line
  return "\"" + out + (v.size() > 40 ? "...\"" : "\"");
}

}  // namespace

ProbeQueryResult parse_probe_query(const std::multimap<std::string, std::string>& params) {
  static const std::set<std::string> known = {"x", "y", "z", "w", "format", "exposure", "spp", "seed"};
  auto fail = [](std::string why) { return ProbeQueryResult{std::nullopt, std::move(why)}; };
  for (const auto& [k, v] : params) {
    if (!known.count(k)) return fail("unknown parameter " + shown(k) + " (expected x, y, z, w, format, exposure, spp, seed)");
    if (params.count(k) > 1) return fail("parameter " + k + " given more than once");
  }
  auto get = [&](const char* k) -> const std::string* {
    auto it = params.find(k);
    return it == params.end() ? nullptr : &it->second;
  };
  ProbeQuery q;
  double xyz[3];
  const char* axes[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    const std::string* s = get(axes[i]);
    if (!s) return fail(std::string("missing parameter ") + axes[i] + " (GET /probe?x=..&y=..&z=..&w=..)");
    if (!parse_double(*s, &xyz[i]) || std::abs(xyz[i]) > 1e9)
      return fail(std::string(axes[i]) + ": expected a finite number of magnitude at most 1e9, got " + shown(*s));
  }
  q.position = {xyz[0], xyz[1], xyz[2]};
  if (const std::string* s = get("w"))
    if (!parse_int(*s, &q.width) || q.width < 8 || q.width > 2048 || q.width % 2)
      return fail("w: expected an even width from 8 to 2048, got " + shown(*s));
  if (const std::string* s = get("format")) {
    if (*s == "png") q.format = ProbeQuery::Format::Png;
    else if (*s == "exr") q.format = ProbeQuery::Format::Exr;
    else return fail("format: expected png or exr, got " + shown(*s));
  }
  if (const std::string* s = get("exposure"))
    if (!parse_double(*s, &q.exposure) || std::abs(q.exposure) > 64)
      return fail("exposure: expected stops from -64 to 64, got " + shown(*s));
  if (const std::string* s = get("spp"))
    if (!parse_int(*s, &q.spp) || q.spp < 1 || q.spp > 1024)
      return fail("spp: expected 1 to 1024 samples per pixel, got " + shown(*s));
  if (const std::string* s = get("seed"))
    if (!parse_int(*s, &q.seed)) return fail("seed: expected a non-negative integer, got " + shown(*s));
  return {q, ""};
}

}  // namespace pf
