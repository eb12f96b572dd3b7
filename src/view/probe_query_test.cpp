#include "view/probe_query.h"

#include <gtest/gtest.h>

namespace pf {
namespace {

using Params = std::multimap<std::string, std::string>;

TEST(ProbeQuery, ParsesAFullQuery) {
  auto r = parse_probe_query({{"x", "-150.5"}, {"y", "1e2"}, {"z", "0"}, {"w", "64"}, {"format", "exr"},
                              {"exposure", "-2.5"}, {"spp", "4"}, {"seed", "7"}});
  ASSERT_TRUE(r.query) << r.error;
  EXPECT_EQ(r.query->position, Vec3(-150.5, 100, 0));
  EXPECT_EQ(r.query->width, 64);
  EXPECT_EQ(r.query->format, ProbeQuery::Format::Exr);
  EXPECT_EQ(r.query->exposure, -2.5);
  EXPECT_EQ(r.query->spp, 4);
  EXPECT_EQ(r.query->seed, 7u);
}

TEST(ProbeQuery, DefaultsAreProbesDefaults) {
  auto r = parse_probe_query({{"x", "1"}, {"y", "2"}, {"z", "3"}});
  ASSERT_TRUE(r.query) << r.error;
  EXPECT_EQ(r.query->width, 256);
  EXPECT_EQ(r.query->format, ProbeQuery::Format::Png);
  EXPECT_EQ(r.query->spp, 0);  // the field's default, as `probefield probe`
  EXPECT_EQ(r.query->seed, 0u);
}

TEST(ProbeQuery, RefusesEveryBadParameterWithOneLineNamingIt) {
  const Params base = {{"x", "0"}, {"y", "0"}, {"z", "0"}};
  struct Case {
    std::string key, value, expect;
  };
  const std::vector<Case> cases = {
      {"x", "nan", "x:"},        {"y", "inf", "y:"},         {"z", "1e10", "z:"},       {"x", "", "x:"},
      {"x", "12abc", "x:"},      {"w", "7", "w:"},           {"w", "4096", "w:"},       {"w", "-8", "w:"},
      {"w", "1.5", "w:"},        {"format", "jpg", "format"}, {"exposure", "1e9", "exposure"},
      {"spp", "0", "spp"},       {"spp", "99999", "spp"},    {"seed", "-1", "seed"},    {"bogus", "1", "bogus"},
      {"x", "1\n2", "x:"}};
  for (const auto& c : cases) {
    Params p = base;
    p.erase(c.key);
    p.emplace(c.key, c.value);
    auto r = parse_probe_query(p);
    EXPECT_FALSE(r.query) << c.key << "=" << c.value;
    EXPECT_NE(r.error.find(c.expect), std::string::npos) << r.error;
    EXPECT_EQ(r.error.find('\n'), std::string::npos) << r.error;
  }
}

TEST(ProbeQuery, RefusesMissingAndRepeatedCoordinates) {
  auto r = parse_probe_query({{"x", "0"}, {"y", "0"}});
  EXPECT_FALSE(r.query);
  EXPECT_NE(r.error.find("missing parameter z"), std::string::npos) << r.error;
  r = parse_probe_query({{"x", "0"}, {"x", "1"}, {"y", "0"}, {"z", "0"}});
  EXPECT_FALSE(r.query);
  EXPECT_NE(r.error.find("more than once"), std::string::npos) << r.error;
}

}  // namespace
}  // namespace pf
