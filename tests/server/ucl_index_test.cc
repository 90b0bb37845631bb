#include "server/ucl_index.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

namespace gaitopt::server {
namespace {

nlohmann::json Golden() {
  std::ifstream file(std::string(GAITOPT_GOLDEN_DIR) + "/ucl_golden.json");
  return nlohmann::json::parse(file);
}

TEST(InverseNormalCdf, MatchesScipyNormPpf) {
  const nlohmann::json golden = Golden();  // a range-for over Golden().at(...) would outlive the temporary
  for (const auto& entry : golden.at("quantiles")) {
    const double p = entry.at("p"), expected = entry.at("x");
    EXPECT_NEAR(InverseNormalCdf(p), expected, 1e-12 * std::max(1.0, std::abs(expected))) << "p = " << p;
  }
}

TEST(InverseNormalCdf, IsNotANumberOutsideTheOpenUnitInterval) {
  EXPECT_TRUE(std::isnan(InverseNormalCdf(0.0)));
  EXPECT_TRUE(std::isnan(InverseNormalCdf(1.0)));
  EXPECT_TRUE(std::isnan(InverseNormalCdf(-0.5)));
}

TEST(UclQuantile, MatchesScipyAndGrowsWithTime) {
  double previous = -1e9;
  const nlohmann::json golden = Golden();
  for (const auto& entry : golden.at("ucl")) {
    const int t = entry.at("t");
    const double expected = entry.at("quantile");
    EXPECT_NEAR(UclQuantile(t), expected, 1e-12) << "t = " << t;
    EXPECT_GT(UclQuantile(t), previous);
    previous = UclQuantile(t);
  }
}

// The exploration weight of a horizon H: 1 at the first ask, down by 1/H per ask, 1/H at ask H, 0 after
// it and for every later ask; no horizon keeps it at 1.
TEST(UclHorizonWeight, FallsLinearlyToZeroAtTheHorizon) {
  EXPECT_EQ(UclHorizonWeight(1, 20), 1.0);
  EXPECT_DOUBLE_EQ(UclHorizonWeight(6, 20), 0.75);
  EXPECT_DOUBLE_EQ(UclHorizonWeight(20, 20), 0.05);
  EXPECT_EQ(UclHorizonWeight(21, 20), 0.0);
  EXPECT_EQ(UclHorizonWeight(500, 20), 0.0);
  for (int t : {1, 7, 1000}) EXPECT_EQ(UclHorizonWeight(t, 0), 1.0);
  double previous = 2.0;
  for (int t = 1; t <= 30; ++t) {
    EXPECT_LE(UclHorizonWeight(t, 25), previous);
    previous = UclHorizonWeight(t, 25);
  }
}

}  // namespace
}  // namespace gaitopt::server
