#pragma once
// The report's section on the indirect part of a .pfield: the bounding mesh's HDR texture (an
// equirect image around the mesh centre) and the mesh's depth from that centre. Compiled against
// indirect/indirect_light.h when the library has it; otherwise the section says the field has none.
#include "eval/report_page.h"
#include "io/pfield.h"

namespace pf::report {

void indirect_section(Page& page, const PfieldReader& reader, const std::string& units);

}  // namespace pf::report
