#pragma once
// PNG previews of renders: an exposure that puts the image's mean luminance at middle grey, so
// renders of one scene under different fields are compared at one exposure when it is shared.
#include <filesystem>
#include "core/image.h"

namespace pf::render {

// log2 exposure mapping the mean luminance of img to 0.18 (0 for a black image).
double auto_exposure(const Image& img);
// OUT.exr -> OUT.png beside it.
std::filesystem::path preview_path(const std::filesystem::path& exr);
// Relative RMSE sqrt(mean (p - t)^2) / sqrt(mean t^2) over all pixels and channels.
double relative_rmse(const Image& p, const Image& t);
double mean_luminance(const Image& img);

}  // namespace pf::render
