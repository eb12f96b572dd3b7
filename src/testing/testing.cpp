#include "testing/testing.h"

#include "core/allocator.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/sphere_map.h"
#include "io/image_io.h"

namespace {
// The test binary runs with the CLI's allocator tuning (core/allocator.h), set before main.
const bool kAllocatorTuned = (pf::keep_freed_memory(), true);
}  // namespace

namespace pf::testing {
namespace fs = std::filesystem;

std::optional<fs::path> data_dir() {
  if (const char* env = std::getenv("PROBEFIELD_DATA"); env && *env) {
    if (fs::exists(env)) return fs::path(env);
    return std::nullopt;
  }
  const char* src = std::getenv("PROBEFIELD_SOURCE_DIR");
  fs::path base = src ? fs::path(src) : fs::path(PROBEFIELD_SOURCE_DIR);
  fs::path p = base / ".." / "shared" / "data";
  if (fs::exists(p)) return fs::weakly_canonical(p);
  return std::nullopt;
}

bool in_ci() {
  // CI services set CI to "true", "1", "yes", a service name...; only an explicit off counts as off.
  const char* ci = std::getenv("CI");
  if (!ci || !*ci) return false;
  std::string v(ci);
  for (char& ch : v) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return v != "false" && v != "0";
}

int run_on_threads(int n, const std::function<void()>& f) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(n));
  tbb::task_arena arena(n);
  std::mutex m;
  std::set<std::thread::id> seen;
  arena.execute([&] {
    // Sleeping tasks hand work to every thread that wakes up, however loaded the machine.
    tbb::parallel_for(0, 4 * n, [&](int) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      std::lock_guard<std::mutex> lock(m);
      seen.insert(std::this_thread::get_id());
    });
    f();
  });
  return static_cast<int>(seen.size());
}

TempDir::TempDir() {
  std::random_device rd;
  for (int i = 0; i < 100; ++i) {
    fs::path p = fs::temp_directory_path() / ("probefield_test_" + std::to_string(getpid()) + "_" + std::to_string(rd()));
    if (fs::create_directory(p)) {
      path_ = p;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary folder");
}

fs::path shared_test_folder(const std::string& key, const std::function<void(const fs::path&)>& make) {
  // Beside the test binary, in its build folder: another worktree's binary never sees (or removes)
  // these folders.
  const fs::path root = fs::read_symlink("/proc/self/exe").parent_path() / "test_shared";
  fs::create_directories(root);
  struct stat st {};
  if (stat("/proc/self/exe", &st) != 0) throw std::runtime_error("shared_test_folder: cannot stat the test binary");
  const std::string version = std::to_string(st.st_size) + "_" + std::to_string(st.st_mtim.tv_sec) + "_" +
                              std::to_string(st.st_mtim.tv_nsec);
  const fs::path dir = root / (key + "." + version);
  const fs::path lock_path = root / (key + ".lock");
  const int fd = ::open(lock_path.c_str(), O_CREAT | O_RDWR, 0600);
  if (fd < 0) throw std::runtime_error("shared_test_folder: cannot open " + lock_path.string());
  ::flock(fd, LOCK_EX);
  try {
    if (!fs::exists(dir)) {
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(root))
        if (e.is_directory() && e.path().filename().string().rfind(key + ".", 0) == 0) fs::remove_all(e.path(), ec);
      const fs::path tmp = root / (key + ".tmp" + std::to_string(getpid()));
      fs::remove_all(tmp, ec);
      fs::create_directories(tmp);
      make(tmp);
      fs::rename(tmp, dir);
    }
  } catch (...) {
    ::flock(fd, LOCK_UN);
    ::close(fd);
    throw;
  }
  ::flock(fd, LOCK_UN);
  ::close(fd);
  return dir;
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

CliResult run_cli(const std::vector<std::string>& args) {
  TempDir tmp;
  fs::path out = tmp / "stdout", err = tmp / "stderr";
  CliResult res;
  pid_t pid = fork();
  if (pid == 0) {
    FILE* o = std::freopen(out.c_str(), "w", stdout);
    FILE* e = std::freopen(err.c_str(), "w", stderr);
    (void)o, (void)e;
    std::vector<char*> argv;
    std::string exe = PROBEFIELD_CLI;
    argv.push_back(exe.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  res.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  res.out = slurp(out);
  res.err = slurp(err);
  return res;
}

int start_cli(const std::vector<std::string>& args) {
  pid_t pid = fork();
  if (pid == 0) {
    FILE* o = std::freopen("/dev/null", "w", stdout);
    FILE* e = std::freopen("/dev/null", "w", stderr);
    (void)o, (void)e;
    std::string exe = PROBEFIELD_CLI;
    std::vector<std::string> copy = args;
    std::vector<char*> argv{exe.data()};
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

Image analytic_probe(const Vec3& position, int width, int height, const RadianceFn& radiance) {
  SphereMap map(Projection::Equirect, width, height);
  Image img(width, height);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) img.at(c, r) = radiance(position, map.pixel_direction(c, r));
  return img;
}

fs::path write_analytic_capture(const fs::path& dir, const std::vector<Vec3>& positions, int width, int height,
                                const RadianceFn& radiance, const std::string& id_prefix) {
  fs::create_directories(dir / "probes");
  nlohmann::json j;
  j["units"] = "mm";
  j["projection"] = "equirect";
  j["probes"] = nlohmann::json::array();
  for (size_t i = 0; i < positions.size(); ++i) {
    char id[32];
    std::snprintf(id, sizeof id, "%s%03zu", id_prefix.c_str(), i);
    std::string rel = std::string("probes/") + id + ".exr";
    write_exr(dir / rel, analytic_probe(positions[i], width, height, radiance));
    j["probes"].push_back({{"id", id}, {"position", {positions[i].x, positions[i].y, positions[i].z}}, {"image", rel}});
  }
  fs::path manifest = dir / (id_prefix == "p" ? "manifest.json" : id_prefix + "_manifest.json");
  std::ofstream(manifest) << j.dump(1);
  return manifest;
}

ChiSquare chi_square(const std::vector<double>& observed, const std::vector<double>& expected) {
  ChiSquare r;
  double pool_o = 0, pool_e = 0;
  int bins = 0;
  for (size_t k = 0; k < observed.size() && k < expected.size(); ++k) {
    if (expected[k] < 5) {
      pool_o += observed[k], pool_e += expected[k];
      continue;
    }
    r.chi2 += (observed[k] - expected[k]) * (observed[k] - expected[k]) / expected[k];
    ++bins;
  }
  if (pool_e >= 5) r.chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e, ++bins;
  r.dof = bins - 1;
  if (r.dof > 0) {
    const double k = r.dof;
    r.z = (std::cbrt(r.chi2 / k) - (1 - 2 / (9 * k))) / std::sqrt(2 / (9 * k));
  }
  return r;
}

}  // namespace pf::testing
