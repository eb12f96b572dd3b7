// The report's camera-response section (issue 13: META records the response, `report` plots it).
#include <gtest/gtest.h>

#include "capture/bracket_synth.h"
#include "core/error.h"
#include "eval/report_response.h"

namespace pf::report {
namespace {

TEST(ReportResponse, PlotsEveryChannelOfTheRecordedCurve) {
  ResponseCurve c = true_response(toe_shoulder_camera());
  c.noise = NoiseModel{19.6, 0.41, 0.01, 0, "estimated"};
  const json j = c.to_json();
  const json rows = response_plot_rows(j, "test");
  ASSERT_EQ(rows.size(), 3 * c.knots.size());
  // Row k of channel ch is (knot k, g_ch(knot k)): the curve as recorded, per channel.
  for (int ch = 0; ch < 3; ++ch)
    for (size_t k = 0; k < c.knots.size(); k += 51) {
      const json& r = rows[ch * c.knots.size() + k];
      EXPECT_EQ(r["channel"], ch == 0 ? "red" : ch == 1 ? "green" : "blue");
      EXPECT_DOUBLE_EQ(r["code"].get<double>(), c.knots[k]);
      EXPECT_NEAR(r["g"].get<double>(), c.log[ch][k], 1e-12);
    }
  Page page;
  response_section(page, j, "test");
  const std::string html = page.finish("t");
  EXPECT_NE(html.find("Camera response"), std::string::npos);
  EXPECT_NE(html.find("gain 19.6"), std::string::npos);
  EXPECT_NE(html.find("\"channel\":\"blue\""), std::string::npos);
}

TEST(ReportResponse, NoResponseNoSectionAndBadOnesNameTheirSource) {
  Page page;
  response_section(page, json(nullptr), "test");
  EXPECT_EQ(page.finish("t").find("Camera response"), std::string::npos);
  Page bad;
  try {
    response_section(bad, json{{"type", "camera-response"}, {"bits", 8}}, "field.pfield: META response");
    FAIL() << "a malformed response must be refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("field.pfield: META response"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pf::report
