// Tests of the Nelder–Mead optimiser: it asks for exactly the points scipy 1.10 evaluates (golden
// sequences from tests/golden/make_nelder_mead_golden.py), hands out independent points at once and
// waits for the ones it needs, moves away from failed trials, stays in the box, starts from the best
// prior gaits, and drives a scheduler study to completion and through a restart.
#include "server/nelder_mead.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/scheduler.h"
#include "storage/server_store.h"

namespace gaitopt::server {
namespace {

using nlohmann::json;

// The golden script's test functions, operation for operation in the same order.
double Rosenbrock(const Point& x) {
  const double a = x[1] - x[0] * x[0];
  const double b = 1.0 - x[0];
  return 100.0 * a * a + b * b;
}

double TiltedBowl3d(const Point& x) {
  const double u = x[0] - 0.3;
  const double v = x[1] + 0.4;
  const double w = x[2] - 0.15;
  return u * u + 10.0 * v * v + 100.0 * w * w + 2.0 * u * v + 0.5;
}

double Himmelblau(const Point& x) {
  const double a = x[0] * x[0] + x[1] - 11.0;
  const double b = x[0] + x[1] * x[1] - 7.0;
  return a * a + b * b;
}

double GaitBowlOutside(const Point& x) {
  const double u = x[0] - 0.9;
  const double v = x[1] - 1.2;
  const double w = x[2] + 1.15;
  return 4.0 * u * u + v * v + 3.0 * w * w + 0.3 * x[0] * x[1];
}

const std::map<std::string, std::function<double(const Point&)>>& GoldenFunctions() {
  static const std::map<std::string, std::function<double(const Point&)>> functions = {
      {"rosenbrock", Rosenbrock},
      {"tilted_bowl_3d", TiltedBowl3d},
      {"himmelblau", Himmelblau},
      {"gait_bowl_outside", GaitBowlOutside}};
  return functions;
}

json LoadGolden() {
  std::ifstream in(std::string(GAITOPT_GOLDEN_DIR) + "/nelder_mead_golden.json");
  return json::parse(in, nullptr, /*allow_exceptions=*/false);
}

NelderMeadOptions Options2d(std::vector<Point> simplex) {
  NelderMeadOptions options;
  options.lower = {0.0, 0.0};
  options.upper = {1.0, 1.0};
  options.initial_simplex = std::move(simplex);
  return options;
}

// The unit square with the simplex (0.2, 0.2), (0.6, 0.2), (0.2, 0.6).
NelderMeadOptimizer UnitSquare() { return NelderMeadOptimizer(Options2d({{0.2, 0.2}, {0.6, 0.2}, {0.2, 0.6}})); }

// Asks and tells `f` until the optimiser stops or `limit` points were evaluated; returns the points.
std::vector<Point> RunToEnd(Optimizer* optimizer, const std::function<double(const Point&)>& f, int limit) {
  std::vector<Point> points;
  while (static_cast<int>(points.size()) < limit) {
    std::optional<Point> point = optimizer->Ask();
    if (!point) break;
    points.push_back(*point);
    optimizer->Tell(*point, f(*point));
  }
  return points;
}

// --- The golden sequences --------------------------------------------------------------------------

TEST(NelderMeadGolden, AsksForTheSamePointsAsScipyAndStopsWhereScipyStops) {
  const json golden = LoadGolden();
  ASSERT_TRUE(golden.is_object()) << "cannot read " << GAITOPT_GOLDEN_DIR << "/nelder_mead_golden.json";
  ASSERT_GE(golden["cases"].size(), 3u);
  double largest_deviation = 0.0;
  for (const json& test_case : golden["cases"]) {
    const std::string name = test_case["name"];
    SCOPED_TRACE(name);
    ASSERT_TRUE(GoldenFunctions().count(test_case["function"])) << test_case["function"];
    const auto& f = GoldenFunctions().at(test_case["function"]);
    NelderMeadOptions options;
    options.lower = test_case["lower"].get<std::vector<double>>();
    options.upper = test_case["upper"].get<std::vector<double>>();
    options.initial_simplex = test_case["initial_simplex"].get<std::vector<Point>>();
    options.xatol = test_case["xatol"];
    options.fatol = test_case["fatol"];
    ASSERT_TRUE(options.Validate().ok()) << options.Validate().message();
    NelderMeadOptimizer optimizer(options);

    const json& evaluations = test_case["evaluations"];
    const int maxfev = test_case["maxfev"];
    double case_deviation = 0.0;
    int asked = 0;
    while (asked < maxfev) {
      std::optional<Point> point = optimizer.Ask();
      if (!point) break;
      ASSERT_LT(static_cast<std::size_t>(asked), evaluations.size()) << "asked for more points than scipy evaluated";
      const Point expected = evaluations[asked]["x"].get<Point>();
      ASSERT_EQ(point->size(), expected.size());
      for (std::size_t i = 0; i < expected.size(); ++i)
        case_deviation = std::max(case_deviation, std::abs((*point)[i] - expected[i]));
      ASSERT_LE(case_deviation, 1e-9) << "evaluation " << asked;
      const double cost = f(*point);
      const double expected_cost = evaluations[asked]["f"];
      ASSERT_NEAR(cost, expected_cost, 1e-12 * std::max(1.0, std::abs(expected_cost))) << "evaluation " << asked;
      optimizer.Tell(*point, cost);
      ++asked;
    }
    EXPECT_EQ(asked, test_case["nfev"].get<int>());
    if (test_case["stopped_by"] == "tolerance") {
      EXPECT_TRUE(optimizer.Converged());
      EXPECT_FALSE(optimizer.Ask().has_value());
      const Point x = test_case["x"].get<Point>();
      for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(optimizer.BestVertex()[i], x[i], 1e-9) << i;
      EXPECT_NEAR(optimizer.BestCost(), test_case["fun"].get<double>(), 1e-12);
    } else {
      EXPECT_EQ(test_case["stopped_by"], "maxfev");
      EXPECT_FALSE(optimizer.Converged());
    }
    std::printf("[ golden   ] %-32s %3d points, largest deviation from scipy %.3g\n", name.c_str(), asked,
                case_deviation);
    largest_deviation = std::max(largest_deviation, case_deviation);
  }
  ::testing::Test::RecordProperty("largest_deviation", std::to_string(largest_deviation));
}

// --- Ask/tell --------------------------------------------------------------------------------------

TEST(NelderMead, HandsOutTheWholeInitialSimplexAtOnceThenWaitsForItsCosts) {
  NelderMeadOptimizer optimizer = UnitSquare();
  EXPECT_EQ(optimizer.Ask(), (Point{0.2, 0.2}));
  EXPECT_EQ(optimizer.Ask(), (Point{0.6, 0.2}));
  EXPECT_EQ(optimizer.Ask(), (Point{0.2, 0.6}));
  EXPECT_FALSE(optimizer.Ask().has_value());
  optimizer.Tell({0.2, 0.2}, 3.0);
  optimizer.Tell({0.6, 0.2}, 2.0);
  EXPECT_FALSE(optimizer.Ask().has_value());  // one vertex still running
  optimizer.Tell({0.2, 0.6}, 1.0);
  EXPECT_TRUE(optimizer.Ask().has_value());
}

TEST(NelderMead, InitialCostsToldInAnyOrderGiveTheSameReflection) {
  NelderMeadOptimizer in_order = UnitSquare();
  NelderMeadOptimizer reversed = UnitSquare();
  std::vector<Point> points;
  for (int k = 0; k < 3; ++k) {
    points.push_back(*in_order.Ask());
    ASSERT_TRUE(reversed.Ask().has_value());
  }
  const std::vector<double> costs = {3.0, 2.0, 1.0};
  for (int k = 0; k < 3; ++k) in_order.Tell(points[k], costs[k]);
  for (int k = 2; k >= 0; --k) reversed.Tell(points[k], costs[k]);
  const std::optional<Point> a = in_order.Ask();
  const std::optional<Point> b = reversed.Ask();
  ASSERT_TRUE(a && b);
  EXPECT_EQ(*a, *b);
  // The worst vertex (0.2, 0.2) reflected through the centroid (0.4, 0.4) of the other two.
  EXPECT_NEAR((*a)[0], 0.6, 1e-15);
  EXPECT_NEAR((*a)[1], 0.6, 1e-15);
}

TEST(NelderMead, AnObservedBetterGaitReplacesTheWorstVertexAtTheEndOfTheIteration) {
  NelderMeadOptimizer optimizer = UnitSquare();
  std::vector<Point> initial;
  for (int k = 0; k < 3; ++k) initial.push_back(*optimizer.Ask());
  optimizer.Observe({0.5, 0.5}, 0.5);  // a hand-tuned gait, better than every vertex
  EXPECT_FALSE(optimizer.Ask().has_value());  // it does not answer the vertices that are out
  const std::vector<double> costs = {3.0, 2.0, 1.0};
  for (int k = 0; k < 3; ++k) optimizer.Tell(initial[k], costs[k]);
  EXPECT_EQ(optimizer.BestVertex(), (Point{0.5, 0.5}));
  EXPECT_EQ(optimizer.BestCost(), 0.5);
  // The simplex is now (0.5, 0.5), (0.2, 0.6), (0.6, 0.2): the worst (0.6, 0.2) is reflected through
  // the centroid (0.35, 0.55) of the other two, to (0.1, 0.9).
  const std::optional<Point> reflected = optimizer.Ask();
  ASSERT_TRUE(reflected);
  EXPECT_NEAR((*reflected)[0], 0.1, 1e-15);
  EXPECT_NEAR((*reflected)[1], 0.9, 1e-15);
}

TEST(NelderMead, AnObservedGaitThatIsWorseOrWouldFlattenTheSimplexChangesNothing) {
  NelderMeadOptimizer plain = UnitSquare();
  NelderMeadOptimizer observed = UnitSquare();
  std::vector<Point> initial;
  for (int k = 0; k < 3; ++k) {
    initial.push_back(*plain.Ask());
    ASSERT_TRUE(observed.Ask().has_value());
  }
  observed.Observe({0.9, 0.9}, 4.0);  // worse than every vertex
  observed.Observe({0.4, 0.4}, 0.1);  // on the line through (0.2, 0.6) and (0.6, 0.2): degenerate
  observed.Observe({0.7, 0.7}, std::numeric_limits<double>::quiet_NaN());
  const std::vector<double> costs = {3.0, 2.0, 1.0};
  for (int k = 0; k < 3; ++k) {
    plain.Tell(initial[k], costs[k]);
    observed.Tell(initial[k], costs[k]);
  }
  EXPECT_EQ(observed.BestVertex(), plain.BestVertex());
  EXPECT_EQ(observed.Ask(), plain.Ask());
}

TEST(NelderMead, WaitsForTheReflectedPointBeforeProposingAnother) {
  NelderMeadOptimizer optimizer = UnitSquare();
  for (const double cost : {3.0, 2.0, 1.0}) optimizer.Tell(*optimizer.Ask(), cost);
  const std::optional<Point> reflected = optimizer.Ask();
  ASSERT_TRUE(reflected);
  EXPECT_FALSE(optimizer.Ask().has_value());  // a second agent waits: the next point depends on this cost
  optimizer.Tell(*reflected, 2.5);
  EXPECT_TRUE(optimizer.Ask().has_value());
}

TEST(NelderMead, IgnoresATellForAPointItIsNotWaitingFor) {
  NelderMeadOptimizer optimizer = UnitSquare();
  NelderMeadOptimizer untouched = UnitSquare();
  for (const double cost : {3.0, 2.0, 1.0}) {
    optimizer.Tell(*optimizer.Ask(), cost);
    untouched.Tell(*untouched.Ask(), cost);
  }
  const std::optional<Point> reflected = optimizer.Ask();
  ASSERT_TRUE(reflected);
  optimizer.Tell({0.9, 0.9}, -100.0);  // never proposed
  optimizer.Tell({0.2, 0.2}, -100.0);  // a vertex whose cost it already has
  EXPECT_FALSE(optimizer.Ask().has_value());
  optimizer.Tell(*reflected, 2.5);
  untouched.Tell(*untouched.Ask(), 2.5);
  EXPECT_EQ(optimizer.Ask(), untouched.Ask());
}

TEST(NelderMead, FailedVertexCountsAsTheWorstSoTheSimplexReflectsAwayFromIt) {
  NelderMeadOptimizer optimizer = UnitSquare();
  const Point first = *optimizer.Ask();   // (0.2, 0.2)
  const Point second = *optimizer.Ask();  // (0.6, 0.2)
  const Point third = *optimizer.Ask();   // (0.2, 0.6)
  optimizer.TellFailed(first);
  optimizer.Tell(second, 5.0);
  optimizer.Tell(third, 4.0);
  EXPECT_EQ(optimizer.BestVertex(), third);
  const std::optional<Point> reflected = optimizer.Ask();
  ASSERT_TRUE(reflected);
  EXPECT_NEAR((*reflected)[0], 0.6, 1e-15);  // the failed (0.2, 0.2) reflected through (0.4, 0.4)
  EXPECT_NEAR((*reflected)[1], 0.6, 1e-15);
  // A failed reflection is no better than the failed vertex: scipy's inside contraction, halfway from
  // the centroid back towards it.
  optimizer.TellFailed(*reflected);
  const std::optional<Point> contracted = optimizer.Ask();
  ASSERT_TRUE(contracted);
  EXPECT_NEAR((*contracted)[0], 0.3, 1e-15);
  EXPECT_NEAR((*contracted)[1], 0.3, 1e-15);
}

TEST(NelderMead, ACostThatIsNotFiniteCountsAsAFailure) {
  NelderMeadOptimizer failed = UnitSquare();
  NelderMeadOptimizer not_finite = UnitSquare();
  const std::vector<double> costs = {1.0, 2.0, 3.0};
  for (int k = 0; k < 3; ++k) {
    const Point point = *failed.Ask();
    ASSERT_EQ(not_finite.Ask(), point);
    if (k == 1) {
      failed.TellFailed(point);
      not_finite.Tell(point, std::nan(""));
    } else {
      failed.Tell(point, costs[k]);
      not_finite.Tell(point, costs[k]);
    }
  }
  EXPECT_EQ(failed.Ask(), not_finite.Ask());
}

TEST(NelderMead, EveryPointStaysInsideTheBoxWhenTheCostFallsAwayFromIt) {
  NelderMeadOptions options;
  options.lower = {0.2, 0.3, -1.0};
  options.upper = {0.8, 2.5, 1.0};
  options.initial_simplex = {{0.4, 1.0, 0.0}, {0.6, 1.2, 0.1}, {0.5, 2.0, -0.2}, {0.3, 0.8, 0.5}};
  NelderMeadOptimizer optimizer(options);
  // Lower towards the corner (0.8, 0.3, 1.0) and beyond it.
  const std::vector<Point> points =
      RunToEnd(&optimizer, [](const Point& x) { return -3.0 * x[0] + x[1] - 0.5 * x[2]; }, 300);
  // It walks out of the initial simplex, presses against three faces and converges in their corner.
  ASSERT_GT(points.size(), 8u);
  for (const Point& point : points) {
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_GE(point[i], options.lower[i]) << i;
      EXPECT_LE(point[i], options.upper[i]) << i;
    }
  }
  EXPECT_TRUE(optimizer.Converged());
  EXPECT_EQ(optimizer.BestVertex(), (Point{0.8, 0.3, 1.0}));
}

TEST(NelderMead, OnceConvergedAsksReturnNothingForGood) {
  NelderMeadOptimizer optimizer = UnitSquare();
  const std::vector<Point> points = RunToEnd(&optimizer, [](const Point& x) {
    return (x[0] - 0.7) * (x[0] - 0.7) + 2.0 * (x[1] - 0.4) * (x[1] - 0.4);
  }, 1000);
  EXPECT_LT(points.size(), 1000u);
  EXPECT_TRUE(optimizer.Converged());
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(optimizer.Ask().has_value());
  EXPECT_NEAR(optimizer.BestVertex()[0], 0.7, 1e-3);
  EXPECT_NEAR(optimizer.BestVertex()[1], 0.4, 1e-3);
}

TEST(NelderMead, ReplayingTheAskTellHistoryLeavesItInTheSameState) {
  // What the scheduler does after a restart: a fresh optimiser, the recorded asks and tells in order.
  const auto cost = [](const Point& x) { return std::sin(3.0 * x[0]) + (x[1] - 0.3) * (x[1] - 0.3); };
  NelderMeadOptimizer original = UnitSquare();
  std::vector<std::pair<Point, std::optional<double>>> history;
  for (int i = 0; i < 25; ++i) {
    const std::optional<Point> point = original.Ask();
    ASSERT_TRUE(point) << i;
    const std::optional<double> result = i % 7 == 3 ? std::nullopt : std::optional<double>(cost(*point));
    if (result) original.Tell(*point, *result);
    if (!result) original.TellFailed(*point);
    history.push_back({*point, result});
  }
  NelderMeadOptimizer replayed = UnitSquare();
  for (const auto& [point, result] : history) {
    ASSERT_EQ(replayed.Ask(), point);
    if (result) replayed.Tell(point, *result);
    if (!result) replayed.TellFailed(point);
  }
  EXPECT_EQ(replayed.Ask(), original.Ask());
  EXPECT_EQ(replayed.BestVertex(), original.BestVertex());
}

// --- Options and the initial simplex --------------------------------------------------------------

TEST(NelderMeadOptions, RefusesAVertexOutsideTheBoxByItsIndex) {
  const Status status = Options2d({{0.2, 0.2}, {0.6, 1.2}, {0.2, 0.6}}).Validate();
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("initial_simplex[1][1]: must be in [0, 1], got 1.2"), std::string::npos)
      << status.message();
}

TEST(NelderMeadOptions, RefusesTheWrongNumberOfVertices) {
  const Status status = Options2d({{0.2, 0.2}, {0.6, 0.2}}).Validate();
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("d+1 = 3 vertices, got 2"), std::string::npos) << status.message();
}

TEST(NelderMeadOptions, RefusesADegenerateSimplex) {
  const Status status = Options2d({{0.2, 0.2}, {0.5, 0.5}, {0.8, 0.8}}).Validate();
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("initial_simplex[2]: lies in the affine hull"), std::string::npos)
      << status.message();
}

TEST(FirstAffinelyDependentVertex, FindsARepeatedPointAndAPointOnTheLineButNotASpanningSet) {
  const std::vector<double> lower = {0.2, 0.3}, upper = {0.8, 2.5};
  EXPECT_EQ(FirstAffinelyDependentVertex({{0.2, 0.3}, {0.2, 0.3}, {0.8, 2.5}}, lower, upper), 1u);
  EXPECT_EQ(FirstAffinelyDependentVertex({{0.2, 0.3}, {0.5, 1.4}, {0.8, 2.5}}, lower, upper), 2u);
  EXPECT_FALSE(FirstAffinelyDependentVertex({{0.2, 0.3}, {0.5, 1.4}, {0.8, 2.4}}, lower, upper).has_value());
}

StudyConfig NelderMeadStudy() {
  StudyConfig config;
  config.name = "nm";
  config.algorithm = "nelder-mead";
  config.budget = 50;
  ParameterRange duty{"duty", 0.2, 0.8, 13};
  ParameterRange sweep{"sweep_rad", 0.3, 2.5, 12};
  config.space = {duty, sweep};
  return config;
}

TEST(RankPriorGaits, AveragesRepeatsDropsGaitsOutsideTheBoxAndSortsByMeanCost) {
  const PriorData prior = {{{0.5, 1.0}, -3.0}, {{0.3, 2.0}, -2.5}, {{0.5, 1.0}, -1.0},
                           {{0.9, 1.0}, -10.0},  // duty outside the box
                           {{0.7, 0.5}, -1.8},  {{0.6, 0.6}, -1.5}};
  const std::vector<PriorObservation> ranked = RankPriorGaits(prior, NelderMeadStudy().space);
  ASSERT_EQ(ranked.size(), 4u);
  EXPECT_EQ(ranked[0].point, (Point{0.3, 2.0}));
  EXPECT_EQ(ranked[1].point, (Point{0.5, 1.0}));
  EXPECT_DOUBLE_EQ(ranked[1].cost, -2.0);
  EXPECT_EQ(ranked[2].point, (Point{0.7, 0.5}));
  EXPECT_EQ(ranked[3].point, (Point{0.6, 0.6}));
}

TEST(MakeNelderMead, StartsFromTheBestDPlusOnePriorGaitsInRankOrder) {
  StudyConfig config = NelderMeadStudy();
  config.prior_study = "sim";
  const PriorData prior = {{{0.5, 1.0}, -2.0}, {{0.3, 2.0}, -2.5}, {{0.7, 0.5}, -1.8}, {{0.6, 0.6}, -1.5}};
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config, prior);
  ASSERT_TRUE(optimizer.ok()) << optimizer.message();
  EXPECT_EQ((*optimizer)->Ask(), (Point{0.3, 2.0}));
  EXPECT_EQ((*optimizer)->Ask(), (Point{0.5, 1.0}));
  EXPECT_EQ((*optimizer)->Ask(), (Point{0.7, 0.5}));
  EXPECT_FALSE((*optimizer)->Ask().has_value());
}

TEST(MakeNelderMead, SkipsAPriorGaitOnTheLineThroughTheBetterOnes) {
  StudyConfig config = NelderMeadStudy();
  config.prior_study = "sim";
  // The three best lie on one grid row (sweep 1.0): the third would make a flat simplex.
  const PriorData prior = {{{0.3, 1.0}, -3.0}, {{0.4, 1.0}, -2.9}, {{0.5, 1.0}, -2.8}, {{0.4, 1.2}, -2.0}};
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config, prior);
  ASSERT_TRUE(optimizer.ok()) << optimizer.message();
  EXPECT_EQ((*optimizer)->Ask(), (Point{0.3, 1.0}));
  EXPECT_EQ((*optimizer)->Ask(), (Point{0.4, 1.0}));
  EXPECT_EQ((*optimizer)->Ask(), (Point{0.4, 1.2}));
}

TEST(MakeNelderMead, RefusesAPriorWithFewerThanDPlusOneUsableGaits) {
  StudyConfig config = NelderMeadStudy();
  config.prior_study = "sim";
  const PriorData prior = {{{0.3, 1.0}, -3.0}, {{0.3, 1.0}, -2.0}, {{0.5, 1.0}, -2.8}, {{0.95, 1.2}, -9.0}};
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config, prior);
  ASSERT_FALSE(optimizer.ok());
  EXPECT_NE(optimizer.message().find("needs d+1 = 3 affinely independent gaits"), std::string::npos)
      << optimizer.message();
  EXPECT_NE(optimizer.message().find("prior study 'sim' has only 2"), std::string::npos) << optimizer.message();
  EXPECT_NE(optimizer.message().find("algorithm.initial_simplex"), std::string::npos) << optimizer.message();
}

TEST(MakeNelderMead, PrefersTheStudyFilesSimplexOverThePrior) {
  StudyConfig config = NelderMeadStudy();
  config.prior_study = "sim";
  config.nelder_mead.initial_simplex = {{0.25, 0.5}, {0.75, 0.5}, {0.5, 2.0}};
  const PriorData prior = {{{0.5, 1.0}, -2.0}, {{0.3, 2.0}, -2.5}, {{0.7, 0.5}, -1.8}};
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config, prior);
  ASSERT_TRUE(optimizer.ok()) << optimizer.message();
  EXPECT_EQ((*optimizer)->Ask(), (Point{0.25, 0.5}));
}

TEST(MakeNelderMead, RefusesAStudyWithNeitherSimplexNorPrior) {
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(NelderMeadStudy(), {});
  ASSERT_FALSE(optimizer.ok());
  EXPECT_NE(optimizer.message().find("algorithm.initial_simplex: is required when the study has no prior"), std::string::npos)
      << optimizer.message();
}

// --- Through the scheduler ------------------------------------------------------------------------

constexpr std::int64_t kStart_ms = 1'700'000'000'000;

// A simulated robot whose speed peaks at duty 0.55, sweep 1.3 rad; the body bounces the same way for
// every gait, so the cost differs only through the speed.
double SpeedAt(const Point& point) {
  return 0.4 - (point[0] - 0.55) * (point[0] - 0.55) - 0.1 * (point[1] - 1.3) * (point[1] - 1.3);
}

TrialResult ResultFor(const StudyConfig& config, const storage::TrialRow& trial) {
  TrialResult result;
  result.agent_id = trial.agent_id;
  result.trial_id = static_cast<std::uint64_t>(trial.id);
  result.lease_token = trial.lease_token;
  result.study = config.name;
  result.outcome.kind = OutcomeKind::kCompleted;
  const double rate = config.trial.sample_rate_hz;
  const double frequency_hz = config.GaitAt(trial.parameters).frequency_hz;
  const auto count = static_cast<std::size_t>(std::llround(config.trial.duration_s * rate));
  result.outcome.trace.sample_rate_hz = rate;
  for (std::size_t i = 0; i < count; ++i) {
    const double t = static_cast<double>(i) / rate;
    result.outcome.trace.t_s.push_back(t);
    result.outcome.trace.z_m.push_back(0.12 + 0.01 * std::sin(2.0 * std::numbers::pi * frequency_hz * t));
    result.outcome.trace.x_m.push_back(SpeedAt(trial.parameters) * t);
    result.outcome.trace.y_m.push_back(0.0);
  }
  return result;
}

const char* kNelderMeadStudyJson = R"({"name": "nm", "budget": 200,
  "algorithm": {"name": "nelder-mead", "xatol": 0.01, "fatol": 0.0001,
                "initial_simplex": [[0.3, 0.6], [0.7, 0.9], [0.4, 2.2]]},
  "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 13},
            {"name": "sweep_rad", "lower": 0.3, "upper": 2.5, "steps": 12}],
  "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
  "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})";

// A server with an in-memory database holding the study above.
struct Server {
  std::unique_ptr<storage::ServerStore> store;
  std::unique_ptr<Scheduler> scheduler;
};

Server NewServer() {
  Server server;
  Result<std::unique_ptr<storage::ServerStore>> store =
      storage::ServerStore::Open(":memory:", storage::OpenMode::kReadWrite);
  EXPECT_TRUE(store.ok()) << store.message();
  if (!store.ok()) return server;
  server.store = std::move(store).value();
  server.scheduler = std::make_unique<Scheduler>(server.store.get());
  Result<storage::StudyRow> created = server.scheduler->CreateStudy(kNelderMeadStudyJson, kStart_ms);
  EXPECT_TRUE(created.ok()) << created.message();
  return server;
}

// One agent runs trials one after another until the scheduler says something other than run, or
// `limit` trials ran; `request_seq` is its last work request. Returns the last decision.
WorkDecision RunTrials(Scheduler* scheduler, int limit, std::int64_t* request_seq, std::vector<Point>* points) {
  WorkDecision work;
  for (int i = 0; i < limit; ++i) {
    work = scheduler->RequestWork("sim-1", "nm", ++*request_seq, kStart_ms);
    if (work.status != WorkStatus::kRun) return work;
    points->push_back(work.trial->parameters);
    const ResultDecision stored = scheduler->SubmitResult(ResultFor(*work.config, *work.trial), kStart_ms);
    EXPECT_TRUE(stored.accepted) << stored.reason;
  }
  return work;
}

TEST(NelderMeadStudy, SchedulerCompletesTheStudyWhenTheSimplexConvergesBeforeTheBudget) {
  Server server = NewServer();
  ASSERT_TRUE(server.scheduler);
  std::int64_t request_seq = 0;
  std::vector<Point> points;
  const WorkDecision last = RunTrials(server.scheduler.get(), 200, &request_seq, &points);
  EXPECT_EQ(last.status, WorkStatus::kStudyComplete) << last.reason;
  EXPECT_NE(last.reason.find("no more points"), std::string::npos) << last.reason;
  EXPECT_LT(points.size(), 200u);
  EXPECT_NEAR(points.back()[0], 0.55, 0.05);
  EXPECT_NEAR(points.back()[1], 1.3, 0.2);
  Result<std::optional<storage::StudyRow>> row = server.store->FindStudy("nm");
  ASSERT_TRUE(row.ok() && row->has_value());
  EXPECT_EQ((*row)->state, storage::StudyState::kCompleted);
}

TEST(NelderMeadStudy, RestartedSchedulerReplaysTheTrialsAndProposesTheSamePointsAsAnUninterruptedOne) {
  Server interrupted = NewServer();
  Server uninterrupted = NewServer();
  ASSERT_TRUE(interrupted.scheduler && uninterrupted.scheduler);
  std::int64_t interrupted_seq = 0, uninterrupted_seq = 0;
  std::vector<Point> before, after, throughout;
  ASSERT_EQ(RunTrials(interrupted.scheduler.get(), 9, &interrupted_seq, &before).status, WorkStatus::kRun);
  interrupted.scheduler = std::make_unique<Scheduler>(interrupted.store.get());
  ASSERT_TRUE(interrupted.scheduler->Load(kStart_ms).ok());
  RunTrials(interrupted.scheduler.get(), 6, &interrupted_seq, &after);
  RunTrials(uninterrupted.scheduler.get(), 15, &uninterrupted_seq, &throughout);
  ASSERT_EQ(after.size(), 6u);
  ASSERT_EQ(throughout.size(), 15u);
  for (std::size_t i = 0; i < 9; ++i) EXPECT_EQ(before[i], throughout[i]) << i;
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(after[i], throughout[9 + i]) << 9 + i;
}

}  // namespace
}  // namespace gaitopt::server
