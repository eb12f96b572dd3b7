#include "eval/report_stage.h"

#include <fmt/format.h>

#include "capture/plan.h"
#include "eval/report.h"
#include "eval/stage_irradiance.h"
#include "io/image_io.h"

namespace pf::report {
namespace {

Image grey(const std::vector<double>& e, int w, int h) {
  Image img(w, h);
  for (size_t i = 0; i < e.size(); ++i) img.pixels[i] = Rgb(static_cast<float>(e[i]));
  return img;
}

std::string figure(const Image& img, float scale, const std::string& alt, const std::string& caption) {
  return "<figure><img alt=\"" + html_escape(alt) + "\" src=\"" + png_data_uri(img, scale) + "\"><figcaption>" +
         caption + "</figcaption></figure>";
}

}  // namespace

void stage_section(Page& page, const Capture& cap, const std::string& board_file, const std::array<double, 4>& extent,
                   const std::vector<std::pair<std::string, const IlluminationField*>>& fields, bool progress) {
  // A report's figure: 64 pixels across (shown at 256) and 512 directions, so the shadow map is not
  // drowned in sampling noise, keep the section to seconds a field.
  StageIrradianceOptions o;
  o.max_size = 64;
  o.spp = 512;
  o.progress = progress;
  const Board board = downsample_board(
      board_from_image(read_image(board_file), Stage{extent[0], extent[2], extent[1], extent[3]}), o.max_size);
  page.section("Stage irradiance",
               fmt::format("The board's upward irradiance (luminance x pi / 0.8) and each field's at the board's "
                           "pixel centres on the capture plane, {}x{} pixels, {} directions each, one exposure "
                           "(the board's median at 0.35). Error: sum |E_field - E_board| / sum E_board, with the "
                           "estimate's own sampling noise beside it (<code>eval --whiteboard</code>).",
                           board.width, board.height, o.spp));
  const Image b = grey(board.E, board.width, board.height);
  const float scale = auto_exposure(b, 0.35f);
  std::string h = "<div class=\"strip\">" + figure(b, scale, "stage irradiance board", "white board");
  for (const auto& [name, field] : fields) {
    const StageIrradiance si = stage_irradiance(*field, cap.plane, board, o);
    h += figure(grey(si.field, si.width, si.height), scale, "stage irradiance " + name,
                fmt::format("{} &middot; error {:.3f} (noise {:.3f})", html_escape(name), si.error, si.noise));
  }
  page.html(h + "</div>\n");
  page.end_section();
}

}  // namespace pf::report
