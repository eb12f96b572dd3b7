#include "testing/bad_inputs.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>

#include <nlohmann/json.hpp>

#include "core/image.h"
#include "io/image_io.h"
#include "testing/testing.h"

namespace pf::testing {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::vector<char> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<char>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void write_bytes(const fs::path& p, const std::vector<char>& v) {
  std::ofstream(p, std::ios::binary).write(v.data(), static_cast<std::streamsize>(v.size()));
}
json read_json(const fs::path& p) { return json::parse(std::ifstream(p)); }
void write_json(const fs::path& p, const json& j) { std::ofstream(p) << j.dump(1); }

// A sky with a small bright lamp overhead, so that `build` finds direct light in it.
Rgb lamp_sky(const Vec3& p, const Vec3& w) {
  float lamp = w.z > 0.97 ? 400.f : 0.f;
  return Rgb(static_cast<float>(1 + w.z + 0.001 * p.x) + lamp, 0.5f + lamp, static_cast<float>(0.2 + 0.1 * w.x) + lamp);
}

// Builds the case list: each add() copies the good capture into root/name, lets `damage` change it,
// and records the runs (info and a one-probe prediction) that must refuse it.
class CaptureCases {
 public:
  explicit CaptureCases(const fs::path& root) : root_(root), good_(root / "_good") {
    write_small_capture(good_);
  }
  fs::path dir(const std::string& name) const { return root_ / name; }
  void add(const std::string& name, const std::string& needle, const std::string& named,
           const std::function<void(const fs::path& dir)>& damage) {
    fs::path d = root_ / name;
    fs::copy(good_, d, fs::copy_options::recursive);
    damage(d);
    BadInputCase c;
    c.name = name;
    c.needle = needle;
    c.named = named;
    fs::path out = d / "out.exr";
    c.runs = {{"info", (d / "manifest.json").string()},
              {"probe", (d / "manifest.json").string(), "--field", "uniform", "--at", "50,50,0", "-o", out.string()}};
    c.outputs = {out};
    cases_.push_back(std::move(c));
  }
  void add_runs(BadInputCase c) { cases_.push_back(std::move(c)); }
  const fs::path& good() const { return good_; }
  std::vector<BadInputCase> take() { return std::move(cases_); }

 private:
  fs::path root_, good_;
  std::vector<BadInputCase> cases_;
};

void edit_manifest(const fs::path& d, const std::function<void(json&)>& f) {
  json j = read_json(d / "manifest.json");
  f(j);
  write_json(d / "manifest.json", j);
}

void add_image_cases(CaptureCases& cs) {
  cs.add("truncated_exr", "p001.exr", "p001.exr", [](const fs::path& d) {
    fs::resize_file(d / "probes/p001.exr", fs::file_size(d / "probes/p001.exr") / 2);
  });
  cs.add("truncated_exr_header", "p001.exr", "p001.exr", [](const fs::path& d) { fs::resize_file(d / "probes/p001.exr", 40); });
  cs.add("empty_exr", "p000.exr", "p000.exr", [](const fs::path& d) { fs::resize_file(d / "probes/p000.exr", 0); });
  cs.add("garbage_exr", "p002.exr", "p002.exr", [](const fs::path& d) {
    std::ofstream(d / "probes/p002.exr", std::ios::binary) << std::string(4096, '\x5a') << "garbage";
  });
  cs.add("exr_header_flipped", "p003.exr", "p003.exr", [](const fs::path& d) {
    auto v = read_bytes(d / "probes/p003.exr");
    for (size_t k = 8; k < 200 && k < v.size(); k += 9) v[k] ^= 0x5a;
    write_bytes(d / "probes/p003.exr", v);
  });
  auto set_pixel = [](const fs::path& img_path, int x, int y, int ch, float v) {
    Image img = read_image(img_path);
    img.at(x, y)[ch] = v;
    write_exr(img_path, img);
  };
  cs.add("nan_pixels", "NaN or Inf", "p000.exr", [&](const fs::path& d) {
    set_pixel(d / "probes/p000.exr", 3, 3, 1, std::numeric_limits<float>::quiet_NaN());
  });
  cs.add("inf_pixels", "NaN or Inf", "p003.exr", [&](const fs::path& d) {
    set_pixel(d / "probes/p003.exr", 5, 2, 0, std::numeric_limits<float>::infinity());
  });
  cs.add("probe_of_another_size", "differs from", "p002.exr", [](const fs::path& d) {
    write_exr(d / "probes/p002.exr", analytic_probe({0, 100, 0}, 64, 32, lamp_sky));
  });
  cs.add("equirect_not_2_to_1", "twice as wide", "p000.exr", [](const fs::path& d) {
    for (int i = 0; i < 4; ++i)
      write_exr(d / ("probes/p00" + std::to_string(i) + ".exr"), analytic_probe({0, 0, 0}, 32, 32, lamp_sky));
  });
  cs.add("missing_image", "image not found", "p001.exr", [](const fs::path& d) { fs::remove(d / "probes/p001.exr"); });
  cs.add("image_is_a_folder", "p001.exr", "p001.exr", [](const fs::path& d) {
    fs::remove(d / "probes/p001.exr");
    fs::create_directory(d / "probes/p001.exr");
  });
  // libpng (inside OpenImageIO) used to print its own stderr line for this one: io/image_sniff
  // now refuses content that contradicts the name before OpenImageIO opens it.
  cs.add("png_junk_named_exr", "content is PNG", "p002.exr", [](const fs::path& d) {
    std::ofstream(d / "probes/p002.exr", std::ios::binary) << "\x89PNG\r\n\x1a\n not really";
  });
}

void add_manifest_cases(CaptureCases& cs) {
  cs.add("duplicate_ids", "duplicate id", "manifest.json",
         [](const fs::path& d) { edit_manifest(d, [](json& j) { j["probes"][2]["id"] = "p000"; }); });
  cs.add("two_probes_at_one_position", "same position", "manifest.json", [](const fs::path& d) {
    edit_manifest(d, [](json& j) { j["probes"][3]["position"] = j["probes"][0]["position"]; });
  });
  cs.add("nan_position", "position is not finite", "manifest.json", [](const fs::path& d) {
    std::string text = read_json(d / "manifest.json").dump(1);
    text.replace(text.find("100.0"), 5, "NaN");  // as Python's json.dump writes it
    std::ofstream(d / "manifest.json") << text;
  });
  cs.add("huge_position", "not finite", "manifest.json", [](const fs::path& d) {
    std::string text = read_json(d / "manifest.json").dump(1);
    text.replace(text.find("100.0"), 5, "1e400");
    std::ofstream(d / "manifest.json") << text;
  });
  cs.add("malformed_json", "malformed JSON", "manifest.json",
         [](const fs::path& d) { std::ofstream(d / "manifest.json") << "{\"units\": \"mm\", \"probes\": ["; });
  cs.add("empty_manifest", "malformed JSON", "manifest.json", [](const fs::path& d) { std::ofstream(d / "manifest.json"); });
  cs.add("manifest_not_an_object", "top level must be an object", "manifest.json",
         [](const fs::path& d) { std::ofstream(d / "manifest.json") << "[1, 2, 3]"; });
  cs.add("no_probes", "no probes", "manifest.json",
         [](const fs::path& d) { edit_manifest(d, [](json& j) { j["probes"] = json::array(); }); });
  cs.add("probes_not_an_array", "\"probes\" must be an array", "manifest.json",
         [](const fs::path& d) { edit_manifest(d, [](json& j) { j["probes"] = "p000"; }); });
  cs.add("position_of_two_numbers", "\"position\" must be [x, y, z]", "manifest.json",
         [](const fs::path& d) { edit_manifest(d, [](json& j) { j["probes"][1]["position"] = {1, 2}; }); });
  cs.add("unknown_units", "unknown units", "manifest.json",
         [](const fs::path& d) { edit_manifest(d, [](json& j) { j["units"] = "furlong"; }); });
  cs.add("unknown_projection", "unknown projection", "manifest.json",
         [](const fs::path& d) { edit_manifest(d, [](json& j) { j["projection"] = "cubemap"; }); });
  cs.add("world_from_camera_not_a_rotation", "not a rotation", "manifest.json", [](const fs::path& d) {
    edit_manifest(d, [](json& j) { j["probes"][1]["world_from_camera"] = {{1, 0, 0}, {0, 1, 0}, {0, 0.5, 1}}; });
  });
  cs.add("world_from_camera_a_mirror", "determinant -1", "manifest.json", [](const fs::path& d) {
    edit_manifest(d, [](json& j) { j["world_from_camera"] = {{1, 0, 0}, {0, 1, 0}, {0, 0, -1}}; });
  });
  cs.add("manifest_missing", "file not found", "manifest.json", [](const fs::path& d) { fs::remove(d / "manifest.json"); });
}

// Cases that need other commands than info/probe: --max-pixels, positions files, held-out lists,
// responses, boards and scenes. Each reads the good capture where it needs one.
void add_other_cases(CaptureCases& cs) {
  const fs::path good = cs.good() / "manifest.json";
  auto one = [&](const std::string& name, std::vector<std::string> args, const std::string& needle,
                 const std::string& named, fs::path output) {
    BadInputCase c{name, {std::move(args)}, needle, named, {}, false};
    if (!output.empty()) c.outputs.push_back(output);
    cs.add_runs(std::move(c));
  };
  {
    fs::path d = cs.dir("over_max_pixels");
    fs::copy(cs.good(), d, fs::copy_options::recursive);
    one("over_max_pixels", {"--max-pixels", "100", "probe", (d / "manifest.json").string(), "--field", "uniform", "--at",
                            "0,0,0", "-o", (d / "out.exr").string()},
        "--max-pixels", "p000.exr", d / "out.exr");
  }
  {
    fs::path d = cs.dir("positions_bad_entry");
    fs::create_directories(d);
    write_json(d / "positions.json", {{"units", "mm"}, {"probes", {{{"id", "a"}, {"position", {1, true, 0}}}}}});
    one("positions_bad_entry", {"probe", good.string(), "--field", "nearest", "--positions", (d / "positions.json").string(),
                                "--out-dir", (d / "out").string()},
        "not a number", "positions.json", d / "out");
  }
  {
    fs::path d = cs.dir("heldout_missing_image");
    fs::create_directories(d);
    write_json(d / "heldout.json",
               {{"units", "mm"}, {"probes", {{{"id", "h"}, {"position", {5, 5, 0}}, {"image", "gone.exr"}}}}});
    one("heldout_missing_image", {"eval", good.string(), "--field", "uniform", "--heldout", (d / "heldout.json").string()},
        "image not found", "gone.exr", {});
  }
  {
    fs::path d = cs.dir("board_garbage");
    fs::create_directories(d);
    std::ofstream(d / "board.exr", std::ios::binary) << std::string(300, '\x76');
    one("board_garbage", {"plan", (d / "board.exr").string(), "--count", "4", "--stage", "0,100,0,100", "-o",
                          (d / "positions.json").string()},
        "board.exr", "board.exr", d / "positions.json");
  }
}

// A bracketed capture (two probes, three 8-bit PNG exposures each) and responses damaged one way.
void add_response_cases(CaptureCases& cs) {
  fs::path base = cs.dir("_brackets");
  fs::create_directories(base);
  json m = {{"units", "mm"}, {"probes", json::array()}};
  for (int p = 0; p < 2; ++p) {
    json brackets = json::array();
    Image radiance = analytic_probe({100.0 * p, 0, 0}, 32, 16, lamp_sky);
    for (int e = 0; e < 3; ++e) {
      std::string name = "b" + std::to_string(p) + std::to_string(e) + ".png";
      write_png(base / name, radiance, 2.0 * e - 4);
      brackets.push_back({{"image", name}, {"exposure", std::exp2(2.0 * e - 4)}});
    }
    m["probes"].push_back({{"id", "p" + std::to_string(p)}, {"position", {100.0 * p, 0, 0}}, {"brackets", brackets}});
  }
  write_json(base / "manifest.json", m);
  json good_curve = {{"type", "camera-response"}, {"bits", 8}, {"knots", {0, 128, 255}},
                     {"log_exposure", {{"r", {-5, 0, 1}}, {"g", {-5, 0, 1}}, {"b", {-5, 0, 1}}}}};
  auto add = [&](const std::string& name, const std::string& needle, const std::function<void(const fs::path&)>& write,
                 const std::string& named = "response.json") {
    fs::path d = cs.dir(name);
    fs::create_directories(d);
    write(d / "response.json");
    BadInputCase c{name, {{"merge", (base / "manifest.json").string(), "--response", (d / "response.json").string(), "-o",
                           (d / "out").string()}},
                   needle, named, {d / "out"}, false};
    cs.add_runs(std::move(c));
  };
  // Damaged PNG brackets: refused by the chunk check (io/image_sniff) in one line, before libpng
  // could print its own.
  auto add_bracket = [&](const std::string& name, const std::function<void(const fs::path&)>& damage) {
    fs::path d = cs.dir(name);
    fs::copy(base, d, fs::copy_options::recursive);
    damage(d / "b01.png");
    cs.add_runs(BadInputCase{name, {{"merge", (d / "manifest.json").string(), "-o", (d / "out").string()}},
                             "damaged PNG", "b01.png", {d / "out"}, false});
  };
  add_bracket("bracket_png_truncated", [](const fs::path& p) { fs::resize_file(p, fs::file_size(p) / 2); });
  add_bracket("bracket_png_byte_flipped", [](const fs::path& p) {
    auto v = read_bytes(p);
    v[v.size() / 2] ^= 0x10;
    write_bytes(p, v);
  });
  add("response_missing", "not found", [](const fs::path&) {});
  add("response_malformed_json", "malformed JSON", [](const fs::path& p) { std::ofstream(p) << "{\"type\": "; });
  add("response_wrong_type", "camera-response", [](const fs::path& p) { write_json(p, {{"type", "lens"}}); });
  add("response_type_not_a_string", "camera-response", [](const fs::path& p) { write_json(p, {{"type", 5}}); });
  add("response_smoothness_not_a_number", "smoothness", [&](const fs::path& p) {
    json j = good_curve;
    j["smoothness"] = "high";
    write_json(p, j);
  });
  add("response_12_bits", "8 or 16", [&](const fs::path& p) {
    json j = good_curve;
    j["bits"] = 12;
    write_json(p, j);
  });
  add("response_knots_not_increasing", "knots must increase", [&](const fs::path& p) {
    json j = good_curve;
    j["knots"] = {0, 200, 128, 255};
    j["log_exposure"] = {{"r", {-5, 0, 0, 1}}, {"g", {-5, 0, 0, 1}}, {"b", {-5, 0, 0, 1}}};
    write_json(p, j);
  });
  add("response_values_per_knot", "one value per knot", [&](const fs::path& p) {
    json j = good_curve;
    j["log_exposure"]["g"] = {0, 1};
    write_json(p, j);
  });
  // A valid 16-bit curve for 8-bit brackets: refused naming the first bracket.
  add("response_16_bit_for_8_bit_brackets", "8-bit brackets but the response is for 16-bit", [&](const fs::path& p) {
    json j = good_curve;
    j["bits"] = 16;
    j["knots"] = {0, 32768, 65535};
    write_json(p, j);
  }, "b00.png");
}

// glTF scenes for `render`: each is refused before anything is traced.
void add_gltf_cases(CaptureCases& cs) {
  const fs::path good = cs.good() / "manifest.json";
  // One triangle: 3 float3 positions (36 bytes) and 3 u16 indices, as a base64 data URI.
  const std::string tri_b64 =
      "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAIA";
  auto scene = [&](const std::function<void(json&)>& damage) {
    json j = {{"asset", {{"version", "2.0"}}},
              {"scene", 0},
              {"scenes", {{{"nodes", {0, 1}}}}},
              {"nodes", {{{"mesh", 0}}, {{"camera", 0}, {"translation", {0, 0, 3}}}}},
              {"cameras", {{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.01}}}}}},
              {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}}}}}},
              {"buffers", {{{"byteLength", 42}, {"uri", "data:application/octet-stream;base64," + tri_b64}}}},
              {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}}, {{"buffer", 0}, {"byteOffset", 36}, {"byteLength", 6}}}},
              {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}},
                             {{"bufferView", 1}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}}}};
    damage(j);
    return j;
  };
  auto add = [&](const std::string& name, const std::string& needle, const std::function<void(const fs::path&)>& write) {
    fs::path d = cs.dir(name);
    fs::create_directories(d);
    write(d / "scene.gltf");
    BadInputCase c{name, {{"render", (d / "scene.gltf").string(), "--light", good.string(), "--spp", "1", "--size", "16x8",
                           "-o", (d / "out.exr").string()}},
                   needle, "scene.gltf", {d / "out.exr", d / "out.png"}, false};
    cs.add_runs(std::move(c));
  };
  add("gltf_malformed_json", "scene.gltf", [](const fs::path& p) { std::ofstream(p) << "{\"asset\": {\"version\": "; });
  add("gltf_accessor_past_buffer", "runs past", [&](const fs::path& p) {
    write_json(p, scene([](json& j) { j["accessors"][0]["count"] = 300; }));
  });
  add("gltf_index_out_of_range", "out of range", [&](const fs::path& p) {
    write_json(p, scene([](json& j) {
      j["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAkA";
    }));
  });
  add("gltf_accessor_view_missing", "no buffer view", [&](const fs::path& p) {
    write_json(p, scene([](json& j) { j["accessors"][0]["bufferView"] = 5; }));
  });
  add("gltf_view_buffer_missing", "missing buffer", [&](const fs::path& p) {
    write_json(p, scene([](json& j) { j["bufferViews"][0]["buffer"] = 3; }));
  });
  add("gltf_accessor_count_overflows", "runs past", [&](const fs::path& p) {
    write_json(p, scene([](json& j) { j["accessors"][0]["count"] = 1537228672809129302ull; }));
  });
  add("gltf_index_beyond_int", "out of range", [&](const fs::path& p) {
    // u32 indices 0, 1, 0xFFFFFFFF
    write_json(p, scene([](json& j) {
      j["buffers"][0]["byteLength"] = 48;
      j["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAEAAAD/////";
      j["bufferViews"][1]["byteLength"] = 12;
      j["accessors"][1]["componentType"] = 5125;
    }));
  });
  add("gltf_missing_mesh", "missing mesh", [&](const fs::path& p) {
    write_json(p, scene([](json& j) { j["nodes"][0]["mesh"] = 7; }));
  });
  add("gltf_node_cycle", "cycle", [&](const fs::path& p) {
    write_json(p, scene([](json& j) { j["nodes"][0]["children"] = {0}; }));
  });
  add("gltf_missing_buffer_file", "scene.gltf", [&](const fs::path& p) {
    write_json(p, scene([](json& j) { j["buffers"][0]["uri"] = "gone.bin"; }));
  });
}

}  // namespace

fs::path write_small_capture(const fs::path& dir) {
  return write_analytic_capture(dir, {{0, 0, 0}, {100, 0, 0}, {0, 100, 0}, {100, 100, 0}}, 32, 16, lamp_sky);
}

std::vector<BadInputCase> write_bad_capture_cases(const fs::path& root) {
  CaptureCases cs(root);
  add_image_cases(cs);
  add_manifest_cases(cs);
  add_other_cases(cs);
  add_response_cases(cs);
  add_gltf_cases(cs);
  return cs.take();
}

namespace {

// The .pfield container's layout (io/pfield.h): a 20-byte header, then per chunk a 12-byte header
// (fourcc, u64 length) and its payload, then a 4-byte CRC-32.
struct ChunkSpan {
  std::string id;
  size_t header = 0, payload = 0, length = 0;
};

std::vector<ChunkSpan> chunk_spans(const std::vector<char>& v) {
  std::vector<ChunkSpan> out;
  size_t pos = 20;
  while (pos + 12 <= v.size() - 4) {
    ChunkSpan c;
    c.id.assign(v.data() + pos, 4);
    c.header = pos;
    c.payload = pos + 12;
    std::memcpy(&c.length, v.data() + pos + 4, 8);
    out.push_back(c);
    pos = c.payload + c.length;
  }
  return out;
}

uint32_t crc32_ieee(const char* p, size_t n) {
  uint32_t crc = ~0u;
  for (size_t i = 0; i < n; ++i) {
    crc ^= static_cast<uint8_t>(p[i]);
    for (int k = 0; k < 8; ++k) crc = (crc & 1) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return ~crc;
}

void repair_checksum(std::vector<char>& v) {
  uint32_t crc = crc32_ieee(v.data(), v.size() - 4);
  std::memcpy(v.data() + v.size() - 4, &crc, 4);
}

}  // namespace

std::vector<BadInputCase> write_bad_pfield_cases(const fs::path& good_pfield, const fs::path& root) {
  const std::vector<char> good = read_bytes(good_pfield);
  std::vector<BadInputCase> cases;
  auto add = [&](const std::string& name, std::vector<char> bytes, bool may_succeed) {
    fs::path d = root / name;
    fs::create_directories(d);
    write_bytes(d / "field.pfield", bytes);
    BadInputCase c;
    c.name = name;
    c.needle = name;  // the path, which holds the case folder
    c.named = "field.pfield";
    c.runs = {{"probe", (d / "field.pfield").string(), "--at", "50,50,0", "--size", "16x8", "-o", (d / "out.exr").string()}};
    c.outputs = {d / "out.exr"};
    c.may_succeed = may_succeed;
    cases.push_back(std::move(c));
  };
  auto truncated = [&](const std::string& name, size_t n) {
    add("pfield_truncated_" + name + "_" + std::to_string(n), std::vector<char>(good.begin(), good.begin() + n), false);
  };
  auto flipped = [&](const std::string& name, size_t k, bool repair) {
    auto v = good;
    v[k] ^= 0x5a;
    if (repair) repair_checksum(v);
    add(std::string("pfield_") + (repair ? "payload_" : "flipped_") + name + "_" + std::to_string(k), v, repair);
  };
  for (size_t n : {size_t(0), size_t(3), size_t(19), size_t(20), good.size() - 4, good.size() - 1}) truncated("file", n);
  flipped("magic", 0, false);
  flipped("version", 4, false);
  flipped("chunk_count", 8, false);
  flipped("payload_size", 12, false);
  flipped("checksum", good.size() - 2, false);
  for (const auto& c : chunk_spans(good)) {
    for (size_t n : {c.header, c.header + 4, c.payload, c.payload + c.length / 2, c.payload + c.length - 1})
      truncated(c.id, n);
    flipped(c.id + "_id", c.header, false);
    flipped(c.id + "_length_low", c.header + 4, false);
    flipped(c.id + "_length_high", c.header + 11, false);
    flipped(c.id + "_byte", c.payload + c.length / 3, false);
    // Counts, sizes and values inside the payload, with a valid checksum: read or refused, cleanly.
    for (int i = 0; i < 8; ++i) flipped(c.id, c.payload + (c.length * (2 * i + 1)) / 16, true);
    for (size_t off : {size_t(96), size_t(104), size_t(8), size_t(40)}) {
      if (off + 8 > c.length) continue;
      auto v = good;
      std::memset(v.data() + c.payload + off, 0x7f, 8);
      repair_checksum(v);
      add("pfield_payload_huge_" + c.id + "_" + std::to_string(off), v, true);
    }
  }
  return cases;
}

}  // namespace pf::testing
