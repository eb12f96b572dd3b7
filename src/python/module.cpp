// probefield._core: the pybind11 binding of probefield_lib. The pure-Python package
// (python/probefield/__init__.py) re-exports it. Every pf::Error becomes probefield.Error with the
// one-line message the CLI prints after "error: ".
#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "core/error.h"
#include "core/progress.h"
#include "core/sphere_map.h"
#include "direct/direct_builder.h"
#include "field/field_builder.h"
#include "eval/evaluate.h"
#include "eval/probe_prediction.h"
#include "field/field_factory.h"
#include "field/nonuniform_field.h"
#include "io/manifest.h"
#include "io/pfield.h"
#include "segment/fill.h"
#include "python/parallel_li.h"

namespace py = pybind11;

namespace pf::python {
namespace {
namespace fs = std::filesystem;

// numpy (N, 3) float64 rows are read as Vec3 and (N, 3) float32 rows written as Rgb without copies.
static_assert(std::is_standard_layout_v<Vec3> && sizeof(Vec3) == 3 * sizeof(double));
static_assert(std::is_standard_layout_v<Rgb> && sizeof(Rgb) == 3 * sizeof(float));

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// One opened source: the field and what it was opened from. Fields are immutable after
// construction, so one Field may be queried from several Python threads at once.
struct Field {
  std::shared_ptr<const Capture> capture;
  std::shared_ptr<const IlluminationField> field;
  std::string source, kind, units;
};

Field load(const fs::path& path, const std::string& field, const std::string& probe) {
  FieldRequest req{field.empty() ? default_field_for(path) : field, probe};
  OpenedField of;
  {
    py::gil_scoped_release release;  // decoding the probes is parallel C++ work
    of = open_field(path, req);
  }
  Field f;
  f.capture = of.capture;
  f.field = std::shared_ptr<const IlluminationField>(std::move(of.field));
  f.source = path.string();
  f.kind = req.field;
  f.units = of.units;
  return f;
}

// Checks the shape (..., 3) and returns the number of rows.
size_t rows_of(const DoubleArray& a, const char* what) {
  if (a.ndim() < 1 || a.shape(a.ndim() - 1) != 3)
    throw Error(std::string("Li: ") + what + " must have shape (..., 3), got ndim " + std::to_string(a.ndim()) +
                (a.ndim() >= 1 ? " with last axis " + std::to_string(a.shape(a.ndim() - 1)) : std::string()));
  return static_cast<size_t>(a.size() / 3);
}

// The first row (in index order, whatever the threads) whose point is not finite or whose direction
// is not a unit vector; the fields assume unit directions and a silent wrong answer is worse than an
// error.
void validate_rays(const Vec3* x, size_t nx, const Vec3* w, size_t n) {
  const size_t chunks = (n + kLiChunk - 1) / kLiChunk;
  std::vector<size_t> bad(chunks, SIZE_MAX);
  tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
    const size_t b = c * kLiChunk, e = std::min(n, b + kLiChunk);
    for (size_t i = b; i < e; ++i) {
      const double l2 = length_squared(w[i]);
      const bool point_ok = nx == 1 || is_finite(x[i]);
      if (!(std::abs(l2 - 1.0) <= 1e-5) || !point_ok) {
        bad[c] = i;
        return;
      }
    }
  });
  if (nx == 1 && !is_finite(x[0])) throw Error("Li: the point is not finite");
  for (size_t i : bad) {
    if (i == SIZE_MAX) continue;
    if (nx != 1 && !is_finite(x[i])) throw Error("Li: point " + std::to_string(i) + " is not finite");
    throw Error("Li: direction " + std::to_string(i) + " is not a unit vector (length " +
                std::to_string(std::sqrt(length_squared(w[i]))) + ")");
  }
}

py::array_t<float> field_li(const Field& f, const DoubleArray& points, const DoubleArray& directions,
                            std::optional<py::array> out_arg) {
  const size_t n = rows_of(directions, "directions");
  const size_t nx = rows_of(points, "points");
  if (nx != n && nx != 1)
    throw Error("Li: " + std::to_string(nx) + " points for " + std::to_string(n) +
                " directions (give one point per direction, or a single point)");
  std::vector<py::ssize_t> shape(directions.shape(), directions.shape() + directions.ndim());
  py::array_t<float> out;
  if (out_arg) {
    // numpy's out= convention: a writable C-contiguous float32 array of the directions' shape.
    // Taken as a plain array (no conversion): a converted copy would silently not be the caller's.
    const py::array& a = *out_arg;
    const bool ok = a.dtype().is(py::dtype::of<float>()) && a.ndim() == py::ssize_t(shape.size()) &&
                    std::equal(shape.begin(), shape.end(), a.shape()) && (a.flags() & py::array::c_style) &&
                    a.writeable();
    if (!ok) throw Error("Li: out must be a writable C-contiguous float32 array shaped like directions");
    out = py::reinterpret_borrow<py::array_t<float>>(a);
  } else {
    out = py::array_t<float>(shape);
  }
  const Vec3* x = reinterpret_cast<const Vec3*>(points.data());
  const Vec3* w = reinterpret_cast<const Vec3*>(directions.data());
  Rgb* o = reinterpret_cast<Rgb*>(out.mutable_data());
  {
    py::gil_scoped_release release;
    validate_rays(x, nx, w, n);
    parallel_li(*f.field, x, nx == 1 ? 0 : 1, w, o, n);
  }
  return out;
}

py::array_t<float> image_to_numpy(const Image& img) {
  py::array_t<float> out({py::ssize_t(img.height), py::ssize_t(img.width), py::ssize_t(3)});
  std::memcpy(out.mutable_data(), img.pixels.data(), img.pixels.size() * sizeof(Rgb));
  return out;
}

Vec3 to_vec3(const std::vector<double>& v, const char* what) {
  if (v.size() != 3) throw Error(std::string(what) + ": expected 3 numbers, got " + std::to_string(v.size()));
  Vec3 p(v[0], v[1], v[2]);
  if (!is_finite(p)) throw Error(std::string(what) + ": not finite");
  return p;
}

// The output map: the capture's projection; size = the probes' unless given.
SphereMap output_map(const Field& f, std::optional<std::pair<int, int>> size) {
  Projection proj = f.capture ? f.capture->map.projection() : Projection::Equirect;
  int w = 256, h = 128;
  if (f.capture) w = f.capture->width(), h = f.capture->height();
  if (size) {
    if (size->first <= 0 || size->second <= 0 || size->first > 65536 || size->second > 65536)
      throw Error("probe: size must be (width, height) with positive values up to 65536");
    w = size->first, h = size->second;
  }
  return SphereMap(proj, w, h);
}

py::array_t<float> field_probe(const Field& f, const std::vector<double>& at,
                               std::optional<std::pair<int, int>> size, int spp, uint64_t seed) {
  Vec3 p = to_vec3(at, "probe: at");
  if (spp < 0) throw Error("probe: spp must be positive (0: the field's default)");
  SphereMap map = output_map(f, size);
  PredictOptions opts;
  opts.spp = spp;
  opts.seed = seed;
  Image img;
  {
    py::gil_scoped_release release;
    img = predict_probe(*f.field, p, map, Mat3::identity(), opts);
  }
  return image_to_numpy(img);
}

py::object field_eval(const Field& f, const fs::path& heldout, int spp) {
  if (spp < 0) throw Error("eval: spp must be positive (0: the field's default)");
  std::string json;
  {
    py::gil_scoped_release release;
    Manifest held = load_manifest(heldout, ManifestKind::Capture);
    PredictOptions opts;
    opts.spp = spp;
    json = eval_json(evaluate_field(*f.field, held, opts));
  }
  // Parsed from the very document `eval --json` prints, so the numbers are the CLI's.
  return py::module_::import("json").attr("loads")(json);
}

py::array_t<double> pixel_directions(int width, int height, const std::string& projection) {
  auto proj = parse_projection(projection);
  if (!proj) throw Error("pixel_directions: unknown projection \"" + projection + "\" (expected equirect or angular)");
  if (width <= 0 || height <= 0) throw Error("pixel_directions: width and height must be positive");
  SphereMap map(*proj, width, height);
  py::array_t<double> out({py::ssize_t(height), py::ssize_t(width), py::ssize_t(3)});
  double* d = out.mutable_data();
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c, d += 3) {
      auto w = map.direction(c + 0.5, r + 0.5);
      Vec3 v = w ? *w : Vec3(NAN, NAN, NAN);
      d[0] = v.x, d[1] = v.y, d[2] = v.z;
    }
  return out;
}

// `probefield lights --json`'s "lights" array, built the same way (stable sort by luminance power)
// and parsed by Python's json, so the floats are the CLI's digits.
py::object lights_of(const fs::path& path) {
  std::string text;
  {
    py::gil_scoped_release release;
    PfieldReader rd(path);
    PfieldMeta meta = read_pfield_meta(rd);
    DirectLight d = read_pfield_direct(rd, meta.probes);
    text = lights_document(d, meta.units)["lights"].dump();
  }
  return py::module_::import("json").attr("loads")(text);
}

// `probefield build` (the same library call, pf::build_field), then opens the result.
Field build(const fs::path& manifest, const fs::path& output, std::optional<double> threshold,
            double point_radius, double decimation_tolerance, bool point_samples, bool no_indirect, bool progress) {
  if (output.extension() != ".pfield") throw Error("build: the output must end in .pfield: " + output.string());
  if (threshold && !(*threshold > 0)) throw Error("build: threshold must be positive");
  if (!(point_radius > 0)) throw Error("build: point_radius must be positive");
  if (!(decimation_tolerance >= 0)) throw Error("build: decimation_tolerance must be non-negative");
  {
    py::gil_scoped_release release;
    Capture cap = load_capture(manifest);
    FieldBuildOptions opt;
    if (threshold) opt.direct.split.threshold = *threshold;
    opt.direct.structure.radius_pixels = point_radius;
    opt.direct.structure.decimation_tolerance = decimation_tolerance;
    if (point_samples) opt.direct.sample_projection = 0;
    opt.indirect = !no_indirect;
    opt.direct.progress = progress;
    FieldBuildResult b = build_field(cap, output, opt);
    if (!b.direct.split.has_direct || b.direct.direct.empty())
      spdlog::warn("{}: no direct light found: wrote the indirect part only", manifest.string());
  }
  return load(output, "nonuniform", "");
}

py::list capture_probes(const Field& f) {
  py::list out;
  if (!f.capture) return out;
  for (const auto& p : f.capture->probes) {
    py::dict d;
    d["id"] = p.id;
    d["position"] = std::vector<double>{p.position.x, p.position.y, p.position.z};
    out.append(d);
  }
  return out;
}

}  // namespace
}  // namespace pf::python

PYBIND11_MODULE(_core, m) {
  using namespace pf::python;
  m.doc() = "probefield: non-uniform illumination fields from HDR light probe sequences";
  // Logs go to standard error as in the CLI; warnings and errors only unless asked.
  if (!spdlog::get("probefield")) {
    auto logger = spdlog::stderr_color_mt("probefield");
    spdlog::set_default_logger(logger);
    spdlog::set_pattern("%^%l%$: %v");
    spdlog::set_level(spdlog::level::warn);
  }
  pf::Progress::set_global_enabled(false);

  static py::exception<pf::Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const pf::Error& e) {
      error(e.what());
    }
  });

  py::class_<Field>(m, "Field", "An illumination field opened from a capture manifest or a .pfield.")
      .def_property_readonly("name", [](const Field& f) { return f.field->name(); })
      .def_property_readonly("kind", [](const Field& f) { return f.kind; }, "single | nearest | uniform | nonuniform")
      .def_property_readonly("source", [](const Field& f) { return f.source; })
      .def_property_readonly("units", [](const Field& f) { return f.units; })
      .def_property_readonly("default_spp", [](const Field& f) { return f.field->default_probe_spp(); })
      .def_property_readonly("probe_size", [](const Field& f) -> std::optional<std::pair<int, int>> {
        if (!f.capture) return std::nullopt;
        return std::make_pair(f.capture->width(), f.capture->height());
      }, "(width, height) of the capture's probes, None without a capture")
      .def_property_readonly("probes", &capture_probes, "the capture's probes as dicts {id, position}")
      .def("Li", &field_li, py::arg("points"), py::arg("directions"), py::arg("out") = py::none(),
           "Radiance (float32, shape of directions) arriving at each point from each unit direction "
           "(pointing towards the light). points: (..., 3) like directions, or one (3,) point for all; "
           "out: an optional float32 array to fill (reused buffers avoid page faults on large batches). "
           "Runs in parallel without the GIL.")
      .def("probe", &field_probe, py::arg("at"), py::arg("size") = py::none(), py::arg("spp") = 0,
           py::arg("seed") = 0,
           "The probe image (H, W, 3) float32 the field predicts at `at`, as `probefield probe` writes it.")
      .def("eval", &field_eval, py::arg("heldout"), py::arg("spp") = 0,
           "Scores held-out probes; returns the `probefield eval --json` document as a dict.")
      .def("lights", [](const Field& f) {
        if (!pf::is_pfield_path(f.source))
          throw pf::Error("lights: " + f.source + " is not a .pfield (build one with probefield.build)");
        return lights_of(f.source);
      }, "The direct light clusters as `probefield lights --json` lists them (a .pfield only).")
      .def("__repr__", [](const Field& f) {
        return "<probefield.Field " + f.kind + " from " + f.source + ">";
      });

  m.def("load", &load, py::arg("path"), py::arg("field") = "", py::arg("probe") = "",
        "Opens a capture manifest (.json) or a .pfield as a field: single | nearest | uniform | nonuniform "
        "(default: nonuniform for a .pfield, uniform for a manifest); probe: the probe id for single.");
  m.def("build", &build, py::arg("manifest"), py::arg("output"), py::arg("threshold") = py::none(),
        py::arg("point_radius") = 0.5, py::arg("decimation_tolerance") = 0.02, py::arg("point_samples") = false,
        py::arg("no_indirect") = false, py::arg("progress") = false,
        "Builds a non-uniform field from a capture manifest into `output` (.pfield), as `probefield build` "
        "(threshold: --direct-threshold; point_radius, decimation_tolerance, point_samples, no_indirect: as "
        "the CLI's options), and opens it.");
  m.def("lights", &lights_of, py::arg("path"),
        "The direct light clusters of a .pfield, as `probefield lights --json`: a list of dicts {position, plane, "
        "normal (oriented planes), extent, hull_area, power, rays, points}.");
  m.def("pixel_directions", &pixel_directions, py::arg("width"), py::arg("height"),
        py::arg("projection") = "equirect",
        "World directions (H, W, 3) of the pixel centres of a probe image (NaN outside an angular disc).");
  m.def("_set_log_level", [](const std::string& level) { spdlog::set_level(spdlog::level::from_str(level)); });
}
