#include "render/integrator.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>

#include "core/progress.h"
#include "render/bsdf.h"

namespace pf::render {

namespace {
// Power heuristic (beta = 2) for one sample of each of two strategies.
double power_heuristic(double pf, double pg) {
  double f = pf * pf, g = pg * pg;
  if (std::isinf(f)) return 1;
  return f + g > 0 ? f / (f + g) : 0;
}
Vec2 next2(Rng& rng) { return {rng.uniform(), rng.uniform()}; }
bool finite_rgb(const Rgb& c) { return std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b); }
}  // namespace

Vec2 pixel_sample(int i, int n, Rng& rng) {
  int k = static_cast<int>(std::sqrt(static_cast<double>(n)));
  while ((k + 1) * (k + 1) <= n) ++k;
  Vec2 u = next2(rng);
  if (i < k * k) return {((i % k) + u.x) / k, ((i / k) + u.y) / k};
  return u;
}

PathTracer::PathTracer(const Scene& scene, const IlluminationField* field, RenderOptions opts)
    : scene_(scene), field_(field), opts_(opts) {}

Vec3 PathTracer::offset(const Vec3& p, const Vec3& ng, const Vec3& dir) const {
  double e = scene_.epsilon();
  return dot(ng, dir) > 0 ? p + ng * e : p - ng * e;
}

Rgb PathTracer::Li(const Ray& ray, Rng& rng) const { return trace(ray, nullptr, rng); }

Rgb PathTracer::Lo(const Vec3& p, const Vec3& n, const Material& m, const Vec3& wo, Rng& rng) const {
  Hit h;
  h.p = p;
  h.ng = h.ns = normalize(n);
  h.material = &m;
  Ray r;
  r.o = p + wo;
  r.d = -wo;
  return trace(r, &h, rng);
}

Rgb PathTracer::trace(Ray ray, const Hit* first, Rng& rng) const {
  Rgb L(0.f), beta(1.f);
  bool specular = true;  // the previous vertex was the camera or a delta lobe: no MIS on emission
  bool had_diffuse = false;
  double prev_pdf = 0;
  Vec3 prev_p, prev_nf;  // previous vertex and the normal its field sample used
  for (int bounce = 0;; ++bounce) {
    std::optional<Hit> hit;
    if (bounce == 0 && first) hit = *first;
    else hit = scene_.intersect(ray);
    if (!hit) {
      if (field_) {
        Rgb Le = field_->Li(ray.o, ray.d);
        if (!Le.is_black()) {
          double w = specular ? 1.0 : power_heuristic(prev_pdf, field_->Pdf(prev_p, prev_nf, ray.d));
          L += beta * Le * float(w);
        }
      }
      break;
    }
    const Material& mat = *hit->material;
    if (mat.emissive() && !(bounce == 0 && first)) {
      Rgb Le = Scene::emitted(*hit, ray.d);
      if (!Le.is_black()) {
        double w = specular ? 1.0 : power_heuristic(prev_pdf, scene_.emitter_pdf(prev_p, *hit));
        L += beta * Le * float(w);
      }
    }
    if (bounce > opts_.max_depth) break;

    const Vec3 wo = -ray.d;
    Bsdf bsdf(mat, hit->p, hit->ns, hit->ng, hit->uv);
    // The field samples with the normal on the side light is gathered from (reflection); lobes that
    // also transmit sample the full sphere.
    const bool transmits = bsdf.kind() == Bsdf::Kind::RoughDielectric;
    const Vec3 nf = transmits ? Vec3() : (dot(hit->ns, wo) < 0 ? -hit->ns : hit->ns);

    if (bsdf.has_smooth_part()) {
      // Next-event estimation: one sample of the scene's emitters, one of the field.
      double u_sel = rng.uniform();
      Vec2 ue = next2(rng);
      Vec2 uf = next2(rng);
      if (scene_.has_emitters()) {
        auto es = scene_.sample_emitter(hit->p, u_sel, ue);
        if (es && es->pdf > 0 && !es->L.is_black()) {
          Vec3 wi = normalize(es->p - hit->p);
          Rgb f = bsdf.f(wo, wi) * float(std::abs(dot(wi, hit->ns)));
          if (!f.is_black()) {
            Vec3 a = offset(hit->p, hit->ng, wi);
            Vec3 b = offset(es->p, es->n, -wi);
            if (!scene_.occluded(a, b)) {
              double w = power_heuristic(es->pdf, bsdf.pdf(wo, wi));
              L += beta * f * es->L * float(w / es->pdf);
            }
          }
        }
      }
      if (field_) {
        auto ls = field_->Sample(hit->p, nf, uf);
        if (ls && ls->pdf > 0 && !ls->L.is_black()) {
          Rgb f = bsdf.f(wo, ls->w) * float(std::abs(dot(ls->w, hit->ns)));
          if (!f.is_black()) {
            Ray shadow;
            shadow.o = offset(hit->p, hit->ng, ls->w);
            shadow.d = ls->w;
            if (!scene_.intersect(shadow)) {
              double w = power_heuristic(ls->pdf, bsdf.pdf(wo, ls->w));
              L += beta * f * ls->L * float(w / ls->pdf);
            }
          }
        }
      }
    }

    double uc = rng.uniform();
    Vec2 ub = next2(rng);
    auto bs = bsdf.sample(wo, uc, ub);
    if (!bs || bs->pdf <= 0) break;
    if (bs->delta && had_diffuse && opts_.no_caustics) break;
    if (!bs->delta && bsdf.kind() == Bsdf::Kind::Lambertian) had_diffuse = true;
    Rgb weight = bs->f * float(std::abs(dot(bs->wi, hit->ns)) / bs->pdf);
    if (weight.is_black() || !finite_rgb(weight)) break;
    beta *= weight;
    // Russian roulette after the second bounce (pbrt-v4): paths whose throughput has fallen are
    // ended with probability 1 - max(beta) and the survivors reweighted, which keeps the estimate
    // unbiased and spends the rays where they carry light.
    if (bounce >= 1) {
      double m = beta.max_component();
      if (m < 1) {
        double q = std::max(0.0, 1 - m);
        if (rng.uniform() < q) break;
        beta *= float(1 / (1 - q));
      }
    }
    specular = bs->delta;
    prev_pdf = bs->pdf;
    prev_p = hit->p;
    prev_nf = nf;
    ray.o = offset(hit->p, hit->ng, bs->wi);
    ray.d = bs->wi;
    ray.tmax = 1e30;
  }
  return finite_rgb(L) ? L : Rgb(0.f);
}

Image PathTracer::render(const Camera& camera, uint64_t image_id, Progress* progress) const {
  const int W = camera.width(), H = camera.height(), spp = std::max(1, opts_.spp);
  Image img(W, H);
  tbb::parallel_for(tbb::blocked_range<int>(0, H, 1), [&](const tbb::blocked_range<int>& rows) {
    for (int r = rows.begin(); r < rows.end(); ++r) {
      for (int c = 0; c < W; ++c) {
        Rng rng(hash_ids(image_id, static_cast<uint64_t>(r) * W + c), opts_.seed);
        double acc[3] = {0, 0, 0};
        for (int s = 0; s < spp; ++s) {
          Vec2 j = pixel_sample(s, spp, rng);
          Ray ray = camera.generate(c + j.x, r + j.y);
          if (ray.tmax < 0) continue;
          Rgb v = trace(ray, nullptr, rng);
          acc[0] += v.r, acc[1] += v.g, acc[2] += v.b;
        }
        img.at(c, r) = Rgb(float(acc[0] / spp), float(acc[1] / spp), float(acc[2] / spp));
      }
      if (progress) progress->advance(W);
    }
  });
  return img;
}

}  // namespace pf::render
