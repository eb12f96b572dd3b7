#pragma once
// The report's sections on the direct part of a .pfield: the lights, the energy histogram with its
// threshold, per cluster the convex-hull area against plane height, and the clusters on their
// virtual planes with representative points and Delaunay triangulation before and after decimation.
#include "capture/capture.h"
#include "direct/direct_light.h"
#include "eval/report_page.h"
#include "field/nonuniform_field.h"

namespace pf::report {

// `after`: the clusters stored in the .pfield. Hull curves and the points before decimation are not
// stored: they are recomputed from the capture with the stored threshold and the build's default
// options, and shown only when the recomputed clusters match the stored ones.
void direct_sections(Page& page, const Capture& cap, const PfieldMeta& meta, const DirectLight& after,
                     bool progress);

}  // namespace pf::report
