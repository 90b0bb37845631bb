// Tests of the random and grid optimisers and of the splitmix64 generator behind the random one.
#include "server/optimizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace gaitopt::server {
namespace {

ParameterRange Range(const std::string& name, double lower, double upper, int steps) {
  ParameterRange range;
  range.name = name;
  range.lower = lower;
  range.upper = upper;
  range.steps = steps;
  return range;
}

StudyConfig RandomStudy(std::uint64_t seed) {
  StudyConfig config;
  config.name = "random";
  config.algorithm = "random";
  config.seed = seed;
  config.budget = 100;
  config.space = {Range("duty", 0.2, 0.8, 13), Range("sweep_rad", 0.3, 2.5, 12), Range("offset_rad", -1.0, 1.0, 11)};
  return config;
}

// duty in {0.2, 0.5, 0.8} x sweep_rad in {0.3, 2.5}, each arm twice.
StudyConfig GridStudy() {
  StudyConfig config;
  config.name = "grid";
  config.algorithm = "grid";
  config.repeats = 2;
  config.budget = 12;
  config.space = {Range("duty", 0.2, 0.8, 3), Range("sweep_rad", 0.3, 2.5, 2)};
  return config;
}

std::unique_ptr<Optimizer> Make(const StudyConfig& config) {
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config);
  EXPECT_TRUE(optimizer.ok()) << optimizer.message();
  return optimizer.ok() ? std::move(optimizer).value() : nullptr;
}

std::vector<Point> AskMany(Optimizer* optimizer, int count) {
  std::vector<Point> points;
  for (int i = 0; i < count; ++i) {
    std::optional<Point> point = optimizer->Ask();
    EXPECT_TRUE(point.has_value()) << "ask " << i;
    if (point) points.push_back(*point);
  }
  return points;
}

TEST(SplitMix64, MatchesTheReferenceSequenceForSeedZero) {
  // Vigna's splitmix64.c from state 0 (computed independently with Python integers).
  SplitMix64 rng(0);
  EXPECT_EQ(rng.Next(), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(rng.Next(), 0x6e789e6aa1b965f4ULL);
  EXPECT_EQ(rng.Next(), 0x06c45d188009454fULL);
}

TEST(SplitMix64, UniformStaysInHalfOpenUnitInterval) {
  SplitMix64 rng(42);
  double sum = 0.0;
  constexpr int kDraws = 100000;
  for (int i = 0; i < kDraws; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0) << i;
    ASSERT_LT(u, 1.0) << i;
    sum += u;
  }
  EXPECT_NEAR(sum / kDraws, 0.5, 0.01);
}

TEST(MakeOptimizer, RefusesAnAlgorithmThisBuildLacks) {
  StudyConfig config = RandomStudy(1);
  config.algorithm = "cma-es";
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config);
  ASSERT_FALSE(optimizer.ok());
  EXPECT_NE(optimizer.message().find("'cma-es'"), std::string::npos) << optimizer.message();
}

// A config built in code is checked like a study file before any optimiser sees it.
TEST(MakeOptimizer, RefusesAConfigThatIsNotValid) {
  StudyConfig config = RandomStudy(1);
  config.space[0].steps = 1;
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config);
  ASSERT_FALSE(optimizer.ok());
  EXPECT_EQ(optimizer.message(), "study: space[0].steps: must be in [2, 1000], got 1");
}

TEST(RandomOptimizer, SameSeedGivesTheSamePoints) {
  std::unique_ptr<Optimizer> first = Make(RandomStudy(7));
  std::unique_ptr<Optimizer> second = Make(RandomStudy(7));
  EXPECT_EQ(AskMany(first.get(), 50), AskMany(second.get(), 50));
}

TEST(RandomOptimizer, DifferentSeedsGiveDifferentPoints) {
  std::unique_ptr<Optimizer> first = Make(RandomStudy(7));
  std::unique_ptr<Optimizer> second = Make(RandomStudy(8));
  const std::vector<Point> a = AskMany(first.get(), 20);
  const std::vector<Point> b = AskMany(second.get(), 20);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NE(a[i], b[i]) << i;
}

TEST(RandomOptimizer, PointsStayInsideTheBoxAndSpreadOverIt) {
  const StudyConfig config = RandomStudy(3);
  std::unique_ptr<Optimizer> optimizer = Make(config);
  std::vector<double> lowest(config.space.size(), std::numeric_limits<double>::infinity()), highest(config.space.size(), -std::numeric_limits<double>::infinity());
  for (const Point& point : AskMany(optimizer.get(), 2000)) {
    ASSERT_EQ(point.size(), config.space.size());
    for (std::size_t d = 0; d < point.size(); ++d) {
      EXPECT_GE(point[d], config.space[d].lower) << config.space[d].name;
      EXPECT_LT(point[d], config.space[d].upper) << config.space[d].name;
      lowest[d] = std::min(lowest[d], point[d]);
      highest[d] = std::max(highest[d], point[d]);
    }
  }
  for (std::size_t d = 0; d < config.space.size(); ++d) {
    const double width = config.space[d].upper - config.space[d].lower;
    EXPECT_LT(lowest[d] - config.space[d].lower, 0.01 * width) << config.space[d].name;
    EXPECT_LT(config.space[d].upper - highest[d], 0.01 * width) << config.space[d].name;
  }
}

TEST(RandomOptimizer, TellsDoNotChangeTheSequence) {
  std::unique_ptr<Optimizer> told = Make(RandomStudy(5));
  std::unique_ptr<Optimizer> untold = Make(RandomStudy(5));
  for (int i = 0; i < 10; ++i) {
    std::optional<Point> point = told->Ask();
    ASSERT_TRUE(point);
    if (i % 2 == 0) told->Tell(*point, -1.0 * i);
    if (i % 2 == 1) told->TellFailed(*point);
    std::optional<Point> same = untold->Ask();
    ASSERT_TRUE(same);
    EXPECT_EQ(*point, *same) << i;
  }
}

TEST(GridOptimizer, VisitsEveryArmOncePerRepeatFirstParameterSlowestThenStops) {
  std::unique_ptr<Optimizer> optimizer = Make(GridStudy());
  const std::vector<double> duty = {0.2, 0.5, 0.8};
  const std::vector<double> sweep = {0.3, 2.5};
  for (int repeat = 0; repeat < 2; ++repeat) {
    for (double d : duty) {
      for (double s : sweep) {
        std::optional<Point> point = optimizer->Ask();
        ASSERT_TRUE(point) << "repeat " << repeat << " duty " << d << " sweep " << s;
        ASSERT_EQ(point->size(), 2u);
        EXPECT_DOUBLE_EQ((*point)[0], d) << "repeat " << repeat;
        EXPECT_DOUBLE_EQ((*point)[1], s) << "repeat " << repeat;
      }
    }
  }
  EXPECT_FALSE(optimizer->Ask().has_value());
  EXPECT_FALSE(optimizer->Ask().has_value());
}

TEST(GridOptimizer, EachArmAppearsExactlyRepeatsTimes) {
  std::unique_ptr<Optimizer> optimizer = Make(GridStudy());
  std::multiset<Point> seen;
  while (std::optional<Point> point = optimizer->Ask()) seen.insert(*point);
  EXPECT_EQ(seen.size(), 12u);
  for (const Point& point : seen) EXPECT_EQ(seen.count(point), 2u) << point[0] << ", " << point[1];
}

TEST(GridOptimizer, EndValuesAreExactlyLowerAndUpper) {
  // Ranges whose naive lower + (upper - lower) * i / (steps - 1) misses upper by an ulp or more.
  const std::vector<ParameterRange> ranges = {Range("duty", 0.2, 0.8, 8), Range("duty", 0.2, 0.65, 10),
                                              Range("sweep_rad", 0.3, 2.5, 12), Range("offset_rad", -1.0, 1.0, 11),
                                              Range("frequency_hz", 0.1, 0.7, 29)};
  for (const ParameterRange& range : ranges) {
    StudyConfig config;
    config.name = "grid";
    config.algorithm = "grid";
    config.space = {range};
    config.cost.window_hz = 0.05;  // below the lowest frequency a range above proposes
    config.budget = range.steps;
    std::unique_ptr<Optimizer> optimizer = Make(config);
    std::vector<double> values;
    while (std::optional<Point> point = optimizer->Ask()) values.push_back(point->at(0));
    ASSERT_EQ(values.size(), static_cast<std::size_t>(range.steps));
    EXPECT_EQ(values.front(), range.lower) << range.lower << ".." << range.upper << " in " << range.steps;
    EXPECT_EQ(values.back(), range.upper) << range.lower << ".." << range.upper << " in " << range.steps;
    for (std::size_t i = 1; i < values.size(); ++i) {
      EXPECT_GT(values[i], values[i - 1]);
      EXPECT_NEAR(values[i] - values[i - 1], (range.upper - range.lower) / (range.steps - 1), 1e-12);
    }
  }
}

}  // namespace
}  // namespace gaitopt::server
