#pragma once
// The report's stage-irradiance section (issue 8, #12): with a white board, each field's upward
// irradiance over the stage beside the board's, at one exposure, with `eval --whiteboard`'s error
// (eval/stage_irradiance.h). The predicted shadow map shows where a field's shadows fall between the
// probes.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "capture/capture.h"
#include "eval/report_page.h"
#include "field/illumination_field.h"

namespace pf::report {

// extent: the board's (x0, y0, x1, y1) on the stage; fields: (name, field) pairs, in display order.
void stage_section(Page& page, const Capture& cap, const std::string& board_file, const std::array<double, 4>& extent,
                   const std::vector<std::pair<std::string, const IlluminationField*>>& fields, bool progress);

}  // namespace pf::report
