#include "io/manifest.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"
#include "io/atomic_file.h"

namespace pf {
namespace fs = std::filesystem;
using nlohmann::json;

std::optional<double> units_to_mm(const std::string& units) {
  if (units == "mm") return 1.0;
  if (units == "cm") return 10.0;
  if (units == "m") return 1000.0;
  return std::nullopt;
}

bool Manifest::has_images() const {
  for (const auto& p : probes)
    if (p.image.empty() && p.brackets.empty()) return false;
  return !probes.empty();
}

bool Manifest::bracketed() const {
  for (const auto& p : probes)
    if (!p.brackets.empty()) return true;
  return false;
}

const ProbeEntry* Manifest::find(const std::string& id) const {
  for (const auto& p : probes)
    if (p.id == id) return &p;
  return nullptr;
}

namespace {

// JSON has no NaN or Infinity, but Python's json module writes them. Turn such bare tokens into
// strings so the loader can say "position is not finite" instead of a parser offset.
std::string quote_nonfinite_tokens(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (in_string) {
      out += c;
      if (c == '\\' && i + 1 < text.size()) out += text[++i];
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
      out += c;
      continue;
    }
    for (const char* tok : {"-Infinity", "Infinity", "NaN"}) {
      size_t n = std::char_traits<char>::length(tok);
      if (text.compare(i, n, tok) == 0) {
        out += '"';
        out += tok;
        out += '"';
        i += n - 1;
        c = 0;
        break;
      }
    }
    if (c) out += c;
  }
  return out;
}

Mat3 parse_rotation(const json& j, const std::string& where) {
  auto fail = [&](const std::string& why) { throw Error(where + ": world_from_camera " + why); };
  if (!j.is_array() || j.size() != 3) fail("must be a 3x3 array of rows");
  Mat3 m;
  for (int r = 0; r < 3; ++r) {
    if (!j[r].is_array() || j[r].size() != 3) fail("must be a 3x3 array of rows");
    for (int c = 0; c < 3; ++c) {
      if (!j[r][c].is_number()) fail("holds a value that is not a number");
      m.m[r * 3 + c] = j[r][c].get<double>();
      if (!std::isfinite(m.m[r * 3 + c])) fail("is not finite");
    }
  }
  // Orthonormal with determinant +1 (a rotation, not a reflection).
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += m.m[a * 3 + k] * m.m[b * 3 + k];
      if (std::abs(d - (a == b ? 1.0 : 0.0)) > 1e-4) fail("is not a rotation (rows not orthonormal)");
    }
  Vec3 r0(m.m[0], m.m[1], m.m[2]), r1(m.m[3], m.m[4], m.m[5]), r2(m.m[6], m.m[7], m.m[8]);
  if (dot(cross(r0, r1), r2) < 0) fail("is not a rotation (determinant -1, a mirror)");
  return m;
}

}  // namespace

Manifest parse_manifest(const std::string& text, const fs::path& path, ManifestKind kind) {
  const std::string file = path.empty() ? std::string("<manifest>") : path.string();
  json j;
  try {
    j = json::parse(quote_nonfinite_tokens(text));
  } catch (const json::out_of_range& e) {
    throw Error(file + ": a number is not finite (overflows a double)");
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    auto pos = what.find("parse error");
    throw Error(file + ": malformed JSON: " + (pos == std::string::npos ? what : what.substr(pos)));
  }
  if (!j.is_object()) throw Error(file + ": malformed manifest: top level must be an object");
  Manifest m;
  m.path = path;
  const fs::path base = path.empty() ? fs::path() : path.parent_path();

  if (j.contains("units")) {
    if (!j["units"].is_string()) throw Error(file + ": \"units\" must be a string (mm, cm or m)");
    m.units = j["units"].get<std::string>();
  }
  auto mm = units_to_mm(m.units);
  if (!mm) throw Error(file + ": unknown units \"" + m.units + "\" (expected mm, cm or m)");
  m.mm_per_unit = *mm;

  if (j.contains("projection")) {
    if (!j["projection"].is_string()) throw Error(file + ": \"projection\" must be a string");
    auto p = parse_projection(j["projection"].get<std::string>());
    if (!p)
      throw Error(file + ": unknown projection \"" + j["projection"].get<std::string>() +
                  "\" (expected equirect or angular)");
    m.projection = *p;
  }
  Mat3 capture_rot;
  if (j.contains("world_from_camera")) capture_rot = parse_rotation(j["world_from_camera"], file);

  if (!j.contains("probes") || !j["probes"].is_array())
    throw Error(file + ": malformed manifest: \"probes\" must be an array");
  if (j["probes"].empty()) throw Error(file + ": the manifest has no probes");

  std::set<std::string> ids;
  for (size_t i = 0; i < j["probes"].size(); ++i) {
    const json& pj = j["probes"][i];
    std::string label = "probe #" + std::to_string(i);
    if (!pj.is_object()) throw Error(file + ": " + label + ": must be an object");
    ProbeEntry p;
    if (!pj.contains("id") || !pj["id"].is_string() || pj["id"].get<std::string>().empty())
      throw Error(file + ": " + label + ": missing or empty \"id\"");
    p.id = pj["id"].get<std::string>();
    label = "probe " + p.id;
    const std::string where = file + ": " + label;
    if (!ids.insert(p.id).second) throw Error(where + ": duplicate id");
    if (!pj.contains("position") || !pj["position"].is_array() || pj["position"].size() != 3)
      throw Error(where + ": \"position\" must be [x, y, z]");
    for (int k = 0; k < 3; ++k) {
      const json& v = pj["position"][k];
      if (v.is_string()) throw Error(where + ": position is not finite (" + v.get<std::string>() + ")");
      if (!v.is_number()) throw Error(where + ": position holds a value that is not a number");
      p.position[k] = v.get<double>();
      if (!std::isfinite(p.position[k])) throw Error(where + ": position is not finite");
    }
    p.world_from_camera = pj.contains("world_from_camera") ? parse_rotation(pj["world_from_camera"], where)
                                                           : capture_rot;
    if (pj.contains("image")) {
      if (!pj["image"].is_string()) throw Error(where + ": \"image\" must be a path string");
      p.image = base / pj["image"].get<std::string>();
    }
    if (pj.contains("brackets")) {
      if (!pj["brackets"].is_array() || pj["brackets"].empty())
        throw Error(where + ": \"brackets\" must be a non-empty array");
      for (const auto& bj : pj["brackets"]) {
        if (!bj.is_object() || !bj.contains("image") || !bj["image"].is_string())
          throw Error(where + ": each bracket needs an \"image\"");
        Bracket b;
        b.image = base / bj["image"].get<std::string>();
        if (bj.contains("exposure")) {
          if (!bj["exposure"].is_number() || !(bj["exposure"].get<double>() > 0) ||
              !std::isfinite(bj["exposure"].get<double>()))
            throw Error(where + ": bracket " + b.image.filename().string() +
                        ": exposure must be a positive number of seconds");
          b.exposure = bj["exposure"].get<double>();
        }
        p.brackets.push_back(std::move(b));
      }
    }
    if (kind == ManifestKind::Capture) {
      if (p.image.empty() && p.brackets.empty()) throw Error(where + ": no \"image\" (or \"brackets\")");
      if (!p.image.empty() && !fs::exists(p.image))
        throw Error(where + ": image not found: " + p.image.string());
      for (const auto& b : p.brackets)
        if (!fs::exists(b.image)) throw Error(where + ": bracket image not found: " + b.image.string());
    }
    m.probes.push_back(std::move(p));
  }
  // Two probes at one position make the capture plane's triangulation degenerate and are almost
  // always a copy-paste error in the manifest.
  double extent = 0;
  for (const auto& p : m.probes) extent = std::max(extent, length(p.position - m.probes[0].position));
  const double tol = 1e-9 * std::max(extent, 1.0);
  for (size_t a = 0; a < m.probes.size(); ++a)
    for (size_t b = a + 1; b < m.probes.size(); ++b)
      if (length(m.probes[a].position - m.probes[b].position) <= tol)
        throw Error(file + ": probes " + m.probes[a].id + " and " + m.probes[b].id +
                    " are at the same position");

  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "units" && it.key() != "projection" && it.key() != "probes" &&
        it.key() != "world_from_camera")
      m.extra[it.key()] = it.value();
  return m;
}

Manifest load_manifest(const fs::path& path, ManifestKind kind) {
  if (!fs::exists(path)) throw Error(path.string() + ": file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_manifest(ss.str(), path, kind);
}

json manifest_to_json(const Manifest& m, const fs::path& relative_to) {
  json j;
  j["units"] = m.units;
  j["projection"] = projection_name(m.projection);
  for (auto it = m.extra.begin(); m.extra.is_object() && it != m.extra.end(); ++it) j[it.key()] = it.value();
  j["probes"] = json::array();
  for (const auto& p : m.probes) {
    json pj;
    pj["id"] = p.id;
    pj["position"] = {p.position.x, p.position.y, p.position.z};
    if (!p.image.empty()) pj["image"] = fs::proximate(p.image, relative_to).generic_string();
    if (!p.world_from_camera.is_identity()) {
      const auto& r = p.world_from_camera.m;
      pj["world_from_camera"] = {{r[0], r[1], r[2]}, {r[3], r[4], r[5]}, {r[6], r[7], r[8]}};
    }
    j["probes"].push_back(pj);
  }
  return j;
}

void save_manifest(const Manifest& m, const fs::path& path) {
  fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  write_text_atomically(path, manifest_to_json(m, fs::absolute(dir)).dump(1) + "\n");
}

}  // namespace pf
