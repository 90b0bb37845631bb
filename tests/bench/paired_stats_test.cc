// Tests of the paired statistics of compare: the Wilcoxon signed-rank test against scipy 1.10's
// (golden values from tests/golden/make_paired_stats_golden.py), its null distribution against an
// enumeration of sign patterns, the medians and the convergence trial.
#include "tests/bench/paired_stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

namespace gaitopt::bench {
namespace {

nlohmann::json Golden() {
  std::ifstream in(std::string(GAITOPT_GOLDEN_DIR) + "/paired_stats_golden.json");
  return nlohmann::json::parse(in);
}

TEST(WilcoxonSignedRank, MatchesScipyOnEveryGoldenCase) {
  const nlohmann::json golden = Golden();
  ASSERT_GE(golden.at("cases").size(), 10u);
  for (const auto& item : golden.at("cases")) {
    SCOPED_TRACE(item.at("name").get<std::string>());
    const WilcoxonResult result = WilcoxonSignedRank(item.at("differences").get<std::vector<double>>());
    const bool exact = item.at("method") == "exact";
    EXPECT_EQ(result.method, exact ? WilcoxonMethod::kExact : WilcoxonMethod::kNormal);
    EXPECT_DOUBLE_EQ(result.statistic, item.at("statistic").get<double>());
    EXPECT_NEAR(result.p_value, item.at("p_value").get<double>(), 1e-12 * item.at("p_value").get<double>() + 1e-15);
    if (!exact) {
      EXPECT_NEAR(result.z, item.at("z").get<double>(), 1e-12);
    }
  }
}

TEST(WilcoxonSignedRank, NullDistributionMatchesEnumeratedSignPatterns) {
  const std::vector<double> expected = Golden().at("null_distribution_n8").get<std::vector<double>>();
  const std::vector<double> pmf = WilcoxonNullDistribution(8);
  ASSERT_EQ(pmf.size(), expected.size());
  for (std::size_t w = 0; w < pmf.size(); ++w) EXPECT_DOUBLE_EQ(pmf[w], expected[w]) << "w = " << w;
}

TEST(WilcoxonSignedRank, NullDistributionSumsToOneAtTheExactBound) {
  const std::vector<double> pmf = WilcoxonNullDistribution(kWilcoxonExactMax);
  double total = 0.0;
  for (double p : pmf) total += p;
  EXPECT_NEAR(total, 1.0, 1e-14);
  EXPECT_DOUBLE_EQ(pmf.front(), std::ldexp(1.0, -kWilcoxonExactMax));
}

TEST(WilcoxonSignedRank, CountsRanksAndZerosOfTheDifferences) {
  const WilcoxonResult result = WilcoxonSignedRank({-3.0, 0.0, 1.0, -2.0});
  EXPECT_EQ(result.n, 3);
  EXPECT_EQ(result.zeros, 1);
  EXPECT_DOUBLE_EQ(result.w_plus, 1.0);
  EXPECT_DOUBLE_EQ(result.w_minus, 5.0);
  EXPECT_EQ(result.method, WilcoxonMethod::kNormal);  // a zero forces the approximation, as in scipy
}

TEST(WilcoxonSignedRank, AllZeroDifferencesGiveNoTest) {
  const WilcoxonResult result = WilcoxonSignedRank({0.0, 0.0});
  EXPECT_EQ(result.method, WilcoxonMethod::kNone);
  EXPECT_TRUE(std::isnan(result.p_value));
  EXPECT_STREQ(WilcoxonMethodName(result.method), "none");
}

TEST(Median, OddAndEvenCounts) {
  EXPECT_DOUBLE_EQ(Median({3.0, -1.0, 2.0}), 2.0);
  EXPECT_DOUBLE_EQ(Median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(ConvergenceTrial, IsTheFirstTrialOfTheFirstRunOfFive) {
  const std::vector<std::vector<double>> proposals = {{0}, {1}, {1}, {1}, {1}, {2}, {3}, {3}, {3}, {3}, {3}, {3}};
  EXPECT_EQ(ConvergenceTrial(proposals, 5, 0.0), 7);
  EXPECT_EQ(ConvergenceTrial(proposals, 4, 0.0), 2);
  EXPECT_EQ(ConvergenceTrial(proposals, 1, 0.0), 1);
}

TEST(ConvergenceTrial, NoneWithoutARunOfFive) {
  EXPECT_EQ(ConvergenceTrial({{0.5, 1}, {0.5, 1}, {0.5, 1}, {0.5, 1}, {0.5, 2}}, 5, 1e-9), std::nullopt);
}

TEST(ConvergenceTrial, OffGridPointsWithinTheToleranceCountAsTheSame) {
  const std::vector<std::vector<double>> proposals = {{0.3}, {0.3 + 1e-12}, {0.3}, {0.3 - 1e-12}, {0.3}};
  EXPECT_EQ(ConvergenceTrial(proposals, 5, 1e-9), 1);
  EXPECT_EQ(ConvergenceTrial(proposals, 5, 0.0), std::nullopt);
}

}  // namespace
}  // namespace gaitopt::bench
