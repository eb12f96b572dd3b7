#include "capture/response.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <optional>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "capture/noise_model.h"
#include "core/error.h"
#include "core/rng.h"
#include "io/atomic_file.h"
#include "io/image_sniff.h"

namespace pf {
namespace fs = std::filesystem;
using nlohmann::json;

double ResponseCurve::log_exposure(int channel, double code) const {
  const auto& k = knots;
  const auto& g = log[channel];
  if (code <= k.front()) return g.front();
  if (code >= k.back()) return g.back();
  size_t i = std::upper_bound(k.begin(), k.end(), code) - k.begin() - 1;
  double t = (code - k[i]) / (k[i + 1] - k[i]);
  return g[i] * (1 - t) + g[i + 1] * t;
}

std::vector<double> ResponseCurve::exposure_table(int channel) const {
  const auto& k = knots;
  const auto& g = log[channel];
  std::vector<double> t(static_cast<size_t>(max_code()) + 1);
  size_t i = 0;  // the last knot <= the code, as log_exposure's upper_bound finds it
  for (size_t z = 0; z < t.size(); ++z) {
    const double code = static_cast<double>(z);
    double v;
    if (code <= k.front()) {
      v = g.front();
    } else if (code >= k.back()) {
      v = g.back();
    } else {
      while (k[i + 1] <= code) ++i;
      const double f = (code - k[i]) / (k[i + 1] - k[i]);
      v = g[i] * (1 - f) + g[i + 1] * f;
    }
    t[z] = std::exp(v);
  }
  return t;
}

std::vector<float> ResponseCurve::linear_table(int channel) const {
  const std::vector<double> e = exposure_table(channel);
  return std::vector<float>(e.begin(), e.end());
}

double ResponseCurve::linear_code_scale() const {
  return max_code() / std::exp(log_exposure(1, max_code()));
}

json ResponseCurve::to_json() const {
  json j;
  j["type"] = "camera-response";
  j["version"] = kVersion;
  j["model"] = "debevec-malik";
  j["solver"] = solver;
  j["bits"] = bits;
  j["smoothness"] = smoothness;
  j["knots"] = knots;
  j["log_exposure"] = {{"r", log[0]}, {"g", log[1]}, {"b", log[2]}};
  if (!observations.empty()) j["observations"] = observations;
  if (!noise.empty())
    j["noise"] = {{"units", "linear codes"}, {"gain", noise.gain}, {"read_noise", noise.read_noise},
                  {"relative", noise.relative}, {"code_noise", noise.code_noise}, {"source", noise.source}};
  return j;
}

ResponseCurve ResponseCurve::from_json(const json& j, const std::string& where) {
  auto fail = [&](const std::string& why) { throw Error(where + ": not a camera response: " + why); };
  if (!j.is_object() || !j.contains("type") || !j["type"].is_string() || j["type"] != "camera-response") fail("\"type\" must be \"camera-response\"");
  ResponseCurve c;
  if (!j.contains("bits") || !j["bits"].is_number_integer()) fail("\"bits\" missing");
  c.bits = j["bits"].get<int>();
  if (c.bits != 8 && c.bits != 16) fail("\"bits\" must be 8 or 16");
  if (j.contains("smoothness") && !j["smoothness"].is_number()) fail("\"smoothness\" must be a number");
  if (j.contains("solver") && !j["solver"].is_string()) fail("\"solver\" must be a string");
  const json version = j.value("version", json(1));
  if (!version.is_number_integer() || version.get<int>() < 1)
    fail("\"version\" must be a positive integer");
  if (version.get<int>() > kVersion)
    fail("version " + std::to_string(version.get<int>()) + " is newer than this build reads (" +
         std::to_string(kVersion) + ")");
  c.smoothness = j.value("smoothness", 0.0);
  c.solver = j.value("solver", "");
  try {
    c.knots = j.at("knots").get<std::vector<double>>();
    const auto& le = j.at("log_exposure");
    c.log[0] = le.at("r").get<std::vector<double>>();
    c.log[1] = le.at("g").get<std::vector<double>>();
    c.log[2] = le.at("b").get<std::vector<double>>();
  } catch (const json::exception&) {
    fail("\"knots\" and \"log_exposure\" {r,g,b} must be arrays of numbers");
  }
  if (c.knots.size() < 2) fail("fewer than 2 knots");
  for (size_t i = 1; i < c.knots.size(); ++i)
    if (!(c.knots[i] > c.knots[i - 1])) fail("knots must increase");
  if (c.knots.front() != 0 || c.knots.back() != c.max_code()) fail("knots must span 0.." + std::to_string(c.max_code()));
  for (const auto& g : c.log) {
    if (g.size() != c.knots.size()) fail("log_exposure arrays must have one value per knot");
    for (double v : g)
      if (!std::isfinite(v)) fail("log_exposure holds a value that is not finite");
  }
  try {
    if (j.contains("observations")) c.observations = j.at("observations").get<std::vector<int>>();
    if (j.contains("noise")) {
      const auto& n = j.at("noise");
      c.noise.gain = n.at("gain").get<double>();
      c.noise.read_noise = n.at("read_noise").get<double>();
      c.noise.relative = n.value("relative", 0.0);
      c.noise.code_noise = n.value("code_noise", 0.0);
      c.noise.source = n.value("source", "");
    }
  } catch (const json::exception&) {
    fail("\"noise\" must hold numbers gain, read_noise (and relative, code_noise); \"observations\" integers");
  }
  if (!c.observations.empty() && c.observations.size() != c.knots.size())
    fail("\"observations\" must have one count per knot");
  if (!c.noise.empty() && !(std::isfinite(c.noise.gain) && c.noise.read_noise >= 0 && c.noise.relative >= 0 &&
                            std::isfinite(c.noise.read_noise) && std::isfinite(c.noise.relative) &&
                            c.noise.code_noise >= 0 && std::isfinite(c.noise.code_noise)))
    fail("\"noise\" parameters must be finite and non-negative");
  return c;
}

void save_response(const ResponseCurve& curve, const fs::path& path) {
  write_text_atomically(path, curve.to_json().dump(1) + "\n");
}

ResponseCurve load_response(const fs::path& path) {
  if (!fs::exists(path)) throw Error(path.string() + ": response file not found");
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_response(ss.str(), path.string());
}

ResponseCurve parse_response(const std::string& text, const std::string& where) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::out_of_range&) {  // a number beyond a double (found by the response fuzz target)
    throw Error(where + ": a number is not finite (overflows a double)");
  } catch (const json::parse_error&) {
    throw Error(where + ": malformed JSON");
  }
  return ResponseCurve::from_json(j, where);
}

namespace {

struct SampleRef {
  int set, pixel;
};

void check_sets(std::span<const BracketImages> sets) {
  if (sets.empty()) throw Error("response recovery: no bracketed probes");
  std::set<double> exposures;
  for (const auto& s : sets) {
    if (s.bits != sets[0].bits)
      throw Error(s.files.front().string() + ": " + std::to_string(s.bits) + "-bit brackets mixed with " +
                  std::to_string(sets[0].bits) + "-bit ones (" + sets[0].files.front().string() +
                  "); one response needs one code depth");
    for (double e : s.exposures) exposures.insert(e);
  }
  if (exposures.size() < 2)
    throw Error(sets[0].files.front().string() +
                ": response recovery needs at least two different exposure times (or pass --response FILE)");
}

int middle_exposure(const BracketImages& b) {
  std::vector<int> order(b.exposures.size());
  for (size_t j = 0; j < order.size(); ++j) order[j] = static_cast<int>(j);
  std::sort(order.begin(), order.end(), [&](int a, int c) { return b.exposures[a] < b.exposures[c]; });
  return order[order.size() / 2];
}

// Pixels whose codes do not follow their channels' responses because a clipped light is beside
// them in a JPEG: its 4:2:0 chroma (half resolution, upsampled over the neighbours) mixes the
// light's white into the pixels next to it. Those pixels are the ones that reach the top codes the
// channels are tied at (tie_channels): on two_lights' JPEG brackets the channels came out 10-13%
// apart against 0.3% on PNG. A pixel is left out of the samples when, in some exposure, it is not
// clipped in every channel and a pixel within kRadius holds a clipped code the pixel does not
// (radius 2: a chroma sample's 2x2 block and its upsampling filter's reach). PNG and TIFF keep
// those pixels: there they are exact, and the tie needs them (dropping them too moved PNG's
// channels 1% apart). Whole 16x16 blocks (the MCU, for the DCT's ringing) left too few top codes:
// blue 19% off.
class JpegClipNeighbours {
 public:
  static constexpr int kRadius = 2;
  explicit JpegClipNeighbours(const BracketImages& b)
      : b_(b), on_(b.height > 1 && std::any_of(b.files.begin(), b.files.end(), [](const auto& f) {
                     return image_kind_of_name(f) == ImageKind::jpeg;
                   })) {}
  bool near(int p) const {
    if (!on_) return false;  // rows of candidates (height 1) were filtered when drawn
    const int mc = (1 << b_.bits) - 1, r = p / b_.width, c = p % b_.width;
    for (const auto& codes : b_.codes) {
      const uint16_t* own = &codes[static_cast<size_t>(p) * 3];
      if (own[0] >= mc && own[1] >= mc && own[2] >= mc) continue;
      for (int dr = -kRadius; dr <= kRadius; ++dr)
        for (int dc = -kRadius; dc <= kRadius; ++dc) {
          const int rr = std::clamp(r + dr, 0, b_.height - 1), cc = (c + dc + b_.width) % b_.width;
          const uint16_t* q = &codes[(static_cast<size_t>(rr) * b_.width + cc) * 3];
          for (int ch = 0; ch < 3; ++ch)
            if (q[ch] >= mc && own[ch] < mc) return true;
        }
    }
    return false;
  }

 private:
  const BracketImages& b_;
  const bool on_;
};

// Pixel locations for the solver: candidates drawn uniformly (deterministically) over every set are
// bucketed by the middle exposure's green code and taken round-robin over the buckets, so the samples
// cover the code range instead of following the image histogram (mostly dark in light probes).
std::vector<SampleRef> choose_samples(std::span<const BracketImages> sets, const ResponseOptions& opts) {
  const int max_code = (1 << sets[0].bits) - 1;
  const int nbuckets = 64;
  std::vector<std::vector<SampleRef>> buckets(nbuckets);
  const int per_set = std::max(64, 20 * opts.samples / static_cast<int>(sets.size()));
  for (size_t s = 0; s < sets.size(); ++s) {
    const auto& b = sets[s];
    const auto& mid = b.codes[middle_exposure(b)];
    const int npix = b.width * b.height;
    Rng rng(hash_ids(opts.seed, s), 0x5eed);
    const JpegClipNeighbours jpeg(b);
    for (int k = 0; k < std::min(per_set, npix); ++k) {
      int p = b.height == 1 && npix <= per_set ? k : static_cast<int>(rng.uniform() * npix);
      if (jpeg.near(p)) continue;
      int g = mid[p * 3 + 1];
      int bucket = std::min(nbuckets - 1, g * nbuckets / (max_code + 1));
      buckets[bucket].push_back({static_cast<int>(s), p});
    }
  }
  std::vector<SampleRef> out;
  for (size_t round = 0; out.size() < static_cast<size_t>(opts.samples); ++round) {
    bool any = false;
    for (auto& bk : buckets) {
      if (round < bk.size()) {
        out.push_back(bk[round]);
        any = true;
        if (out.size() >= static_cast<size_t>(opts.samples)) break;
      }
    }
    if (!any) break;
  }
  return out;
}

}  // namespace

BracketImages response_candidates(const BracketImages& b, int count, uint64_t seed) {
  BracketImages out;
  out.bits = b.bits;
  out.exposures = b.exposures;
  out.files = b.files;
  out.codes.resize(b.codes.size());
  const int max_code = (1 << b.bits) - 1;
  const auto& mid = b.codes[middle_exposure(b)];
  const int npix = b.width * b.height;
  Rng rng(mix_bits(seed), 0xca9d);
  const JpegClipNeighbours jpeg(b);
  for (int k = 0; k < 4 * count && static_cast<int>(out.codes[0].size()) < 3 * count; ++k) {
    int p = static_cast<int>(rng.uniform() * npix);
    if (jpeg.near(p)) continue;
    int c = p % b.width;
    int right = c + 1 < b.width ? p + 1 : p - 1;
    int down = p + b.width < npix ? p + b.width : p - b.width;
    int g = mid[p * 3 + 1];
    if (b.width > 1 && b.height > 1 &&
        std::max(std::abs(g - mid[right * 3 + 1]), std::abs(g - mid[down * 3 + 1])) > max_code / 12)
      continue;
    for (size_t j = 0; j < b.codes.size(); ++j)
      for (int ch = 0; ch < 3; ++ch) out.codes[j].push_back(b.codes[j][p * 3 + ch]);
  }
  out.width = static_cast<int>(out.codes[0].size() / 3);
  out.height = 1;
  if (out.width == 0) {  // an image made only of edges: keep the first pixel so the set stays valid
    for (size_t j = 0; j < b.codes.size(); ++j)
      for (int ch = 0; ch < 3; ++ch) out.codes[j].push_back(b.codes[j][ch]);
    out.width = 1;
  }
  return out;
}

namespace {

ResponseCurve solve_debevec_malik(std::span<const BracketImages> sets, const ResponseOptions& opts) {
  const int bits = sets[0].bits;
  const int max_code = (1 << bits) - 1;
  ResponseCurve curve;
  curve.bits = bits;
  curve.smoothness = opts.smoothness;
  curve.solver = "debevec-malik";
  const int K = bits == 8 ? 256 : std::clamp(opts.knots, 16, 4096);
  curve.knots.resize(K);
  for (int k = 0; k < K; ++k) curve.knots[k] = static_cast<double>(k) * max_code / (K - 1);
  const double step = static_cast<double>(max_code) / (K - 1);
  const std::vector<SampleRef> samples = choose_samples(sets, opts);

  for (int ch = 0; ch < 3; ++ch) {
    // Samples informative for this channel: two or more exposures with a non-zero weight.
    std::vector<int> used;
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto& b = sets[samples[i].set];
      int valid = 0;
      for (const auto& img : b.codes) valid += hat_weight(img[samples[i].pixel * 3 + ch], max_code) > 0;
      if (valid >= 2) used.push_back(static_cast<int>(i));
    }
    if (used.size() < 8)
      throw Error(sets[0].files.front().string() +
                  ": too few well-exposed pixels to recover the camera response (every sample clipped)");
    const int N = static_cast<int>(used.size());
    const int unknowns = K + N;
    std::vector<Eigen::Triplet<double>> trip;
    std::vector<double> rhs;
    int row = 0;
    // Data rows, weighted w(z) / z_mid as in Debevec-Malik (applied to the squared residual).
    size_t data_rows = 0;
    for (int i : used)
      for (const auto& img : sets[samples[i].set].codes) data_rows += img[samples[i].pixel * 3 + ch] > 0;
    const double norm = 1.0 / (0.5 * max_code);
    for (int n = 0; n < N; ++n) {
      const auto& ref = samples[used[n]];
      const auto& b = sets[ref.set];
      for (size_t j = 0; j < b.codes.size(); ++j) {
        const int z = b.codes[j][ref.pixel * 3 + ch];
        const double w = hat_weight(z, max_code) * norm;
        if (w <= 0) continue;
        const double sw = std::sqrt(w);
        const double x = z / step;
        int k = std::min(static_cast<int>(x), K - 2);
        const double t = x - k;
        trip.emplace_back(row, k, sw * (1 - t));
        if (t > 0) trip.emplace_back(row, k + 1, sw * t);
        trip.emplace_back(row, K + n, -sw);
        rhs.push_back(sw * std::log(b.exposures[j]));
        ++row;
      }
    }
    // Smoothness rows: lambda * (rows per knot) so that the balance between data and smoothness does
    // not depend on the number of samples or knots.
    const double lam = opts.smoothness * static_cast<double>(data_rows) / K / 10.0;
    for (int k = 1; k + 1 < K; ++k) {
      const double w = hat_weight(static_cast<int>(std::lround(curve.knots[k])), max_code) * norm;
      const double s = std::sqrt(lam * std::max(w, 1e-3));
      trip.emplace_back(row, k - 1, s);
      trip.emplace_back(row, k, -2 * s);
      trip.emplace_back(row, k + 1, s);
      rhs.push_back(0);
      ++row;
    }
    // Scale: g(mid) = 0. The rest of the system is invariant to adding a constant to g and every
    // ln E, so this row alone fixes the offset and is met exactly.
    {
      const double x = 0.5 * max_code / step;
      int k = std::min(static_cast<int>(x), K - 2);
      double t = x - k;
      trip.emplace_back(row, k, 1 - t);
      if (t > 0) trip.emplace_back(row, k + 1, t);
      rhs.push_back(0);
      ++row;
    }
    Eigen::SparseMatrix<double> A(row, unknowns);
    A.setFromTriplets(trip.begin(), trip.end());
    Eigen::Map<const Eigen::VectorXd> b(rhs.data(), row);
    Eigen::SparseMatrix<double> AtA = A.transpose() * A;
    Eigen::VectorXd Atb = A.transpose() * b;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(AtA);
    if (solver.info() != Eigen::Success)
      throw Error(sets[0].files.front().string() + ": camera response system is singular");
    Eigen::VectorXd x = solver.solve(Atb);
    curve.log[ch].assign(x.data(), x.data() + K);
  }
  return curve;
}

// The knot of the top unsaturated code (the 8-bit code 254 or its 16-bit equivalent).
double tie_code(const ResponseCurve& c) { return c.max_code() - c.max_code() / 255.0; }

// g_c at the top unsaturated code from a least-squares quadratic over the knots of the top 24 codes
// (8-bit codes 231-254) instead of that one code's own estimate.
double top_fit(const ResponseCurve& c, int ch) {
  const double top = tie_code(c), span = 24.0 * c.max_code() / 255.0;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d y = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t k = 0; k < c.knots.size(); ++k) {
    const double u = (c.knots[k] - top) / span;
    if (c.knots[k] > top + 1e-9 || u <= -1) continue;
    const Eigen::Vector3d f(1, u, u * u);
    A += f * f.transpose(), y += f * c.log[ch][k], ++n;
  }
  if (n < 6) return c.log_exposure(ch, top);
  return A.ldlt().solve(y)[0];
}

// The neutral constraint: every channel's top unsaturated code is the same exposure (the sensor clips
// all channels at its full well); then the curve's scale, green's middle code at 0. The two end knots
// (black and saturated codes never vote) continue their neighbours' slope. `fit_top`: the top code's
// g from top_fit.
void tie_channels(ResponseCurve& c, bool fit_top = false) {
  const size_t K = c.knots.size();
  for (auto& g : c.log) {
    g[0] = g[1] - std::max(g[2] - g[1], 0.0);
    g[K - 1] = g[K - 2] + std::max(g[K - 2] - g[K - 3], 0.0);
  }
  const double top = tie_code(c);
  for (int ch = 0; ch < 3; ++ch) {
    const double off = fit_top ? top_fit(c, ch) : c.log_exposure(ch, top);
    for (auto& v : c.log[ch]) v -= off;
  }
  const double mid = c.log_exposure(1, 0.5 * c.max_code());
  for (auto& g : c.log)
    for (auto& v : g) v -= mid;
}

// Pool-adjacent-violators: the weighted least-squares nondecreasing fit of g.
void make_monotone(std::vector<double>& g, const std::vector<double>& w) {
  struct Block {
    double sum, weight;
    size_t count;
  };
  std::vector<Block> blocks;
  for (size_t i = 0; i < g.size(); ++i) {
    const double wi = std::max(w[i], 1e-6);
    blocks.push_back({g[i] * wi, wi, 1});
    while (blocks.size() > 1 && blocks[blocks.size() - 2].sum / blocks[blocks.size() - 2].weight >=
                                    blocks.back().sum / blocks.back().weight) {
      Block b = blocks.back();
      blocks.pop_back();
      blocks.back().sum += b.sum, blocks.back().weight += b.weight, blocks.back().count += b.count;
    }
  }
  size_t i = 0;
  for (const auto& b : blocks)
    for (size_t k = 0; k < b.count; ++k) g[i++] = b.sum / b.weight;
}

// Knots whose mean exposure rests on fewer than this many observations keep the previous curve's
// shape (offset to meet their data-backed neighbours).
constexpr double kMinObservations = 4;

// Fills the knots without enough observations: the previous curve plus an offset interpolated
// between the nearest data-backed knots on either side.
void fill_thin_knots(std::vector<double>& g, const std::vector<double>& prev, const std::vector<double>& w) {
  const long K = static_cast<long>(g.size());
  auto good = [&](long k) { return w[k] >= kMinObservations; };
  std::vector<long> below(K, -1), above(K, -1);  // nearest data-backed knot on each side
  for (long k = 0, last = -1; k < K; ++k) below[k] = last, last = good(k) ? k : last;
  for (long k = K - 1, next = -1; k >= 0; --k) above[k] = next, next = good(k) ? k : next;
  const std::vector<double> data = g;
  for (long k = 0; k < K; ++k) {
    if (good(k)) continue;
    const long a = below[k], b = above[k];
    double off = 0;
    if (a >= 0 && b >= 0) off = (data[a] - prev[a]) + ((data[b] - prev[b]) - (data[a] - prev[a])) * double(k - a) / double(b - a);
    else if (a >= 0) off = data[a] - prev[a];
    else if (b >= 0) off = data[b] - prev[b];
    g[k] = prev[k] + off;
  }
}

// A sample's E on channel ch from the noise-aware merge of its unclipped codes (none: no code
// between black and the top).
std::optional<double> sample_exposure(const BracketImages& b, const SampleRef& ref, int ch, const CodeNoise& cn, int mc) {
  double num = 0, den = 0;
  for (size_t j = 0; j < b.codes.size(); ++j) {
    const int z = b.codes[j][ref.pixel * 3 + ch];
    if (z <= 0 || z >= mc) continue;
    const double t = b.exposures[j];
    num += t * cn.x[ch][z] / cn.var[ch][z];
    den += t * t / cn.var[ch][z];
  }
  if (!(den > 0)) return std::nullopt;
  return num / den;
}

// One Robertson step on one channel: E per sample from the noise-aware merge of its codes, then each
// knot's f^-1 = the weighted mean of E t over the observations it interpolates.
void robertson_step(std::span<const BracketImages> sets, std::span<const SampleRef> samples, const CodeNoise& cn,
                    int ch, const ResponseCurve& curve, std::vector<double>& acc, std::vector<double>& wsum) {
  const int mc = curve.max_code();
  const size_t K = curve.knots.size();
  const double step = static_cast<double>(mc) / static_cast<double>(K - 1);
  acc.assign(K, 0);
  wsum.assign(K, 0);
  for (const auto& ref : samples) {
    const auto& b = sets[ref.set];
    const std::optional<double> merged = sample_exposure(b, ref, ch, cn, mc);
    if (!merged) continue;
    const double E = *merged;
    for (size_t j = 0; j < b.codes.size(); ++j) {
      const int z = b.codes[j][ref.pixel * 3 + ch];
      if (z <= 0 || z >= mc) continue;
      const double x = z / step;
      const size_t k = std::min(static_cast<size_t>(x), K - 2);
      const double f = x - static_cast<double>(k);
      const double et = E * b.exposures[j];
      acc[k] += (1 - f) * et, wsum[k] += 1 - f;
      acc[k + 1] += f * et, wsum[k + 1] += f;
    }
  }
}

// Observations (ln(E t), code) sorted by ln(E t) into bins of `per`: each bin's mean ln(E t) and its
// median code, interpolated within the code's unit interval (unmoved by the clamping at 0 and at the
// top code while inside the range), made nondecreasing.
struct CodeBins {
  std::vector<double> ln, code;
};
CodeBins median_code_bins(std::vector<std::pair<double, int>>& obs, size_t per) {
  std::sort(obs.begin(), obs.end());
  CodeBins b;
  std::vector<int> zs(per);
  for (size_t i = 0; i + per <= obs.size(); i += per) {
    double sl = 0;
    for (size_t k = 0; k < per; ++k) sl += obs[i + k].first, zs[k] = obs[i + k].second;
    std::sort(zs.begin(), zs.end());
    const int zm = zs[per / 2];
    const double below = static_cast<double>(std::lower_bound(zs.begin(), zs.end(), zm) - zs.begin());
    const double at = static_cast<double>(std::upper_bound(zs.begin(), zs.end(), zm) - zs.begin()) - below;
    b.ln.push_back(sl / static_cast<double>(per));
    b.code.push_back(zm - 0.5 + (0.5 * static_cast<double>(per) - below) / at);
  }
  make_monotone(b.code, std::vector<double>(b.code.size(), 1.0));
  return b;
}

// ResponseOptions::inverse_regression: each knot's g from the median code per E t instead of the
// mean E t per code. The observations (every sample's merged E times each exposure's time, and the
// code it gave) are sorted by ln(E t) into bins of equal count, as many bins as knots; each bin's
// median code (interpolated within the code's unit interval; unmoved by the clamping at 0 and at the
// top code while inside the range) is made nondecreasing, and a knot's g is the ln(E t) where the
// median codes cross it. Knots outside the bins' range, or with fewer than kMinObservations
// observations, keep Robertson's value.
void inverse_step(std::span<const BracketImages> sets, std::span<const SampleRef> samples, const CodeNoise& cn, int ch,
                  const ResponseCurve& curve, std::vector<double>& g, const std::vector<double>& wsum) {
  const int mc = curve.max_code();
  std::vector<std::pair<double, int>> obs;
  for (const auto& ref : samples) {
    const auto& b = sets[ref.set];
    const std::optional<double> E = sample_exposure(b, ref, ch, cn, mc);
    if (!E) continue;
    const double lE = std::log(*E);
    for (size_t j = 0; j < b.codes.size(); ++j) obs.push_back({lE + std::log(b.exposures[j]), b.codes[j][ref.pixel * 3 + ch]});
  }
  const size_t K = curve.knots.size();
  const size_t per = std::max<size_t>(50, obs.size() / K);
  if (obs.size() < 4 * per) return;
  const CodeBins bins = median_code_bins(obs, per);
  const std::vector<double>&bl = bins.ln, &bz = bins.code;
  for (size_t k = 1; k + 1 < K; ++k) {
    if (!(wsum[k] >= kMinObservations)) continue;
    const double zk = curve.knots[k];
    if (zk <= bz.front() || zk >= bz.back()) continue;
    const size_t i = std::upper_bound(bz.begin(), bz.end(), zk) - bz.begin();  // bz[i-1] <= zk < bz[i]
    size_t a = i - 1;  // pooled runs of equal medians: the run's middle
    while (a > 0 && bz[a - 1] == bz[a]) --a;
    const double la = 0.5 * (bl[a] + bl[i - 1]);
    g[k] = la + (zk - bz[i - 1]) / (bz[i] - bz[i - 1]) * (bl[i] - la);
  }
}

// Observations of the toe for anchor_toe: per sample, each exposure's code up to twice `trust`
// (so that the bins near `trust` are not cut by the range taken) with ln(E t), E from the sample's
// other codes in [trust, top), inverse-variance weighted.
std::vector<std::pair<double, int>> toe_observations(std::span<const BracketImages> sets,
                                                     std::span<const SampleRef> samples, const CodeNoise& cn, int ch,
                                                     const std::vector<double>& g, int trust) {
  const int mc = static_cast<int>(g.size()) - 1;
  std::vector<std::pair<double, int>> obs;
  for (const auto& ref : samples) {
    const auto& b = sets[ref.set];
    const size_t n = b.codes.size();
    std::vector<double> num(n, 0), den(n, 0);
    double sum_num = 0, sum_den = 0;
    for (size_t j = 0; j < n; ++j) {
      const int z = b.codes[j][ref.pixel * 3 + ch];
      if (z < trust || z >= mc) continue;
      const double x = std::exp(g[z]), w = x * x / cn.var[ch][z];  // 1 / var(ln x)
      if (!std::isfinite(w) || !(w > 0) || !std::isfinite(g[z])) continue;  // a degenerate noise model
      num[j] = w * (g[z] - std::log(b.exposures[j])), den[j] = w;
      sum_num += num[j], sum_den += den[j];
    }
    for (size_t j = 0; j < n; ++j) {
      const int z = b.codes[j][ref.pixel * 3 + ch];
      const double d = sum_den - den[j];  // the code's own term left out
      if (z <= 2 * trust && d > 0) obs.push_back({(sum_num - num[j]) / d + std::log(b.exposures[j]), z});
    }
  }
  return obs;
}

// g below code `lowest` from a power law in the code, ln x = a + b ln z, fitted (least squares) to
// the points (ln z, g) given; unchanged unless the fit rises.
void power_tail(std::vector<double>& g, int lowest, const std::vector<double>& lz, const std::vector<double>& lg) {
  const double n = static_cast<double>(lz.size());
  double mz = 0, mg = 0, szz = 0, szg = 0;
  for (size_t k = 0; k < lz.size(); ++k) mz += lz[k] / n, mg += lg[k] / n;
  for (size_t k = 0; k < lz.size(); ++k) szz += (lz[k] - mz) * (lz[k] - mz), szg += (lz[k] - mz) * (lg[k] - mg);
  const double slope = szz > 0 ? szg / szz : 0;
  if (slope > 0)
    for (int z = 1; z < lowest; ++z) g[z] = g[lowest] + slope * (std::log(z) - std::log(lowest));
}

// Where the toe ends for anchor_toe: the lowest code whose exposure's noise (the fitted model, sd
// over the exposure) is at most kToeNoise, within [a tenth, half] of the range. Robertson's mean
// exposure per code leans by about half the relative variance (noise^2 / 2 in ln units), so above
// that code it is within 1%; below it the median code per exposure is the better estimate.
constexpr double kToeNoise = 0.14;
int toe_top(const CodeNoise& cn, int ch, int mc) {
  int z = std::max(2, mc / 10);
  while (z < mc / 2 && !(std::sqrt(cn.var[ch][z]) <= kToeNoise * cn.x[ch][z])) ++z;
  return z;
}

// The response's toe (8-bit, after Robertson's iterations), by inverse regression on exposures known
// from the codes above it. In the bottom tenth of the codes read noise is as large as the exposure
// itself (the toe/shoulder camera: 1 sigma of its 8 e- reads as code 13), so the pixels that read
// code z come from a wide range of exposures, and the mean (or median) exposure per code lies far
// above f^-1(z): Robertson's step held codes 1-6 at one value, 1.1 ln RMS off over codes 1-25, and a
// per-code median of exposures from the longer brackets was as far off. The median *code* per
// exposure is not moved by symmetric noise: the toe's observations (toe_observations; code 0
// included, a clamp the median passes over) are binned by ln(E t), and g(z) is the ln(E t) where the
// bins' median codes cross z. Below the lowest crossing (no sample that dark has a code above the
// toe) a power law in the code fitted to the crossings: a response near black goes as a power of
// the exposure.
void anchor_toe(std::span<const BracketImages> sets, std::span<const SampleRef> samples, const CodeNoise& cn, int ch,
                std::vector<double>& g) {
  const int trust = toe_top(cn, ch, static_cast<int>(g.size()) - 1);
  std::vector<std::pair<double, int>> obs = toe_observations(sets, samples, cn, ch, g, trust);
  const size_t per = std::max<size_t>(50, obs.size() / static_cast<size_t>(8 * trust));
  if (obs.size() < 4 * per) return;
  const CodeBins bins = median_code_bins(obs, per);
  const std::vector<double>&bl = bins.ln, &bz = bins.code;
  std::vector<double> lz, lg;
  int lowest = trust;
  for (int z = trust - 1; z >= 1; --z) {
    const size_t i = std::upper_bound(bz.begin(), bz.end(), double(z)) - bz.begin();  // bz[i-1] <= z < bz[i]
    if (i == bz.size()) continue;  // no bin's median reaches z
    if (i == 0) break;             // every bin's median is above z: darker than any sample
    g[z] = bl[i - 1] + (z - bz[i - 1]) / (bz[i] - bz[i - 1]) * (bl[i] - bl[i - 1]);
    lz.push_back(std::log(z)), lg.push_back(g[z]);
    lowest = z;
  }
  if (lowest > 1 && lz.size() >= 4) power_tail(g, lowest, lz, lg);
  g[0] = std::min(g[0], g[1]);  // black: below every code's exposure
  make_monotone(g, std::vector<double>(g.size(), 1.0));
}

void refine_robertson(std::span<const BracketImages> sets, const ResponseOptions& opts, ResponseCurve& curve) {
  ResponseOptions so = opts;
  so.samples = std::max(opts.samples, opts.robertson_samples);
  const std::vector<SampleRef> samples = choose_samples(sets, so);
  const NoiseOverrides over{opts.gain, opts.read_noise};
  std::vector<double> acc, wsum, min_obs(curve.knots.size(), 1e30);
  for (int it = 0; it < opts.robertson_iterations; ++it) {
    curve.noise = estimate_noise(sets, curve, over);
    const CodeNoise cn = code_noise(curve, curve.noise);
    for (int ch = 0; ch < 3; ++ch) {
      robertson_step(sets, samples, cn, ch, curve, acc, wsum);
      std::vector<double> g(curve.knots.size());
      for (size_t k = 0; k < g.size(); ++k) g[k] = wsum[k] >= kMinObservations ? std::log(acc[k] / wsum[k]) : 0;
      if (opts.inverse_regression) inverse_step(sets, samples, cn, ch, curve, g, wsum);
      fill_thin_knots(g, curve.log[ch], wsum);
      make_monotone(g, wsum);
      curve.log[ch] = std::move(g);
      if (it + 1 == opts.robertson_iterations)
        for (size_t k = 0; k < wsum.size(); ++k) min_obs[k] = std::min(min_obs[k], wsum[k]);
    }
    tie_channels(curve, opts.inverse_regression);
  }
  if (opts.anchor_toe) {
    const CodeNoise cn = code_noise(curve, curve.noise);
    for (int ch = 0; ch < 3; ++ch) anchor_toe(sets, samples, cn, ch, curve.log[ch]);
    tie_channels(curve, opts.inverse_regression);
  }
  curve.observations.assign(min_obs.size(), 0);
  for (size_t k = 0; k < min_obs.size(); ++k)
    curve.observations[k] = min_obs[k] < 1e30 ? static_cast<int>(std::lround(min_obs[k])) : 0;
  curve.solver = "debevec-malik+robertson";
}

}  // namespace

ResponseCurve recover_response(std::span<const BracketImages> sets, const ResponseOptions& opts) {
  check_sets(sets);
  ResponseCurve curve = solve_debevec_malik(sets, opts);
  tie_channels(curve);
  // 16-bit: the Robertson step on 256 knots of 257 codes each measured worse than Debevec-Malik alone
  // (ln-RMS 0.074 vs 0.007 on HdrMerge.RecoversRadianceFromSixteenBitBrackets): 8-bit only for now.
  if (opts.robertson_iterations > 0 && curve.bits == 8) refine_robertson(sets, opts, curve);
  curve.noise = estimate_noise(sets, curve, NoiseOverrides{opts.gain, opts.read_noise});
  return curve;
}

double response_log_rms(const ResponseCurve& a, const ResponseCurve& b, int lo, int hi) {
  double total = 0;
  int count = 0;
  for (int ch = 0; ch < 3; ++ch) {
    double mean = 0;
    for (int z = lo; z <= hi; ++z) mean += a.log_exposure(ch, z) - b.log_exposure(ch, z);
    mean /= (hi - lo + 1);
    for (int z = lo; z <= hi; ++z) {
      double d = a.log_exposure(ch, z) - b.log_exposure(ch, z) - mean;
      total += d * d;
      ++count;
    }
  }
  return std::sqrt(total / count);
}

}  // namespace pf
