#pragma once
// Batch Li over many rays, split into fixed chunks that oneTBB spreads over the cores. Each ray's
// value depends only on that ray, and the chunk boundaries depend only on the ray count, so the
// result is the same whatever the thread count. Shared by the Python binding and its C++ benchmark
// (bench/python_li_bench.cpp), so the two measure the same kernel.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstddef>
#include <span>

#include "field/illumination_field.h"

namespace pf {

inline constexpr size_t kLiChunk = 4096;  // large enough to amortise the task, small enough to balance

// out[i] = field.Li(x[stride_x * i], w[i]); stride_x is 0 for one point shared by every ray.
inline void parallel_li(const IlluminationField& field, const Vec3* x, size_t stride_x, const Vec3* w,
                        Rgb* out, size_t n) {
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, n, kLiChunk),
      [&](const tbb::blocked_range<size_t>& r) {
        const size_t len = r.size();
        if (stride_x == 1) {
          field.Li(std::span<const Vec3>(x + r.begin(), len), std::span<const Vec3>(w + r.begin(), len),
                   std::span<Rgb>(out + r.begin(), len));
        } else {
          std::vector<Vec3> xs(len, x[0]);
          field.Li(xs, std::span<const Vec3>(w + r.begin(), len), std::span<Rgb>(out + r.begin(), len));
        }
      },
      tbb::simple_partitioner());
}

}  // namespace pf
