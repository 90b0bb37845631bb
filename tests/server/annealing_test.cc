// Tests of simulated annealing (the paper's Algorithm 1 with the corrected Metropolis rule): the
// acceptance rule accepts a worse gait with probability exp(-delta/T) and a better one always, each
// proposal changes one coordinate inside its bounds, the cooling schedule sets the number of
// proposals, the initial gait comes from the prior or the seed, and a replay gives the same proposals.
#include "server/annealing.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace gaitopt::server {
namespace {

// The paper's gait box: duty, sweep_rad, offset_rad.
AnnealingOptions GaitBox(std::uint64_t seed) {
  AnnealingOptions options;
  options.lower = {0.2, 0.3, -1.0};
  options.upper = {0.8, 2.5, 1.0};
  options.seed = seed;
  return options;
}

// Which coordinates of `proposal` differ from `current`.
std::vector<std::size_t> ChangedCoordinates(const Point& current, const Point& proposal) {
  std::vector<std::size_t> changed;
  for (std::size_t i = 0; i < current.size(); ++i)
    if (proposal[i] != current[i]) changed.push_back(i);
  return changed;
}

// Whether the first proposal (told cost_new) of a fresh optimiser at temperature t0 (the initial gait
// told cost_old) is accepted.
bool FirstProposalAccepted(std::uint64_t seed, double t0, double cost_old, double cost_new) {
  AnnealingOptions options = GaitBox(seed);
  options.t0 = t0;
  options.t_min = t0 / 2.0;
  AnnealingOptimizer optimizer(options);
  const Point initial = *optimizer.Ask();
  optimizer.Tell(initial, cost_old);
  const Point proposal = *optimizer.Ask();
  optimizer.Tell(proposal, cost_new);
  return optimizer.Current() == proposal;
}

// --- The acceptance rule -------------------------------------------------------------------------

TEST(AnnealingAcceptance, AWorseGaitIsAcceptedWithProbabilityExpMinusDeltaOverT) {
  constexpr int kTrials = 20000;
  struct Case {
    double delta, temperature;
  };
  for (const Case c : {Case{0.5, 1.0}, Case{0.1, 0.2}, Case{1.0, 0.4}, Case{0.02, 1.0}}) {
    int accepted = 0;
    for (int seed = 1; seed <= kTrials; ++seed)
      accepted += FirstProposalAccepted(static_cast<std::uint64_t>(seed), c.temperature, -1.0, -1.0 + c.delta) ? 1 : 0;
    const double expected = std::exp(-c.delta / c.temperature);
    const double frequency = static_cast<double>(accepted) / kTrials;
    // 4.5 binomial standard deviations: a correct rule fails this about once in 150 000 cases, the
    // paper's inverted rule (frequency 1 - p) and no rule at all (0 or 1) fail it every time.
    const double bound = 4.5 * std::sqrt(expected * (1.0 - expected) / kTrials);
    EXPECT_NEAR(frequency, expected, bound) << "delta " << c.delta << " T " << c.temperature;
  }
}

TEST(AnnealingAcceptance, ABetterOrEqualGaitIsAlwaysAccepted) {
  for (int seed = 1; seed <= 2000; ++seed) {
    EXPECT_TRUE(FirstProposalAccepted(static_cast<std::uint64_t>(seed), 1.0, -1.0, -1.3)) << seed;
    EXPECT_TRUE(FirstProposalAccepted(static_cast<std::uint64_t>(seed), 0.06, -1.0, -1.0 - 1e-12)) << seed;
    EXPECT_TRUE(FirstProposalAccepted(static_cast<std::uint64_t>(seed), 0.06, -1.0, -1.0)) << seed;
  }
}

TEST(AnnealingAcceptance, AMuchWorseGaitAtLowTemperatureIsNeverAccepted) {
  for (int seed = 1; seed <= 2000; ++seed)
    EXPECT_FALSE(FirstProposalAccepted(static_cast<std::uint64_t>(seed), 0.06, -1.0, 2.0)) << seed;
}

TEST(AnnealingAcceptance, AcceptedGaitBecomesCurrentWithItsCostAndARejectedOneChangesNothing) {
  AnnealingOptimizer optimizer(GaitBox(3));
  const Point initial = *optimizer.Ask();
  optimizer.Tell(initial, -1.0);
  EXPECT_EQ(optimizer.CurrentCost(), -1.0);
  const Point better = *optimizer.Ask();
  optimizer.Tell(better, -2.0);
  EXPECT_EQ(optimizer.Current(), better);
  EXPECT_EQ(optimizer.CurrentCost(), -2.0);
  const Point failed = *optimizer.Ask();
  optimizer.TellFailed(failed);  // a failed trial is never accepted
  EXPECT_EQ(optimizer.Current(), better);
  EXPECT_EQ(optimizer.CurrentCost(), -2.0);
}

TEST(AnnealingAcceptance, AfterAFailedInitialGaitTheFirstMeasuredProposalIsAccepted) {
  AnnealingOptimizer optimizer(GaitBox(4));
  optimizer.TellFailed(*optimizer.Ask());
  EXPECT_FALSE(optimizer.CurrentCost().has_value());
  const Point proposal = *optimizer.Ask();
  optimizer.Tell(proposal, 5.0);
  EXPECT_EQ(optimizer.Current(), proposal);
  EXPECT_EQ(optimizer.CurrentCost(), 5.0);
}

TEST(AnnealingObserve, AnObservedGaitBecomesCurrentOnlyWhenItCostsLess) {
  AnnealingOptimizer optimizer(GaitBox(5));
  const Point initial = *optimizer.Ask();
  optimizer.Observe({0.5, 1.0, 0.0}, -3.0);  // while the initial gait is out: waits for it
  EXPECT_EQ(optimizer.Current(), initial);
  optimizer.Tell(initial, -1.0);
  EXPECT_EQ(optimizer.Current(), (Point{0.5, 1.0, 0.0}));
  EXPECT_EQ(optimizer.CurrentCost(), -3.0);
  const double temperature = optimizer.Temperature();
  optimizer.Observe({0.6, 1.1, 0.1}, -2.0);  // worse than the current one
  EXPECT_EQ(optimizer.Current(), (Point{0.5, 1.0, 0.0}));
  EXPECT_EQ(optimizer.Temperature(), temperature);
  // The next proposal is drawn around the observed gait: one coordinate redrawn.
  EXPECT_EQ(ChangedCoordinates(optimizer.Current(), *optimizer.Ask()).size(), 1u);
}

TEST(AnnealingObserve, AGaitObservedBeforeTheFirstAskStandsInForTheInitialGait) {
  AnnealingOptimizer optimizer(GaitBox(6));
  optimizer.Observe({0.4, 2.0, -0.5}, 7.0);
  EXPECT_EQ(optimizer.Current(), (Point{0.4, 2.0, -0.5}));
  EXPECT_EQ(optimizer.CurrentCost(), 7.0);
  EXPECT_EQ(ChangedCoordinates(optimizer.Current(), *optimizer.Ask()).size(), 1u);
}

// --- Proposals -------------------------------------------------------------------------------------

TEST(AnnealingProposals, EachRedrawsExactlyOneCoordinateInsideItsBoundsChosenUniformly) {
  const AnnealingOptions options = GaitBox(11);
  std::vector<int> chosen(3, 0);
  int proposals = 0;
  for (std::uint64_t run = 0; run < 200; ++run) {
    AnnealingOptions seeded = options;
    seeded.seed = run;
    AnnealingOptimizer optimizer(seeded);
    optimizer.Tell(*optimizer.Ask(), 0.0);
    while (std::optional<Point> proposal = optimizer.Ask()) {
      const Point current = optimizer.Current();
      const std::vector<std::size_t> changed = ChangedCoordinates(current, *proposal);
      ASSERT_EQ(changed.size(), 1u) << "run " << run;
      ++chosen[changed[0]];
      ++proposals;
      for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_GE((*proposal)[i], options.lower[i]);
        EXPECT_LE((*proposal)[i], options.upper[i]);
      }
      optimizer.Tell(*proposal, std::sin(7.0 * (*proposal)[0]) + (*proposal)[1] * (*proposal)[2]);
    }
  }
  // 200 runs x 22 proposals; each coordinate about a third of them (4.5 standard deviations).
  ASSERT_EQ(proposals, 200 * 22);
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(chosen[i], proposals / 3.0, 4.5 * std::sqrt(proposals * (1.0 / 3.0) * (2.0 / 3.0))) << i;
}

TEST(AnnealingProposals, RedrawnValuesSpreadOverTheWholeRange) {
  AnnealingOptions options = GaitBox(5);
  options.lower = {0.2};
  options.upper = {0.8};
  options.t_min = 1e-6;
  options.cooling = 0.999;  // thousands of proposals from one run
  AnnealingOptimizer optimizer(options);
  optimizer.Tell(*optimizer.Ask(), 0.0);
  int count = 0, below_middle = 0;
  double lowest = 1.0, highest = 0.0;
  while (std::optional<Point> proposal = optimizer.Ask()) {
    const double duty = (*proposal)[0];
    lowest = std::min(lowest, duty);
    highest = std::max(highest, duty);
    below_middle += duty < 0.5 ? 1 : 0;
    ++count;
    optimizer.Tell(*proposal, 0.0);
  }
  ASSERT_GT(count, 10000);
  EXPECT_LT(lowest, 0.201);
  EXPECT_GT(highest, 0.799);
  EXPECT_NEAR(static_cast<double>(below_middle) / count, 0.5, 0.02);
}

TEST(AnnealingProposals, WaitsForTheCostOfThePointThatIsOut) {
  AnnealingOptimizer optimizer(GaitBox(6));
  const Point initial = *optimizer.Ask();
  EXPECT_FALSE(optimizer.Ask().has_value());
  optimizer.Tell(initial, 1.0);
  const Point proposal = *optimizer.Ask();
  EXPECT_FALSE(optimizer.Ask().has_value());
  optimizer.Tell({0.5, 0.5, 0.5}, -100.0);  // not the point that is out: ignored
  EXPECT_FALSE(optimizer.Ask().has_value());
  EXPECT_EQ(optimizer.Current(), initial);
  optimizer.Tell(proposal, 2.0);
  EXPECT_TRUE(optimizer.Ask().has_value());
}

// --- Cooling -------------------------------------------------------------------------------------

TEST(AnnealingCooling, NumberOfProposalsIsCeilLogTminOverT0OverLogCooling) {
  struct Schedule {
    double t0, t_min, cooling;
  };
  for (const Schedule s : {Schedule{1.0, 0.05, 0.87}, Schedule{2.0, 0.1, 0.5}, Schedule{1.0, 0.3, 0.95},
                           Schedule{10.0, 0.001, 0.8}, Schedule{1.0, 0.9, 0.5}}) {
    AnnealingOptions options = GaitBox(9);
    options.t0 = s.t0;
    options.t_min = s.t_min;
    options.cooling = s.cooling;
    AnnealingOptimizer optimizer(options);
    optimizer.Tell(*optimizer.Ask(), 0.0);
    int proposals = 0;
    double temperature = s.t0;
    while (std::optional<Point> proposal = optimizer.Ask()) {
      EXPECT_DOUBLE_EQ(optimizer.Temperature(), temperature) << "proposal " << proposals;
      optimizer.Tell(*proposal, 1.0);
      temperature *= s.cooling;
      ++proposals;
    }
    const int expected = static_cast<int>(std::ceil(std::log(s.t_min / s.t0) / std::log(s.cooling)));
    EXPECT_EQ(proposals, expected) << s.t0 << " " << s.t_min << " " << s.cooling;
    EXPECT_TRUE(optimizer.Cooled());
    EXPECT_FALSE(optimizer.Ask().has_value());
  }
}

TEST(AnnealingCooling, ThePapersScheduleGivesTwentyTwoProposals) {
  AnnealingOptimizer optimizer(GaitBox(1));  // T0 = 1, Tmin = 0.05, cooling 0.87
  optimizer.Tell(*optimizer.Ask(), 0.0);
  int proposals = 0;
  while (std::optional<Point> proposal = optimizer.Ask()) {
    optimizer.TellFailed(*proposal);  // failed trials cool the temperature too
    ++proposals;
  }
  EXPECT_EQ(proposals, 22);
}

// --- Initial gait and replay -----------------------------------------------------------------------

TEST(AnnealingInitialGait, RandomInitialGaitIsInsideTheBoxAndFollowsTheSeed) {
  const Point a = *AnnealingOptimizer(GaitBox(21)).Ask();
  const Point b = *AnnealingOptimizer(GaitBox(21)).Ask();
  const Point c = *AnnealingOptimizer(GaitBox(22)).Ask();
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  const AnnealingOptions box = GaitBox(0);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_GE(a[i], box.lower[i]);
    EXPECT_LT(a[i], box.upper[i]);
  }
}

StudyConfig AnnealingStudy() {
  StudyConfig config;
  config.name = "sa";
  config.algorithm = "annealing";
  config.seed = 5;
  config.budget = 20;
  config.space = {ParameterRange{"duty", 0.2, 0.8, 13}, ParameterRange{"sweep_rad", 0.3, 2.5, 12}};
  return config;
}

TEST(MakeAnnealing, StartsFromThePriorsBestGaitByMeanCostInsideTheBox) {
  StudyConfig config = AnnealingStudy();
  config.prior_study = "sim";  // initial "" means "prior" with a prior
  const PriorData prior = {{{0.5, 1.0}, -3.0}, {{0.5, 1.0}, -1.0}, {{0.3, 2.0}, -2.5}, {{0.9, 1.0}, -9.0}};
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config, prior);
  ASSERT_TRUE(optimizer.ok()) << optimizer.message();
  EXPECT_EQ((*optimizer)->Ask(), (Point{0.3, 2.0}));  // (0.9, 1.0) lies outside the duty range
}

TEST(MakeAnnealing, RandomInitialGaitIgnoresThePrior) {
  StudyConfig config = AnnealingStudy();
  config.prior_study = "sim";
  config.annealing.initial = "random";
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config, {{{0.3, 2.0}, -2.5}});
  ASSERT_TRUE(optimizer.ok()) << optimizer.message();
  EXPECT_EQ((*optimizer)->Ask(), AnnealingOptimizer([] {
              AnnealingOptions options;
              options.lower = {0.2, 0.3};
              options.upper = {0.8, 2.5};
              options.seed = 5;
              return options;
            }()).Ask());
}

TEST(MakeAnnealing, RefusesAPriorInitialGaitWhenThePriorHasNoneInsideTheBox) {
  StudyConfig config = AnnealingStudy();
  config.prior_study = "sim";
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config, {{{0.9, 1.0}, -9.0}});
  ASSERT_FALSE(optimizer.ok());
  EXPECT_NE(optimizer.message().find("prior study 'sim' has no completed trial inside the box"), std::string::npos)
      << optimizer.message();
}

TEST(MakeAnnealing, RefusesAScheduleThatNeverRuns) {
  StudyConfig config = AnnealingStudy();
  config.annealing.t_min = 2.0;
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(config, {});
  ASSERT_FALSE(optimizer.ok());
  EXPECT_NE(optimizer.message().find("study: algorithm.t_min: must be in (0, 1), got 2"), std::string::npos)
      << optimizer.message();
}

TEST(AnnealingReplay, SameSeedAndTellsGiveTheSameProposals) {
  const auto cost = [](const Point& x) { return std::cos(5.0 * x[0]) - 0.3 * x[1] + x[2] * x[2]; };
  std::vector<std::pair<Point, std::optional<double>>> history;
  AnnealingOptimizer original(GaitBox(77));
  for (int i = 0; std::optional<Point> point = original.Ask(); ++i) {
    const std::optional<double> result = i % 5 == 2 ? std::nullopt : std::optional<double>(cost(*point));
    if (result) original.Tell(*point, *result);
    if (!result) original.TellFailed(*point);
    history.push_back({*point, result});
  }
  ASSERT_EQ(history.size(), 23u);
  AnnealingOptimizer replayed(GaitBox(77));
  for (const auto& [point, result] : history) {
    ASSERT_EQ(replayed.Ask(), point);
    if (result) replayed.Tell(point, *result);
    if (!result) replayed.TellFailed(point);
  }
  EXPECT_EQ(replayed.Current(), original.Current());
  EXPECT_EQ(replayed.CurrentCost(), original.CurrentCost());
  EXPECT_FALSE(replayed.Ask().has_value());
}

TEST(AnnealingReplay, DifferentSeedsGiveDifferentProposals) {
  AnnealingOptimizer a(GaitBox(1)), b(GaitBox(2));
  a.Tell(*a.Ask(), 0.0);
  b.Tell(*b.Ask(), 0.0);
  EXPECT_NE(a.Ask(), b.Ask());
}

}  // namespace
}  // namespace gaitopt::server
