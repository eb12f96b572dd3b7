#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include "cli/command.h"
#include "core/allocator.h"
#include "core/error.h"
#include "core/progress.h"
#include "io/atomic_file.h"
#include "io/image_io.h"

namespace pf::cli {

std::vector<Command>& commands() {
  static std::vector<Command> list;
  return list;
}

std::vector<double> parse_list(const std::string& text, const std::string& option, size_t count) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t used = 0;
    double v;
    try {
      v = std::stod(item, &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v))
      throw Error(option + ": \"" + text + "\" is not a list of " + std::to_string(count) + " finite numbers");
    out.push_back(v);
  }
  if (out.size() != count)
    throw Error(option + ": expected " + std::to_string(count) + " comma-separated numbers, got \"" + text + "\"");
  return out;
}

Stage parse_stage(const std::string& text, const std::string& option) {
  auto s = parse_list(text, option, 4);
  Stage stage{s[0], s[1], s[2], s[3]};
  if (!(stage.x1 > stage.x0) || !(stage.y1 > stage.y0))
    throw Error(option + ": expected X0,X1,Y0,Y1 with X0 < X1 and Y0 < Y1, got \"" + text + "\"");
  return stage;
}

Vec3 parse_vec3(const std::string& text, const std::string& option) {
  auto v = parse_list(text, option, 3);
  return {v[0], v[1], v[2]};
}

void parse_size(const std::string& text, const std::string& option, int* w, int* h) {
  int a = 0, b = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &a, &x, &b, &extra) != 3 || (x != 'x' && x != 'X') || a <= 0 ||
      b <= 0 || a > 65536 || b > 65536)
    throw Error(option + ": expected WIDTHxHEIGHT (e.g. 256x128), got \"" + text + "\"");
  *w = a;
  *h = b;
}

}  // namespace pf::cli

int main(int argc, char** argv) {
  using namespace pf::cli;
  pf::keep_freed_memory();
  pf::remove_temporaries_on_signal();
  auto logger = spdlog::stderr_color_mt("probefield");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%^%l%$: %v");

  CLI::App app{"probefield: non-uniform illumination from HDR light probe sequences"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(PROBEFIELD_VERSION));
  int threads = 0;
  bool quiet = false, verbose = false, progress_lines = false;
  app.add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
  app.add_flag("-q,--quiet", quiet, "warnings and errors only, no progress bars");
  app.add_flag("-v,--verbose", verbose, "debug output (implies --progress)");
  app.add_flag("--progress", progress_lines,
               "when standard error is not a terminal, write each 'STAGE: done in N s' line (stages of 2 s or "
               "more) as the stage ends; by default they are written when the command has succeeded, so a "
               "failing command writes only its error");
  uint64_t max_pixels = pf::kDefaultMaxImagePixels;
  app.add_option("--max-pixels", max_pixels,
                 "largest image (width x height) read, checked from its header before decoding (default: 16384x8192)")
      ->check(CLI::PositiveNumber);

  std::vector<std::pair<CLI::App*, Runner>> runners;
  try {
    for (auto& cmd : commands()) {
      CLI::App* sub = app.add_subcommand(cmd.name, cmd.description);
      sub->fallthrough();
      runners.emplace_back(sub, cmd.setup(*sub));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : 1;
  }
  if (quiet) spdlog::set_level(spdlog::level::warn), pf::Progress::set_global_enabled(false);
  if (verbose) spdlog::set_level(spdlog::level::debug);
  pf::Progress::set_log_lines(progress_lines || verbose);
  pf::set_max_image_pixels(max_pixels);
  std::unique_ptr<tbb::global_control> control;
  if (threads > 0)
    control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
  for (auto& [sub, run] : runners) {
    if (!sub->parsed()) continue;
    try {
      const int rc = run();
      if (rc == 0) pf::Progress::flush_deferred();
      return rc;
    } catch (const pf::Error& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    }
  }
  return 1;
}
