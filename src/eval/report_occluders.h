#pragma once
// The report's section on the occluder layers of a .pfield (issue 12, docs/occluders.md): per
// layer, the sweep's agreement against height and the layer's opacity seen from above with the
// capture positions over it.
#include "capture/capture.h"
#include "direct/direct_light.h"
#include "eval/report_page.h"
#include "field/nonuniform_field.h"

namespace pf::report {

// Nothing is added when the field has no occluders.
void occluder_section(Page& page, const Capture& cap, const PfieldMeta& meta, const DirectLight& direct);

}  // namespace pf::report
