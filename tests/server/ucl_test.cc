// Tests of the ucl optimiser (server/ucl.h): the UCL index against an independent GP solve and
// UclQuantile, pending arms, failures, prior summaries, the softmax policy, refits, the study settings,
// and, at scheduler level, snapshots and a restart mid-study on database files.
#include "server/ucl.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <algorithm>
#include <chrono>
#include <cstring>
#include <set>
#include <thread>
#include <string>
#include <unistd.h>
#include <vector>

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>

#include "query/control.h"
#include "server/scheduler.h"
#include "server/ucl_index.h"

namespace gaitopt::server {
namespace {

using nlohmann::json;

constexpr std::int64_t kStart_ms = 1'700'000'000'000;

// A 5 x 4 grid over duty and sweep: 20 arms.
json UclStudy(const std::string& name = "ucl", const std::string& prior = "") {
  json study = json::parse(R"({"algorithm": {"name": "ucl", "seed": 7}, "budget": 12,
    "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 5},
              {"name": "sweep_rad", "lower": 0.5, "upper": 2.0, "steps": 4}],
    "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
    "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})");
  study["name"] = name;
  if (!prior.empty()) study["prior"] = {{"study", prior}};
  return study;
}

StudyConfig MustParse(const json& study) {
  Result<StudyConfig> config = ParseStudy(study.dump());
  EXPECT_TRUE(config.ok()) << config.message();
  return config.ok() ? *config : StudyConfig{};
}

std::unique_ptr<UclOptimizer> MustCreate(const StudyConfig& config, const PriorData& prior = {}) {
  Result<std::unique_ptr<UclOptimizer>> optimizer = UclOptimizer::Create(config, prior);
  EXPECT_TRUE(optimizer.ok()) << optimizer.message();
  return optimizer.ok() ? std::move(optimizer).value() : nullptr;
}

// A smooth cost landscape with its best gait at duty 0.5, sweep 1.5 rad.
double CostAt(const Point& point) {
  return -(10.0 - 20.0 * (point[0] - 0.5) * (point[0] - 0.5) - 3.0 * (point[1] - 1.5) * (point[1] - 1.5));
}

// Every arm of the 5 x 4 grid, each `repeats` times, with CostAt plus a per-run offset.
PriorData GridPrior(int repeats) {
  PriorData prior;
  const ArmGrid grid(MustParse(UclStudy()).space);
  for (int arm = 0; arm < grid.arms(); ++arm)
    for (int k = 0; k < repeats; ++k) prior.push_back({grid.PointOf(arm), CostAt(grid.PointOf(arm)) + 0.1 * k});
  return prior;
}

// --- The index and the proposals -----------------------------------------------------------------------

// Q = mu + exploration * UclHorizonWeight(t, horizon) * PhiInverse(1 - 1/(K t)) * sigma, for the defaults
// (the paper's index without a prior), pure exploitation, and horizons that weigh step 5 by 1/2 and by 0.
struct IndexCase {
  std::optional<double> exploration;
  std::optional<int> horizon;
};
class UclIndexTest : public ::testing::TestWithParam<IndexCase> {};

TEST_P(UclIndexTest, AskAtStepTIsTheArgmaxOfMeanPlusSdTimesTheQuantileOfAnIndependentSolve) {
  json study = UclStudy();
  study["algorithm"]["initial_design"] = 0;
  study["algorithm"]["refit_every"] = 0;
  if (GetParam().exploration) study["algorithm"]["exploration"] = *GetParam().exploration;
  if (GetParam().horizon) study["algorithm"]["horizon"] = *GetParam().horizon;
  const StudyConfig config = MustParse(study);
  const double exploration = GetParam().exploration.value_or(UclSettings{}.exploration);
  const int horizon = GetParam().horizon.value_or(0);
  ASSERT_EQ(config.ucl.exploration, exploration);
  ASSERT_EQ(config.ucl.horizon, horizon);
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config);
  ASSERT_TRUE(ucl);
  const ArmGrid grid(config.space);
  // Four trials asked and told one at a time, none pending.
  std::vector<double> rewards;
  std::vector<int> arms;
  for (int i = 0; i < 4; ++i) {
    const Point point = ucl->Ask().value();
    ucl->Tell(point, CostAt(point));
    rewards.push_back(-CostAt(point));
    arms.push_back(grid.NearestArm(point).value());
  }
  ASSERT_TRUE(ucl->pending().empty());
  // Without a prior: standardised by every reward so far (mean, sample sd).
  const double mean = (rewards[0] + rewards[1] + rewards[2] + rewards[3]) / 4.0;
  double squares = 0.0;
  for (int i = 0; i < 4; ++i) squares += (rewards[i] - mean) * (rewards[i] - mean);
  const double sd = std::sqrt(squares / 3.0);
  EXPECT_NEAR(ucl->reward_mean(), mean, 1e-12);
  EXPECT_NEAR(ucl->reward_sd(), sd, 1e-12);
  const Eigen::MatrixXd rows = grid.ScaledRows();
  Eigen::MatrixXd x(4, 2);
  Eigen::VectorXd y(4);
  for (int i = 0; i < 4; ++i) {
    x.row(i) = rows.row(arms[i]);
    y(i) = (rewards[i] - mean) / sd;
  }
  gp::MaternHyper hyper;
  hyper.length_scales = Eigen::VectorXd::Constant(2, kUclLengthScale);
  hyper.signal_variance = 1.0;
  hyper.noise_variance = kUclRobotNoiseVariance;
  Result<gp::Prediction> reference = gp::Predict(x, y, Eigen::VectorXd::Ones(4), hyper, rows);
  ASSERT_TRUE(reference.ok()) << reference.message();
  const int t = 5;
  ASSERT_EQ(ucl->ask_count() + 1, t);
  const double weight = horizon == 8 ? 0.5 : horizon == 4 ? 0.0 : 1.0;  // (H - t + 1) / H, at least 0
  ASSERT_EQ(UclHorizonWeight(t, horizon), weight);
  const Eigen::VectorXd q = reference->mean + exploration * weight * UclQuantile(t) * reference->variance.cwiseSqrt();
  const Eigen::VectorXd index = ucl->Index(t);
  int expected = 0;
  for (int arm = 0; arm < grid.arms(); ++arm) {
    EXPECT_NEAR(index(arm), q(arm), 1e-9) << arm;
    if (q(arm) > q(expected)) expected = arm;
  }
  const std::optional<Point> next = ucl->Ask();
  ASSERT_TRUE(next.has_value());
  EXPECT_EQ(*next, grid.PointOf(expected));
}

INSTANTIATE_TEST_SUITE_P(ExplorationAndHorizon, UclIndexTest,
                         ::testing::Values(IndexCase{std::nullopt, std::nullopt}, IndexCase{1.0, 0}, IndexCase{0.0, 0},
                                           IndexCase{0.5, 8}, IndexCase{1.0, 4}));

TEST(UclIndex, EightSimultaneousAsksGetEightDifferentArms) {
  std::unique_ptr<UclOptimizer> ucl = MustCreate(MustParse(UclStudy("ucl", "sim")), GridPrior(1));
  ASSERT_TRUE(ucl);
  std::set<Point> points;
  for (int i = 0; i < 8; ++i) points.insert(ucl->Ask().value());
  EXPECT_EQ(points.size(), 8u);
  EXPECT_EQ(ucl->pending().size(), 8u);
}

TEST(UclIndex, TellReleasesThePendingArmAndTellFailedReleasesItWithoutAnObservation) {
  json study = UclStudy();
  study["algorithm"]["failed_arms"] = "retry";  // a failure only frees the arm
  const StudyConfig config = MustParse(study);
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config);
  ASSERT_TRUE(ucl);
  const Point first = ucl->Ask().value();
  // No prior: the study starts with its space-filling design.
  const ArmGrid grid(config.space);
  EXPECT_EQ(first, grid.PointOf(SpaceFillingArms(grid, config.ucl.initial_design, config.seed).front()));
  ucl->TellFailed(first);
  EXPECT_TRUE(ucl->pending().empty());
  EXPECT_EQ(ucl->posterior().observation_count(), 0);
  EXPECT_EQ(ucl->Ask().value(), first);  // released: the design's first arm is free again
  const Point other = ucl->Ask().value();
  EXPECT_NE(other, first);  // the first is pending again
  ucl->Tell(other, -3.0);
  EXPECT_EQ(ucl->pending().size(), 1u);
  EXPECT_EQ(ucl->posterior().observation_count(), 1);
}

// failed_arms "exclude" (the default): the prior's best arm, the unique argmax, fails and is not proposed
// again while another arm can be, not even when every other arm is pending (one is then asked twice); a
// result at it brings it
// back. With "retry" the same failure only frees it: it is proposed again before every other arm is out.
TEST(UclFailedArms, AnArmThatFailedMoreThanItRanIsNotProposedAgain) {
  for (const std::string mode : {"exclude", "retry"}) {
    SCOPED_TRACE(mode);
    json study = UclStudy("ucl", "sim");
    study["algorithm"]["failed_arms"] = mode;
    const StudyConfig config = MustParse(study);
    EXPECT_EQ(config.ucl.failed_arms, mode);
    std::unique_ptr<UclOptimizer> ucl = MustCreate(config, GridPrior(1));
    ASSERT_TRUE(ucl);
    const ArmGrid grid(config.space);
    const Point best = ucl->Ask().value();
    const int best_arm = grid.NearestArm(best).value();
    EXPECT_EQ(best, grid.PointOf(grid.ArmOf({2, 2})));  // the prior's best: duty 0.5, sweep 1.5
    ucl->TellFailed(best);
    EXPECT_EQ(ucl->Excluded(best_arm), mode == "exclude");
    std::set<Point> asked;
    for (int i = 1; i < grid.arms(); ++i) asked.insert(ucl->Ask().value());  // distinct arms, all pending
    EXPECT_EQ(asked.size(), static_cast<std::size_t>(grid.arms() - 1));
    EXPECT_EQ(asked.contains(best), mode == "retry");
    if (mode == "retry") continue;
    EXPECT_NE(ucl->Ask().value(), best);  // nothing else is free: a pending arm again, not the failed one
    ucl->Observe(best, CostAt(best));     // it ran after all (a hand-entered result): one of each
    EXPECT_FALSE(ucl->Excluded(best_arm));
  }
}

TEST(UclIndex, AnObservedGaitConditionsThePosteriorAndReleasesNoPendingArm) {
  const StudyConfig config = MustParse(UclStudy());
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config);
  ASSERT_TRUE(ucl);
  const Point asked = ucl->Ask().value();
  const ArmGrid grid(config.space);
  const int arm = grid.NearestArm(asked).value();
  const double sd_before = ucl->posterior().stddev()(arm);
  ucl->Observe(asked, -5.0);  // the same gait, measured by hand: it does not answer the trial that is out
  EXPECT_EQ(ucl->pending(), std::vector<int>{arm});
  EXPECT_EQ(ucl->posterior().observation_count(), 1);
  EXPECT_EQ(ucl->reward_mean(), 5.0);
  EXPECT_LT(ucl->posterior().stddev()(arm), sd_before);
  ucl->Observe(grid.PointOf((arm + 7) % grid.arms()), -1.0);
  EXPECT_EQ(ucl->posterior().observation_count(), 2);
  ucl->Observe(asked, std::nan(""));  // nothing measured: nothing observed
  EXPECT_EQ(ucl->posterior().observation_count(), 2);
  ucl->Tell(asked, -4.0);
  EXPECT_TRUE(ucl->pending().empty());
  EXPECT_EQ(ucl->posterior().observation_count(), 3);
}

TEST(UclIndex, ANonFiniteCostCountsAsAFailure) {
  std::unique_ptr<UclOptimizer> ucl = MustCreate(MustParse(UclStudy()));
  ASSERT_TRUE(ucl);
  const Point point = ucl->Ask().value();
  ucl->Tell(point, std::nan(""));
  EXPECT_TRUE(ucl->pending().empty());
  EXPECT_EQ(ucl->posterior().observation_count(), 0);
}

TEST(UclIndex, SoftmaxIsReproducibleForASeedAndDiffersAcrossSeeds) {
  auto run = [](std::uint64_t seed) {
    json study = UclStudy("ucl", "sim");
    study["algorithm"]["seed"] = seed;
    study["algorithm"]["policy"] = "softmax";
    study["algorithm"]["temperature"] = 2.0;
    std::unique_ptr<UclOptimizer> ucl = MustCreate(MustParse(study), GridPrior(1));
    std::vector<Point> points;
    for (int i = 0; ucl && i < 12; ++i) {
      points.push_back(ucl->Ask().value());
      ucl->Tell(points.back(), CostAt(points.back()));
    }
    return points;
  };
  const std::vector<Point> first = run(3);
  ASSERT_EQ(first.size(), 12u);
  EXPECT_EQ(run(3), first);
  EXPECT_NE(run(4), first);
  // At this temperature the draws are not all the argmax's choices.
  std::unique_ptr<UclOptimizer> argmax = MustCreate(MustParse(UclStudy("ucl", "sim")), GridPrior(1));
  std::vector<Point> greedy;
  for (int i = 0; argmax && i < 12; ++i) {
    greedy.push_back(argmax->Ask().value());
    argmax->Tell(greedy.back(), CostAt(greedy.back()));
  }
  EXPECT_NE(greedy, first);
}

TEST(UclIndex, WithAPriorTheFirstAskIsTheArmWithTheLargestPriorIndex) {
  std::unique_ptr<UclOptimizer> ucl = MustCreate(MustParse(UclStudy("ucl", "sim")), GridPrior(2));
  ASSERT_TRUE(ucl);
  const Point first = ucl->Ask().value();
  // The landscape's best gait (duty 0.5, sweep 1.5) is an arm; the prior makes it the first proposal.
  EXPECT_DOUBLE_EQ(first[0], 0.5);
  EXPECT_DOUBLE_EQ(first[1], 1.5);
}

TEST(UclRefit, ByDefaultEveryObservationFromTheMinimumOnIsRefitted) {
  const StudyConfig config = MustParse(UclStudy());
  ASSERT_EQ(config.ucl.refit_every, 1);
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config);
  ASSERT_TRUE(ucl);
  const int minimum = UclMinimumFitObservations(2);
  for (int i = 0; i < minimum - 1; ++i) {
    const Point point = ucl->Ask().value();
    ucl->Tell(point, CostAt(point));
  }
  EXPECT_EQ(json::parse(ucl->HyperparametersJson()).at("source"), "default");
  EXPECT_EQ(ucl->fits(), 0);
  for (int i = minimum - 1; i < minimum + 1; ++i) {
    const Point point = ucl->Ask().value();
    ucl->Tell(point, CostAt(point));
  }
  const json hyper = json::parse(ucl->HyperparametersJson());
  EXPECT_EQ(hyper.at("source"), "refit after " + std::to_string(minimum + 1) + " observations");
  EXPECT_EQ(ucl->fits(), 2);
  EXPECT_NE(hyper.at("length_scales").at("duty").get<double>(), kUclLengthScale);
  // Inside the bounds of every fit, the noise at or above the floor.
  EXPECT_LE(hyper.at("length_scales").at("duty").get<double>(), kUclMaxLengthScale);
  EXPECT_GE(hyper.at("noise_variance").get<double>(), hyper.at("noise_floor").get<double>());
}

TEST(UclRefit, RefitEveryKRefitsAfterEveryKthObservationOnly) {
  json study = UclStudy();
  study["algorithm"]["refit_every"] = 4;
  std::unique_ptr<UclOptimizer> ucl = MustCreate(MustParse(study));
  ASSERT_TRUE(ucl);
  for (int i = 0; i < 9; ++i) {
    const Point point = ucl->Ask().value();
    ucl->Tell(point, CostAt(point));
  }
  EXPECT_EQ(ucl->fits(), 1);  // at 8: 4 is below the minimum of 6
  EXPECT_EQ(json::parse(ucl->HyperparametersJson()).at("source"), "refit after 8 observations");
}

// --- Background model updates ---------------------------------------------------------------------------

bool SameBits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && std::equal(a.data(), a.data() + a.size(), b.data(),
                                            [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; });
}

// Installed as soon as each tell makes it due, a background update is the update the tell makes inline:
// the same asks, fits and index, bit for bit, with and without a prior.
TEST(UclBackground, InstalledRightAfterEachTellItIsTheInlineModel) {
  for (const bool with_prior : {false, true}) {
    const StudyConfig config = MustParse(UclStudy());
    const PriorData prior = with_prior ? GridPrior(2) : PriorData{};
    std::unique_ptr<UclOptimizer> inline_model = MustCreate(config, prior);
    std::unique_ptr<UclOptimizer> background = MustCreate(config, prior);
    ASSERT_TRUE(inline_model && background);
    background->SetBackgroundModel(true);
    int jobs = 0;
    for (int t = 0; t < 11; ++t) {
      const Point point = inline_model->Ask().value();
      ASSERT_EQ(background->Ask().value(), point) << "ask " << t << (with_prior ? " with a prior" : "");
      inline_model->Tell(point, CostAt(point));
      background->Tell(point, CostAt(point));
      if (std::optional<ModelJob> job = background->TakeModelJob()) {
        ++jobs;
        EXPECT_FALSE(background->TakeModelJob()) << "one job out at a time";
        background->InstallModel(job->version, job->work());
      }
      ASSERT_TRUE(SameBits(inline_model->Index(t + 2), background->Index(t + 2))) << "after tell " << t;
    }
    EXPECT_EQ(background->fits(), inline_model->fits());
    EXPECT_GT(background->fits(), 0);
    EXPECT_EQ(jobs, with_prior ? 11 - UclMinimumFitObservations(2) + 1 : 11);
  }
}

// A ucl optimiser over UclStudy() with a 2-D grid prior, updating its model in the background.
std::unique_ptr<UclOptimizer> BackgroundUcl() {
  std::unique_ptr<UclOptimizer> ucl = MustCreate(MustParse(UclStudy()), GridPrior(2));
  if (ucl) ucl->SetBackgroundModel(true);
  return ucl;
}

// One trial: the next proposal, told its cost.
Point AskAndTell(UclOptimizer* ucl) {
  const Point point = ucl->Ask().value();
  ucl->Tell(point, CostAt(point));
  return point;
}

// While an update is computed (on another thread), tells condition the model the optimiser has and asks
// are answered from it; when it is installed, the tells made meanwhile are conditioned on again. A replay
// that installs the same version at the same place ends in the same state, bit for bit.
TEST(UclBackground, AnUpdateInstalledLaterIsReplayedExactlyWhereItWasInstalled) {
  std::unique_ptr<UclOptimizer> live = BackgroundUcl(), replay = BackgroundUcl();
  ASSERT_TRUE(live && replay);
  const auto step = AskAndTell;
  const int minimum = UclMinimumFitObservations(2);
  for (int t = 0; t < minimum; ++t) ASSERT_EQ(step(live.get()), step(replay.get()));
  std::optional<ModelJob> job = live->TakeModelJob();
  ASSERT_TRUE(job);
  EXPECT_EQ(job->version, minimum);
  std::unique_ptr<ModelUpdate> update;
  std::thread worker([&] { update = job->work(); });
  // Meanwhile: three more trials on the model the optimiser has, no refit yet.
  for (int t = 0; t < 3; ++t) ASSERT_EQ(step(live.get()), step(replay.get()));
  const Point out = live->Ask().value();  // one pending when the update lands
  ASSERT_EQ(replay->Ask().value(), out);
  EXPECT_EQ(live->fits(), 0);
  worker.join();
  // However many of those the worker's catch-up saw, its plan lets the replay do the same.
  const std::string plan = update->Plan();
  live->InstallModel(job->version, std::move(update));
  replay->ReplayModelUpdate(minimum, plan);
  EXPECT_EQ(live->fits(), 1);
  EXPECT_EQ(live->model_version(), minimum);
  EXPECT_EQ(live->posterior().observation_count(), minimum + 3);
  ASSERT_TRUE(SameBits(live->Index(minimum + 5), replay->Index(minimum + 5)));
  live->Tell(out, CostAt(out));
  replay->Tell(out, CostAt(out));
  for (int t = 0; t < 3; ++t) EXPECT_EQ(step(live.get()), step(replay.get()));
  // The next update is due for everything told since.
  std::optional<ModelJob> next = live->TakeModelJob();
  ASSERT_TRUE(next);
  EXPECT_EQ(next->version, minimum + 7);
  live->DropModelJob();
  EXPECT_TRUE(live->TakeModelJob());
}

// The worker catches the update up on what was told and asked while it ran (the covariance columns of
// those arms and of the pending ones first, then the observations), so installing it on the loop has
// nothing left to condition on; its plan says what it did, and a replay from that plan is bit for bit the
// live state.
TEST(UclBackground, TheWorkerCatchesTheUpdateUpAndItsPlanReplaysIt) {
  std::unique_ptr<UclOptimizer> live = BackgroundUcl(), replay = BackgroundUcl();
  ASSERT_TRUE(live && replay);
  const auto step = AskAndTell;
  const int minimum = UclMinimumFitObservations(2);
  for (int t = 0; t < minimum; ++t) ASSERT_EQ(step(live.get()), step(replay.get()));
  std::optional<ModelJob> job = live->TakeModelJob();
  ASSERT_TRUE(job);
  for (int t = 0; t < 3; ++t) ASSERT_EQ(step(live.get()), step(replay.get()));
  const Point out = live->Ask().value();
  ASSERT_EQ(replay->Ask().value(), out);
  std::unique_ptr<ModelUpdate> update = job->work();  // runs after all of that
  const nlohmann::json plan = nlohmann::json::parse(update->Plan());
  EXPECT_EQ(plan.at("caught_up").get<int>(), minimum + 3);
  EXPECT_EQ(plan.at("columns").size(), 4u);  // the pending arm, then the three told
  live->InstallModel(job->version, std::move(update));
  replay->ReplayModelUpdate(minimum, plan.dump());
  EXPECT_EQ(live->posterior().observation_count(), minimum + 3);
  EXPECT_EQ(live->posterior().cached_columns(), 1u);  // the pending arm's, kept for the asks
  ASSERT_TRUE(SameBits(live->Index(minimum + 5), replay->Index(minimum + 5)));
  ASSERT_TRUE(SameBits(live->posterior().mean(), replay->posterior().mean()));
  // A replay that ignored the plan would have conditioned without the cached columns: not the same bits.
  std::unique_ptr<UclOptimizer> planless = BackgroundUcl();
  ASSERT_TRUE(planless);
  for (int t = 0; t < minimum + 3; ++t) step(planless.get());
  planless->Ask();
  planless->ReplayModelUpdate(minimum, "");
  EXPECT_FALSE(SameBits(live->posterior().mean(), planless->posterior().mean()));
  live->Tell(out, CostAt(out));
  replay->Tell(out, CostAt(out));
  for (int t = 0; t < 3; ++t) EXPECT_EQ(step(live.get()), step(replay.get()));
}

// --- Ties, the space-filling start, the noise floor and the affine prior ---------------------------------

TEST(ChooseLargest, TiesAreDrawnFromTheSeedAndOnlyTiedEligibleArmsAreChosen) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(10);
  q(2) = q(5) = q(7) = 1.0;
  q(9) = 1.0 - 1e-6;  // close, not tied
  std::vector<bool> eligible(10, true);
  eligible[7] = false;
  std::set<int> chosen;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    SplitMix64 rng(seed);
    const int arm = ChooseLargest(q, eligible, &rng);
    EXPECT_TRUE(arm == 2 || arm == 5) << arm;
    chosen.insert(arm);
  }
  EXPECT_EQ(chosen.size(), 2u);  // both tied arms come up, not only the lower index
  q(5) = 2.0;
  SplitMix64 rng(1);
  EXPECT_EQ(ChooseLargest(q, eligible, &rng), 5);
}

TEST(SpaceFillingArms, DistinctStratifiedAndSeeded) {
  // 8 x 8 grid: the first 4 points of a (digitally shifted) Sobol sequence put one point in each quarter
  // of every axis, i.e. grid indices / 2 are a permutation of 0..3 per axis.
  json study = UclStudy();
  study["space"][0]["steps"] = 8;
  study["space"][1]["steps"] = 8;
  const ArmGrid grid(MustParse(study).space);
  std::set<int> firsts;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const std::vector<int> arms = SpaceFillingArms(grid, 4, seed);
    ASSERT_EQ(arms.size(), 4u);
    EXPECT_EQ(std::set<int>(arms.begin(), arms.end()).size(), 4u);
    for (int d = 0; d < 2; ++d) {
      std::set<int> quarters;
      for (int arm : arms) quarters.insert(grid.IndicesOf(arm)[static_cast<std::size_t>(d)] / 2);
      EXPECT_EQ(quarters.size(), 4u) << "seed " << seed << " axis " << d;
    }
    EXPECT_EQ(SpaceFillingArms(grid, 4, seed), arms);
    firsts.insert(arms.front());
  }
  EXPECT_GT(firsts.size(), 10u);  // the start depends on the seed, never always arm 0
  EXPECT_EQ(SpaceFillingArms(grid, 1000, 3).size(), 64u);  // capped at the grid, all distinct
}

TEST(UclIndex, WithoutAPriorTheFirstAsksAreTheDesignAndThenTheIndex) {
  const StudyConfig config = MustParse(UclStudy());
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config);
  ASSERT_TRUE(ucl);
  const ArmGrid grid(config.space);
  const std::vector<int> design = SpaceFillingArms(grid, config.ucl.initial_design, config.seed);
  for (int arm : design) {
    const Point point = ucl->Ask().value();
    EXPECT_EQ(point, grid.PointOf(arm));
    ucl->Tell(point, CostAt(point));
  }
}

TEST(NoiseFloor, IsTheLargestOfTheFloorTheStatedNoiseAndALowerBoundOnTheRepeatsScatter) {
  EXPECT_EQ(NoiseFloor({}, 0.0, 2.0), kUclNoiseFloor);
  EXPECT_DOUBLE_EQ(NoiseFloor({}, 1.0, 2.0), 0.25);  // (noise_sd / reward_sd)^2
  // Arm 1 run 3 times (0, 1, 2), arm 4 twice (5, 7), arm 6 once: s^2 = (2 + 2) / 3 with 3 degrees of
  // freedom; chi2_0.9(3) = 6.251388631170325 (scipy.stats.chi2.ppf(0.9, 3)).
  const std::vector<std::pair<int, double>> values = {{1, 0.0}, {1, 1.0}, {1, 2.0}, {4, 5.0}, {4, 7.0}, {6, 9.0}};
  EXPECT_NEAR(NoiseFloor(values, 0.0, 1.0), (4.0 / 3.0) * 3.0 / 6.251388631170325, 1e-12);
  EXPECT_DOUBLE_EQ(NoiseFloor(values, 10.0, 1.0), 100.0);
}

TEST(UclAffinePrior, LearnsTheScaleAndOffsetOfARobotThatIsAScaledShiftedSimulator) {
  // The robot's cost is 2 x the simulation's + 5: reward_robot = 2 reward_sim - 5, seen at 16 arms.
  json study = UclStudy("ucl", "sim");
  study["budget"] = 20;
  const StudyConfig config = MustParse(study);
  const ArmGrid grid(config.space);
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config, GridPrior(1));
  ASSERT_TRUE(ucl);
  for (int arm = 0; arm < 16; ++arm) ucl->Tell(grid.PointOf(arm), 2.0 * CostAt(grid.PointOf(arm)) + 5.0);
  const json map = json::parse(ucl->HyperparametersJson()).at("map");
  ASSERT_FALSE(map.is_null());
  EXPECT_NEAR(map.at("reward_units").at("a").get<double>(), 2.0, 0.05) << map.dump();
  EXPECT_NEAR(map.at("reward_units").at("b").get<double>(), -5.0, 0.5) << map.dump();
  // The four arms it never saw are predicted from the map to within 2% of the robot's range (0.2).
  for (int arm = 16; arm < 20; ++arm) {
    const double predicted = ucl->reward_mean() + ucl->reward_sd() * ucl->posterior().mean()(arm);
    EXPECT_NEAR(predicted, -(2.0 * CostAt(grid.PointOf(arm)) + 5.0), 0.2) << arm;
  }
  // The plain prior cannot learn it and reports no map.
  study["algorithm"]["prior_model"] = "plain";
  std::unique_ptr<UclOptimizer> plain = MustCreate(MustParse(study), GridPrior(1));
  ASSERT_TRUE(plain);
  EXPECT_TRUE(json::parse(plain->HyperparametersJson()).at("map").is_null());
}

// log p(y | X) of a GP with the kernel and a fixed basis (y ~ N(0, K + H H^T + noise I)), by a dense solve
// of its own.
double DenseLogEvidence(const Eigen::MatrixXd& x, const Eigen::VectorXd& y, const Eigen::MatrixXd& basis,
                        const gp::MaternHyper& hyper) {
  Eigen::MatrixXd covariance = gp::KernelMatrix(x, x, hyper) + basis * basis.transpose();
  covariance.diagonal().array() += hyper.noise_variance;
  const Eigen::LLT<Eigen::MatrixXd> llt(covariance);
  const Eigen::VectorXd alpha = llt.solve(y);
  const double log_det = 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
  return -0.5 * y.dot(alpha) - 0.5 * log_det - 0.5 * static_cast<double>(y.size()) * std::log(2.0 * std::numbers::pi);
}

gp::MaternHyper KernelFromJson(const json& kernel, const StudyConfig& config) {
  gp::MaternHyper hyper;
  hyper.length_scales.resize(static_cast<Eigen::Index>(config.space.size()));
  for (std::size_t d = 0; d < config.space.size(); ++d)
    hyper.length_scales(static_cast<Eigen::Index>(d)) = kernel.at("length_scales").at(config.space[d].name).get<double>();
  hyper.signal_variance = kernel.at("signal_variance").get<double>();
  hyper.noise_variance = kernel.at("noise_variance").get<double>();
  return hyper;
}

// prior_trust "evidence": after each refit the probability of the prior's model against a model without
// it (a GP of its own plus an offset), at even odds. A robot that is the simulator keeps it near 1; one
// whose landscape is unrelated to the simulator's drops it below 1/2, and then: the horizon is weighed by
// it, (rho, b)'s prior takes the mixture's moments (rho: mean p, variance p 0.5^2 + p (1 - p)), and the
// posterior uses the kernel fitted without the prior. The probability is checked against dense solves of
// both models' evidence from the exported kernels.
TEST(UclPriorTrust, EvidenceAgainstThePriorWidensTheSearchAndMovesTheMapsPriorToTheMixture) {
  json study = UclStudy("ucl", "sim");
  study["budget"] = 20;
  study["space"][0]["steps"] = 9;
  study["space"][1]["steps"] = 9;
  study["algorithm"]["prior_trust"] = "evidence";
  const StudyConfig config = MustParse(study);
  const ArmGrid grid(config.space);
  PriorData prior;
  for (int arm = 0; arm < grid.arms(); ++arm) prior.push_back({grid.PointOf(arm), CostAt(grid.PointOf(arm))});
  // A robot whose only good gaits are a narrow peak in a corner the simulator calls poor.
  const auto elsewhere = [](const Point& point) {
    return -8.0 * std::exp(-(point[0] - 0.8) * (point[0] - 0.8) / 0.02 - (point[1] - 0.5) * (point[1] - 0.5) / 0.2);
  };
  std::unique_ptr<UclOptimizer> faithful = MustCreate(config, prior);
  std::unique_ptr<UclOptimizer> wrong = MustCreate(config, prior);
  ASSERT_TRUE(faithful && wrong);
  EXPECT_EQ(json::parse(wrong->HyperparametersJson()).at("prior_trust").get<double>(), 1.0);  // before a fit
  for (int arm = 0; arm < grid.arms(); arm += 3) {
    faithful->Tell(grid.PointOf(arm), CostAt(grid.PointOf(arm)));
    wrong->Tell(grid.PointOf(arm), elsewhere(grid.PointOf(arm)));
  }
  const json kept = json::parse(faithful->HyperparametersJson());
  const json dropped = json::parse(wrong->HyperparametersJson());
  const double p_kept = kept.at("prior_trust").get<double>(), p = dropped.at("prior_trust").get<double>();
  EXPECT_GT(p_kept, 0.9) << kept.dump();
  EXPECT_LT(p, 0.5) << dropped.dump();

  // The evidence of both models, by dense solves over the observed arms.
  const auto n = static_cast<Eigen::Index>(wrong->posterior().observations().size());
  Eigen::MatrixXd x(n, 2), with_basis(n, 2), without_basis = Eigen::MatrixXd::Constant(n, 1, kUclOffsetSd);
  Eigen::VectorXd y(n), residual(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const gp::Observation& observation = wrong->posterior().observations()[static_cast<std::size_t>(i)];
    x.row(i) = wrong->posterior().grid().row(observation.arm);
    y(i) = observation.y;
    residual(i) = observation.y - wrong->prior_mean()(observation.arm);
    with_basis.row(i) << kUclRhoSd * wrong->prior_mean()(observation.arm), kUclOffsetSd;
  }
  const double log_with = DenseLogEvidence(x, residual, with_basis, KernelFromJson(dropped.at("fit_with_prior"), config));
  const double log_without = DenseLogEvidence(x, y, without_basis, KernelFromJson(dropped, config));
  EXPECT_NEAR(p, 1.0 / (1.0 + std::exp(log_without - log_with)), 1e-9);
  EXPECT_NE(dropped.at("length_scales"), dropped.at("fit_with_prior").at("length_scales"));
  EXPECT_EQ(kept.at("length_scales"), kept.at("fit_with_prior").at("length_scales"));

  // The index: Q = mu + (p w_t + 1 - p) Phi^-1(1 - 1/(K t)) sigma, horizon 20.
  EXPECT_EQ(config.ucl.horizon, 20);
  for (int t : {1, 10, 20}) {
    const double weight = p * UclHorizonWeight(t, 20) + (1.0 - p);
    EXPECT_NEAR(wrong->Quantile(t), weight * UclQuantile(t), 1e-12) << t;
  }
  // The map's prior: the mixture's moments.
  const json map = dropped.at("map");
  EXPECT_NEAR(map.at("prior_mean").at(0).get<double>(), p, 1e-15);
  EXPECT_NEAR(map.at("prior_sd").at(0).get<double>(), std::sqrt(p * kUclRhoSd * kUclRhoSd + p * (1.0 - p)), 1e-15);
  EXPECT_EQ(map.at("prior_sd").at(1).get<double>(), kUclOffsetSd);
  // The posterior's prior mean at each arm is p m_sim: each arm's mean given the data (from a
  // dense solve with that prior) agrees.
  const gp::MaternHyper kernel = KernelFromJson(dropped, config);
  const Eigen::MatrixXd& rows = wrong->posterior().grid();
  const Eigen::VectorXd m = p * wrong->prior_mean();
  const double rho_sd = std::sqrt(p * kUclRhoSd * kUclRhoSd + p * (1.0 - p));
  Eigen::MatrixXd h(grid.arms(), 2);
  for (int arm = 0; arm < grid.arms(); ++arm) h.row(arm) << rho_sd * wrong->prior_mean()(arm), kUclOffsetSd;
  Eigen::MatrixXd h_observed(n, 2);
  Eigen::VectorXd m_observed(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const int arm = wrong->posterior().observations()[static_cast<std::size_t>(i)].arm;
    h_observed.row(i) = h.row(arm);
    m_observed(i) = m(arm);
  }
  Eigen::MatrixXd covariance = gp::KernelMatrix(x, x, kernel) + h_observed * h_observed.transpose();
  covariance.diagonal().array() += kernel.noise_variance;
  const Eigen::VectorXd alpha = covariance.llt().solve(y - m_observed);
  const Eigen::MatrixXd cross = gp::KernelMatrix(rows, x, kernel) + h * h_observed.transpose();
  const Eigen::VectorXd mean = m + cross * alpha;
  for (int arm = 0; arm < grid.arms(); ++arm) EXPECT_NEAR(wrong->posterior().mean()(arm), mean(arm), 1e-8) << arm;

  // "full" (the default) keeps the horizon, the map's prior and the kernel as they were.
  study["algorithm"].erase("prior_trust");
  std::unique_ptr<UclOptimizer> full = MustCreate(MustParse(study), prior);
  ASSERT_TRUE(full);
  for (int arm = 0; arm < grid.arms(); arm += 3) full->Tell(grid.PointOf(arm), elsewhere(grid.PointOf(arm)));
  const json full_json = json::parse(full->HyperparametersJson());
  EXPECT_EQ(full_json.at("prior_trust").get<double>(), 1.0);
  EXPECT_EQ(full_json.at("map").at("prior_mean").at(0).get<double>(), 1.0);
  EXPECT_NEAR(full->Quantile(10), UclHorizonWeight(10, 20) * UclQuantile(10), 1e-12);
}

// --- Priors --------------------------------------------------------------------------------------------

TEST(SummarisePrior, KRunsOfAnArmGiveTheirMeanWithMultiplierOneOverKAndOutsidePointsAreIgnored) {
  const ArmGrid grid(MustParse(UclStudy()).space);
  // Arm 0 three times (one point a hair off the grid), arm 6 once, arm 19 twice, one point outside.
  const PriorData prior = {{{0.2, 0.5}, -1.0},        {{0.2001, 0.5}, -2.0}, {{0.2, 0.5}, -3.0},
                           {grid.PointOf(6), -10.0},  {{0.8, 2.0}, -4.0},    {{0.8, 2.0}, -6.0},
                           {{0.9, 1.0}, -100.0}};
  Result<PriorSummary> summary = SummarisePrior(prior, grid);
  ASSERT_TRUE(summary.ok()) << summary.message();
  EXPECT_EQ(summary->trials_used, 6);
  EXPECT_EQ(summary->trials_ignored, 1);
  const double rewards[] = {1, 2, 3, 10, 4, 6};
  const double mean = 26.0 / 6.0;
  double squares = 0.0;
  for (double r : rewards) squares += (r - mean) * (r - mean);
  const double sd = std::sqrt(squares / 6.0);
  EXPECT_NEAR(summary->reward_mean, mean, 1e-12);
  EXPECT_NEAR(summary->reward_sd, sd, 1e-12);
  ASSERT_EQ(summary->arms.size(), 3u);
  EXPECT_EQ(summary->arms[0].arm, 0);
  EXPECT_EQ(summary->runs[0], 3);
  EXPECT_DOUBLE_EQ(summary->arms[0].noise_multiplier, 1.0 / 3.0);
  EXPECT_NEAR(summary->arms[0].y, (2.0 - mean) / sd, 1e-12);
  EXPECT_EQ(summary->arms[1].arm, 6);
  EXPECT_DOUBLE_EQ(summary->arms[1].noise_multiplier, 1.0);
  EXPECT_NEAR(summary->arms[1].y, (10.0 - mean) / sd, 1e-12);
  EXPECT_EQ(summary->arms[2].arm, 19);
  EXPECT_DOUBLE_EQ(summary->arms[2].noise_multiplier, 0.5);
  EXPECT_NEAR(summary->arms[2].y, (5.0 - mean) / sd, 1e-12);
}

TEST(SummarisePrior, RefusesAPriorWithFewerThanTwoArms) {
  const ArmGrid grid(MustParse(UclStudy()).space);
  Result<PriorSummary> summary = SummarisePrior({{{0.2, 0.5}, -1.0}, {{0.2, 0.5}, -2.0}}, grid);
  ASSERT_FALSE(summary.ok());
  EXPECT_NE(summary.message().find("at least 2"), std::string::npos) << summary.message();
}

TEST(UclPrior, ThePriorMeanIsThePriorFitsPosteriorMeanItsLengthScalesCarryOverAndItsNoiseDoesNot) {
  const StudyConfig config = MustParse(UclStudy("ucl", "sim"));
  const PriorData prior = GridPrior(2);
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config, prior);
  ASSERT_TRUE(ucl);
  ASSERT_TRUE(ucl->prior_hyper().has_value());
  const gp::MaternHyper& fitted = *ucl->prior_hyper();
  const ArmGrid grid(config.space);
  Result<PriorSummary> summary = SummarisePrior(prior, grid);
  ASSERT_TRUE(summary.ok());
  const Eigen::MatrixXd rows = grid.ScaledRows();
  const auto n = static_cast<Eigen::Index>(summary->arms.size());
  Eigen::MatrixXd x(n, 2);
  Eigen::VectorXd y(n), multipliers(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    x.row(i) = rows.row(summary->arms[i].arm);
    y(i) = summary->arms[i].y;
    multipliers(i) = summary->arms[i].noise_multiplier;
    EXPECT_DOUBLE_EQ(multipliers(i), 0.5);
  }
  // The prior fit is a MAP fit: at least as probable as a start at the prior's mode would be, and no
  // better point is found by a fit from many more starts.
  gp::FitOptions options;
  options.bounds = UclBounds(grid, kUclNoiseFloor);
  options.prior = gp::HyperPrior::LowDimensional(2);
  options.random_starts = 30;
  options.seed = 99;
  Result<gp::MaternHyper> many = gp::FitHyperparameters(x, y, multipliers, options);
  ASSERT_TRUE(many.ok());
  const auto objective = [&](const gp::MaternHyper& hyper) {
    return gp::LogMarginalPosterior(x, y, multipliers, hyper, *options.prior)->value;
  };
  EXPECT_GE(objective(fitted), objective(*many) - 1e-6);
  // Affine: the discrepancy's own kernel; the robot's own noise, never the simulation's.
  EXPECT_EQ(ucl->posterior().hyper().length_scales, Eigen::VectorXd::Constant(2, kUclLengthScale));
  EXPECT_EQ(ucl->posterior().hyper().noise_variance, kUclRobotNoiseVariance);
  EXPECT_EQ(ucl->posterior().hyper().signal_variance, kUclDiscrepancyVariance);
  // Plain (the paper's): the simulation's kernel, still with the robot's noise.
  json plain_study = UclStudy("ucl", "sim");
  plain_study["algorithm"]["prior_model"] = "plain";
  std::unique_ptr<UclOptimizer> plain = MustCreate(MustParse(plain_study), prior);
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->posterior().hyper().length_scales, fitted.length_scales);
  EXPECT_EQ(plain->posterior().hyper().signal_variance, fitted.signal_variance);
  EXPECT_EQ(plain->posterior().hyper().noise_variance, kUclRobotNoiseVariance);
  Result<gp::Prediction> reference = gp::Predict(x, y, multipliers, fitted, rows);
  ASSERT_TRUE(reference.ok());
  for (int arm = 0; arm < grid.arms(); ++arm)
    EXPECT_NEAR(ucl->prior_mean()(arm), reference->mean(arm), 1e-9) << arm;
  EXPECT_EQ(ucl->posterior().observation_count(), 0);  // the prior is a mean, not observations
}

TEST(UclPrior, ALargePriorIsFittedOnADeterministicSubsetAndItsMeanConditionsOnEveryArm) {
  // 25 x 24 = 600 arms, more than kUclPriorFitArms.
  json study = UclStudy("ucl", "sim");
  study["space"][0]["steps"] = 25;
  study["space"][1]["steps"] = 24;
  const StudyConfig config = MustParse(study);
  const ArmGrid grid(config.space);
  ASSERT_GT(grid.arms(), kUclPriorFitArms);
  PriorData prior;
  for (int arm = 0; arm < grid.arms(); ++arm) prior.push_back({grid.PointOf(arm), CostAt(grid.PointOf(arm))});
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config, prior);
  ASSERT_TRUE(ucl);
  const json hyper = json::parse(ucl->HyperparametersJson());
  EXPECT_EQ(hyper["prior"]["arms"], grid.arms());
  EXPECT_EQ(hyper["prior"]["fit_arms"], kUclPriorFitArms);
  // The mean is the posterior mean given all 600 arms under the fitted hyper-parameters (an independent
  // dense solve), not given the fitted subset only.
  Result<PriorSummary> summary = SummarisePrior(prior, grid);
  ASSERT_TRUE(summary.ok());
  const Eigen::MatrixXd rows = grid.ScaledRows();
  Eigen::VectorXd y(grid.arms()), multipliers = Eigen::VectorXd::Ones(grid.arms());
  for (int i = 0; i < grid.arms(); ++i) y(i) = summary->arms[static_cast<std::size_t>(i)].y;
  Result<gp::Prediction> reference = gp::Predict(rows, y, multipliers, *ucl->prior_hyper(), rows);
  ASSERT_TRUE(reference.ok()) << reference.message();
  for (int arm = 0; arm < grid.arms(); arm += 7)
    EXPECT_NEAR(ucl->prior_mean()(arm), reference->mean(arm), 1e-8) << arm;
  // Deterministic and independent of the study's seed: another seed gives the same prior fit.
  json other_seed = study;
  other_seed["algorithm"]["seed"] = 12345;
  std::unique_ptr<UclOptimizer> again = MustCreate(MustParse(other_seed), prior);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->prior_hyper()->length_scales, ucl->prior_hyper()->length_scales);
  EXPECT_EQ(again->prior_hyper()->signal_variance, ucl->prior_hyper()->signal_variance);
}

TEST(UclPrior, APriorStudyWithNoUsableTrialsIsRefused) {
  Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(MustParse(UclStudy("ucl", "sim")), {});
  ASSERT_FALSE(optimizer.ok());
  EXPECT_NE(optimizer.message().find("prior study"), std::string::npos) << optimizer.message();
}

// --- Study settings ------------------------------------------------------------------------------------

::testing::AssertionResult RefusedWith(const json& study, const std::string& field, const std::string& detail) {
  Result<StudyConfig> config = ParseStudy(study.dump());
  if (config.ok()) return ::testing::AssertionFailure() << "accepted: " << study.dump();
  if (config.message().rfind("study file: " + field + ": ", 0) != 0 ||
      config.message().find(detail) == std::string::npos)
    return ::testing::AssertionFailure() << "\"" << config.message() << "\" lacks " << field << " / " << detail;
  return ::testing::AssertionSuccess();
}

// The recommendation is an arm the study ran: here the posterior mean peaks at an arm between two good
// ones that were run, and the recommendation is the better of those two by posterior mean.
TEST(UclRecommendation, IsTheBestPosteriorMeanAmongTheArmsRun) {
  json study = UclStudy();
  study["algorithm"]["initial_design"] = 0;
  study["algorithm"]["refit_every"] = 0;
  const StudyConfig config = MustParse(study);
  std::unique_ptr<UclOptimizer> ucl = MustCreate(config);
  ASSERT_TRUE(ucl);
  const ArmGrid grid(config.space);
  const int left = grid.ArmOf({0, 1}), right = grid.ArmOf({2, 1}), far = grid.ArmOf({4, 3});
  ucl->Observe(grid.PointOf(left), -10.0);
  ucl->Observe(grid.PointOf(right), -10.2);
  ucl->Observe(grid.PointOf(far), 0.0);
  const Eigen::VectorXd& mean = ucl->posterior().mean();
  Eigen::Index overall = 0;
  mean.maxCoeff(&overall);
  ASSERT_NE(overall, left);  // the case this test is about: the overall best mean was never run
  ASSERT_NE(overall, right);
  ASSERT_NE(overall, far);
  const int expected = mean(right) > mean(left) ? right : left;
  EXPECT_EQ(ucl->Recommendation(), grid.PointOf(expected));
  // Before any result: the best arm over the grid (here every arm ties at the prior mean 0: arm 0).
  std::unique_ptr<UclOptimizer> fresh = MustCreate(config);
  ASSERT_TRUE(fresh);
  EXPECT_EQ(fresh->Recommendation(), grid.PointOf(0));
}

TEST(UclSettings, DefaultsAreFilledInAndRoundTrip) {
  const StudyConfig config = MustParse(UclStudy());
  EXPECT_EQ(config.ucl.policy, "argmax");
  EXPECT_EQ(config.ucl.refit_every, 1);
  EXPECT_EQ(config.ucl.fit_starts, 5);
  EXPECT_EQ(config.ucl.prior_model, "affine");
  EXPECT_EQ(config.ucl.exploration, 1.0);
  EXPECT_EQ(config.ucl.horizon, 0);         // without a prior: the paper's index
  EXPECT_EQ(config.ucl.failed_arms, "exclude");
  EXPECT_EQ(config.ucl.prior_trust, "full");
  EXPECT_EQ(MustParse(UclStudy("ucl", "sim")).ucl.horizon, 12);  // with one: the budget
  EXPECT_EQ(config.ucl.initial_design, 4);  // 2 d without a prior
  EXPECT_EQ(MustParse(UclStudy("ucl", "sim")).ucl.initial_design, 0);
  json study = UclStudy();
  study["algorithm"].update(
      {{"policy", "softmax"}, {"temperature", 0.5}, {"exploration", 1.25}, {"horizon", 30}, {"refit_every", 4}, {"fit_starts", 8},
       {"prior_trust", "evidence"}});
  const StudyConfig softmax = MustParse(study);
  const StudyConfig again = MustParse(json::parse(StudyToJson(softmax)));
  EXPECT_EQ(again.ucl.policy, "softmax");
  EXPECT_EQ(again.ucl.temperature, 0.5);
  EXPECT_EQ(again.ucl.exploration, 1.25);
  EXPECT_EQ(again.ucl.horizon, 30);
  EXPECT_EQ(again.ucl.refit_every, 4);
  EXPECT_EQ(again.ucl.fit_starts, 8);
  EXPECT_EQ(again.ucl.prior_trust, "evidence");
}

TEST(UclSettings, BadSettingsAreRefusedByName) {
  auto with = [](const char* key, json value) {
    json study = UclStudy();
    study["algorithm"][key] = value;
    return study;
  };
  EXPECT_TRUE(RefusedWith(with("policy", "greedy"), "algorithm.policy", "must be one of argmax, softmax"));
  EXPECT_TRUE(RefusedWith(with("temperature", 0.5), "algorithm.temperature", "only meaningful with policy softmax"));
  json softmax = with("policy", "softmax");
  softmax["algorithm"]["temperature"] = 0.0;
  EXPECT_TRUE(RefusedWith(softmax, "algorithm.temperature", "must be in (0, 1000]"));
  EXPECT_TRUE(RefusedWith(with("exploration", -0.1), "algorithm.exploration", "must be in [0, 10]"));
  EXPECT_TRUE(RefusedWith(with("exploration", "wide"), "algorithm.exploration", "number"));
  EXPECT_TRUE(RefusedWith(with("horizon", -2), "algorithm.horizon", "must be in [0, 1000000]"));
  EXPECT_TRUE(RefusedWith(with("failed_arms", "skip"), "algorithm.failed_arms", "must be one of exclude, retry"));
  EXPECT_TRUE(RefusedWith(with("horizon", 2.5), "algorithm.horizon", "integer"));
  EXPECT_TRUE(RefusedWith(with("prior_trust", "some"), "algorithm.prior_trust", "must be one of evidence, full"));
  EXPECT_TRUE(RefusedWith(with("refit_every", -1), "algorithm.refit_every", "must be in [0, 100000]"));
  EXPECT_TRUE(RefusedWith(with("fit_starts", 2), "algorithm.fit_starts", "must be in [5, 100]"));
  EXPECT_TRUE(RefusedWith(with("refit", 2), "algorithm.refit", "unknown key"));
  json random = UclStudy();
  random["algorithm"] = {{"name", "random"}, {"refit_every", 3}};
  EXPECT_TRUE(RefusedWith(random, "algorithm.refit_every", "only meaningful for the ucl algorithm"));
  json huge = UclStudy();
  huge["space"] = json::array({{{"name", "duty"}, {"lower", 0.2}, {"upper", 0.8}, {"steps", 1000}},
                               {{"name", "sweep_rad"}, {"lower", 0.5}, {"upper", 2.0}, {"steps", 1000}},
                               {{"name", "offset_rad"}, {"lower", -1.0}, {"upper", 1.0}, {"steps", 2}}});
  huge["gait"].erase("offset_rad");
  EXPECT_TRUE(RefusedWith(huge, "space", "larger than 1000000"));
}

// --- At scheduler level: snapshots, queries and restarts on database files ------------------------------

// A trace whose speed follows -CostAt, so the cost differs from gait to gait only through the speed.
TrialResult ResultFor(const StudyConfig& config, const storage::TrialRow& trial) {
  TrialResult result;
  result.agent_id = trial.agent_id;
  result.trial_id = static_cast<std::uint64_t>(trial.id);
  result.lease_token = trial.lease_token;
  result.study = config.name;
  result.outcome.kind = OutcomeKind::kCompleted;
  const double rate = config.trial.sample_rate_hz;
  const double frequency_hz = config.GaitAt(trial.parameters).frequency_hz;
  const double speed_mps = 0.05 * -CostAt(trial.parameters);
  const auto count = static_cast<std::size_t>(std::llround(config.trial.duration_s * rate));
  result.outcome.trace.sample_rate_hz = rate;
  for (std::size_t i = 0; i < count; ++i) {
    const double t = static_cast<double>(i) / rate;
    result.outcome.trace.t_s.push_back(t);
    result.outcome.trace.z_m.push_back(0.12 + 0.01 * std::sin(2.0 * std::numbers::pi * frequency_hz * t));
    result.outcome.trace.x_m.push_back(speed_mps * t);
    result.outcome.trace.y_m.push_back(0.0);
  }
  result.outcome.energy_j = 50.0;
  result.outcome.mass_kg = 2.0;
  return result;
}

class UclStudyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("gaitopt-ucl-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  struct Server {
    std::unique_ptr<storage::ServerStore> store;
    std::unique_ptr<Scheduler> scheduler;
  };

  Server Open(const std::string& file) {
    Server server;
    Result<std::unique_ptr<storage::ServerStore>> store =
        storage::ServerStore::Open((dir_ / file).string(), storage::OpenMode::kReadWrite);
    EXPECT_TRUE(store.ok()) << store.message();
    if (!store.ok()) return server;
    server.store = std::move(store).value();
    server.scheduler = std::make_unique<Scheduler>(server.store.get());
    EXPECT_TRUE(server.scheduler->Load(kStart_ms).ok());
    return server;
  }

  // A database with the completed grid prior "sim" (every arm twice) and the ucl study "ucl" over it
  // (unless with_study is false). With `worker`, the scheduler runs its model work there.
  Server NewServer(const std::string& file, ModelWorker* worker = nullptr, bool with_study = true) {
    Server server = Open(file);
    server.scheduler->UseModelWorker(worker);
    json prior = UclStudy("sim");
    prior["algorithm"] = {{"name", "grid"}, {"repeats", 2}};
    prior.erase("budget");
    EXPECT_TRUE(server.scheduler->CreateStudy(prior.dump(), kStart_ms).ok());
    std::int64_t seq = 0;
    for (;;) {
      WorkDecision work = server.scheduler->RequestWork("sim-1", "sim", ++seq, kStart_ms);
      if (work.status != WorkStatus::kRun) break;
      EXPECT_TRUE(server.scheduler->SubmitResult(ResultFor(*work.config, *work.trial), kStart_ms).accepted);
    }
    if (!with_study) return server;
    Result<storage::StudyRow> created = server.scheduler->CreateStudy(UclStudy("ucl", "sim").dump(), kStart_ms);
    EXPECT_TRUE(created.ok()) << created.message();
    return server;
  }

  static storage::TrialRow MustRun(Scheduler* scheduler, const std::string& agent, std::int64_t seq) {
    WorkDecision work = scheduler->RequestWork(agent, "ucl", seq, kStart_ms);
    EXPECT_EQ(work.status, WorkStatus::kRun) << work.reason;
    return work.trial.value_or(storage::TrialRow{});
  }
  static void MustComplete(Scheduler* scheduler, const storage::TrialRow& trial) {
    const ResultDecision decision = scheduler->SubmitResult(ResultFor(*scheduler->FindConfig("ucl"), trial), kStart_ms);
    EXPECT_TRUE(decision.accepted) << decision.reason;
  }

  // Two agents: a, b ask; a finishes; a, b, ... `steps` rounds, leaving b's last trial pending.
  static void Drive(Scheduler* scheduler, int rounds, std::int64_t first_seq) {
    for (int round = 0; round < rounds; ++round) {
      const storage::TrialRow a = MustRun(scheduler, "sim-a", first_seq + round);
      const storage::TrialRow b = MustRun(scheduler, "sim-b", first_seq + round);
      MustComplete(scheduler, a);
      if (round + 1 < rounds) MustComplete(scheduler, b);
    }
  }

  std::filesystem::path dir_;
};

TEST_F(UclStudyTest, AServerRestartedMidStudyMakesTheSameNextProposalsAsOneNeverStopped) {
  Server interrupted = NewServer("interrupted.db");
  Server uninterrupted = NewServer("uninterrupted.db");
  ASSERT_TRUE(interrupted.scheduler && uninterrupted.scheduler);
  Drive(interrupted.scheduler.get(), 3, 1);  // five trials completed, one still pending on sim-b
  Drive(uninterrupted.scheduler.get(), 3, 1);
  interrupted.scheduler.reset();
  interrupted.store.reset();  // the server stops; its database file stays
  Server restarted = Open("interrupted.db");
  ASSERT_TRUE(restarted.scheduler);
  for (std::int64_t seq = 4; seq < 8; ++seq) {
    const storage::TrialRow after_restart = MustRun(restarted.scheduler.get(), "sim-a", seq);
    const storage::TrialRow throughout = MustRun(uninterrupted.scheduler.get(), "sim-a", seq);
    ASSERT_EQ(after_restart.parameters, throughout.parameters) << "trial request " << seq;
    MustComplete(restarted.scheduler.get(), after_restart);
    MustComplete(uninterrupted.scheduler.get(), throughout);
  }
  // And the stored posteriors agree.
  Result<json> a = query::AnswerQuery(restarted.store.get(), "posterior", R"({"name": "ucl", "all": true})");
  Result<json> b = query::AnswerQuery(uninterrupted.store.get(), "posterior", R"({"name": "ucl", "all": true})");
  ASSERT_TRUE(a.ok() && b.ok()) << a.message() << b.message();
  EXPECT_EQ(a->at("arms"), b->at("arms"));
  EXPECT_EQ(a->at("pending"), b->at("pending"));
}

// With a model worker, updates land whenever the worker finishes; where each landed is recorded, so a
// restarted server replays every stored proposal exactly and ends in the state of one never stopped.
TEST_F(UclStudyTest, UpdatesFromTheModelWorkerAreReplayedWhereTheyWereInstalled) {
  // The same history on two databases: installs land only where install() polls, after the worker is done.
  const auto drive = [](Server& server) {
    ModelWorker worker;
    server.scheduler->UseModelWorker(&worker);
    const auto install = [&] {  // waits for the worker's job, if one is out, then installs it
      for (int i = 0; i < 2000 && worker.Outstanding() > 0 && server.scheduler->PollModelWork(kStart_ms) == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    };
    std::int64_t seq = 1;
    for (int round = 0; round < 3; ++round) {  // 9 of the budget of 12
      const storage::TrialRow a = MustRun(server.scheduler.get(), "sim-a", seq);
      const storage::TrialRow b = MustRun(server.scheduler.get(), "sim-b", seq++);
      MustComplete(server.scheduler.get(), a);  // submits an update
      const storage::TrialRow c = MustRun(server.scheduler.get(), "sim-a", seq++);  // before it lands
      MustComplete(server.scheduler.get(), b);
      install();  // lands with b told after it was taken
      MustComplete(server.scheduler.get(), c);
      if (round % 2 == 1) install();
    }
    while (worker.Outstanding() > 0) install();  // an install may submit the next update due
    server.scheduler->UseModelWorker(nullptr);  // from here on, updates are made inline
    return MustRun(server.scheduler.get(), "sim-a", 100);
  };
  Server interrupted = NewServer("interrupted.db");
  Server uninterrupted = NewServer("uninterrupted.db");
  ASSERT_TRUE(interrupted.scheduler && uninterrupted.scheduler);
  const storage::TrialRow pending = drive(interrupted);
  ASSERT_EQ(drive(uninterrupted).parameters, pending.parameters);
  Result<std::vector<storage::ModelUpdateRow>> updates =
      interrupted.store->ModelUpdatesOfStudy(interrupted.store->FindStudy("ucl").value()->id);
  ASSERT_TRUE(updates.ok());
  EXPECT_GE(updates->size(), 3u);
  interrupted.scheduler.reset();
  interrupted.store.reset();
  Server restarted = Open("interrupted.db");
  ASSERT_TRUE(restarted.scheduler);
  Result<std::vector<storage::EventRow>> events = restarted.store->Events(std::nullopt);
  ASSERT_TRUE(events.ok());
  for (const storage::EventRow& event : *events) EXPECT_NE(event.kind, "replay_mismatch") << event.detail;
  // The pending trial completes on both; the stored posteriors are the same to the last bit.
  EXPECT_EQ(MustRun(restarted.scheduler.get(), "sim-a", 100).parameters, pending.parameters);
  MustComplete(restarted.scheduler.get(), pending);
  MustComplete(uninterrupted.scheduler.get(), MustRun(uninterrupted.scheduler.get(), "sim-a", 100));
  Result<json> a = query::AnswerQuery(restarted.store.get(), "posterior", R"({"name": "ucl", "all": true})");
  Result<json> b = query::AnswerQuery(uninterrupted.store.get(), "posterior", R"({"name": "ucl", "all": true})");
  ASSERT_TRUE(a.ok() && b.ok()) << a.message() << b.message();
  EXPECT_EQ(a->at("arms").dump(), b->at("arms").dump());
  EXPECT_EQ(a->at("hyperparameters").dump(), b->at("hyperparameters").dump());
}

// With a model worker, a study with a prior is built there: the create answers at once, agents wait until
// the fit is done and then run, and the study is the one built inline.
TEST_F(UclStudyTest, WithAModelWorkerTheNewStudysPriorIsFittedOffTheLoopWhileAgentsWait) {
  ModelWorker worker;
  Server server = NewServer("built.db", &worker, false);
  Server inline_built = NewServer("inline.db");
  ASSERT_TRUE(server.scheduler && inline_built.scheduler);
  Result<storage::StudyRow> created = server.scheduler->CreateStudy(UclStudy("ucl", "sim").dump(), kStart_ms);
  ASSERT_TRUE(created.ok()) << created.message();
  const WorkDecision waiting = server.scheduler->RequestWork("sim-a", "ucl", 1, kStart_ms);
  // (On a fast machine the fit may already be done; it is not installed until the loop polls.)
  EXPECT_EQ(waiting.status, WorkStatus::kWait);
  EXPECT_EQ(waiting.reason, "study 'ucl' is fitting its prior; trials start when it is done");
  Result<storage::TrialRow> told = server.scheduler->TellResult("ucl", {{"duty", 0.5}, {"sweep_rad", 1.0}}, -9.0,
                                                                std::nullopt, "cli", kStart_ms);
  ASSERT_FALSE(told.ok());
  EXPECT_EQ(told.status().code(), StatusCode::kUnavailable) << told.message();
  for (int i = 0; i < 2000 && server.scheduler->PollModelWork(kStart_ms) == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const storage::TrialRow first = MustRun(server.scheduler.get(), "sim-a", 2);
  EXPECT_EQ(first.parameters, MustRun(inline_built.scheduler.get(), "sim-a", 1).parameters);
  Result<std::vector<storage::EventRow>> events = server.store->Events(std::nullopt);
  ASSERT_TRUE(events.ok());
  EXPECT_TRUE(std::any_of(events->begin(), events->end(), [](const auto& e) { return e.kind == "model_built"; }));
  // A prior that cannot serve (here, one still running) is still refused by the create itself.
  json unusable = UclStudy("ucl-2", "ucl");
  EXPECT_FALSE(server.scheduler->CreateStudy(unusable.dump(), kStart_ms).ok());
  server.scheduler->UseModelWorker(nullptr);
}

// With a snapshot interval, results within it leave the stored snapshot as it was until FlushSnapshots
// runs after the interval; the result that completes the study is stored at once.
TEST_F(UclStudyTest, ASnapshotIntervalStoresTheNewestStateOncePerIntervalAndAtCompletion) {
  Server server = NewServer("interval.db");
  ASSERT_TRUE(server.scheduler);
  server.scheduler->SetSnapshotInterval(1000);
  const auto stored_count = [&] {
    return query::AnswerQuery(server.store.get(), "posterior", R"({"name": "ucl"})").value().at("trial_count").get<int>();
  };
  // The study's first snapshot was stored at its creation; three results at the same instant wait.
  Drive(server.scheduler.get(), 2, 1);
  EXPECT_EQ(stored_count(), 0);
  server.scheduler->FlushSnapshots(kStart_ms + 999);
  EXPECT_EQ(stored_count(), 0);
  server.scheduler->FlushSnapshots(kStart_ms + 1000);
  EXPECT_EQ(stored_count(), 3);
  server.scheduler->FlushSnapshots(kStart_ms + 5000);  // nothing newer: nothing stored
  EXPECT_EQ(stored_count(), 3);
  // The rest of the budget of 12 at the same instant: the completing result is stored at once.
  std::int64_t seq = 10;
  MustComplete(server.scheduler.get(), MustRun(server.scheduler.get(), "sim-b", 2));  // b's pending trial
  for (int done = 4; done < 12; ++done) MustComplete(server.scheduler.get(), MustRun(server.scheduler.get(), "sim-a", ++seq));
  EXPECT_EQ(stored_count(), 12);
}

TEST_F(UclStudyTest, EveryResultStoresASnapshotThatPosteriorAndBestRead) {
  Server server = NewServer("snapshots.db");
  ASSERT_TRUE(server.scheduler);
  Result<json> initial = query::AnswerQuery(server.store.get(), "posterior", R"({"name": "ucl"})");
  ASSERT_TRUE(initial.ok()) << initial.message();  // stored when the study was created
  EXPECT_EQ(initial->at("trial_count"), 0);
  Drive(server.scheduler.get(), 2, 1);
  Result<json> posterior = query::AnswerQuery(server.store.get(), "posterior", R"({"name": "ucl", "top": 3})");
  ASSERT_TRUE(posterior.ok()) << posterior.message();
  EXPECT_EQ(posterior->at("trial_count"), 3);
  EXPECT_EQ(posterior->at("arms_total"), 20);
  EXPECT_EQ(posterior->at("pending").size(), 1u);
  EXPECT_EQ(posterior->at("next_t"), 5);
  ASSERT_EQ(posterior->at("arms").size(), 3u);
  for (const char* key : {"arm", "parameters", "mean_reward", "sd_reward", "ucl_reward", "mean_cost", "observations"})
    EXPECT_TRUE(posterior->at("arms")[0].contains(key)) << key;
  EXPECT_GE(posterior->at("arms")[0].at("ucl_reward").get<double>(), posterior->at("arms")[1].at("ucl_reward").get<double>());
  EXPECT_TRUE(posterior->at("hyperparameters").at("length_scales").contains("sweep_rad"));
  EXPECT_EQ(posterior->at("hyperparameters").at("source"), "prior");
  // What an outsider needs to rebuild it: both kernels, the map, the prior mean per arm and every step.
  const json& hyper = posterior->at("hyperparameters");
  EXPECT_EQ(hyper.at("model"), "affine");
  EXPECT_TRUE(hyper.at("prior").at("length_scales").contains("duty"));
  EXPECT_TRUE(hyper.at("map").at("rho").is_number());
  EXPECT_EQ(hyper.at("map").at("covariance").size(), 2u);
  EXPECT_TRUE(posterior->at("arms")[0].at("prior_mean_reward").is_number());
  int asks = 0, tells = 0;
  for (const json& step : posterior->at("steps")) {
    asks += step.contains("ask") ? 1 : 0;
    tells += step.contains("tell") ? 1 : 0;
  }
  EXPECT_EQ(asks, 4);   // three told and one pending
  EXPECT_EQ(tells, 3);
  // The posterior's best mean is the landscape's best gait, which the prior pointed at and a trial ran.
  Result<json> best = query::AnswerQuery(server.store.get(), "best", R"({"name": "ucl"})");
  ASSERT_TRUE(best.ok()) << best.message();
  EXPECT_EQ(best->at("basis"), "posterior_mean");
  const json& arm = best->at("posterior_best");
  EXPECT_DOUBLE_EQ(arm.at("parameters").at("duty").get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(arm.at("parameters").at("sweep_rad").get<double>(), 1.5);
  EXPECT_GE(arm.at("observed").at("trials").get<int>(), 1);
  EXPECT_TRUE(arm.at("observed").at("mean_specific_resistance").is_number());
  EXPECT_TRUE(best->at("best").is_object());  // the lowest-cost trial is still reported
}

TEST_F(UclStudyTest, PosteriorOfAnotherAlgorithmIsRefusedByName) {
  Server server = NewServer("other.db");
  ASSERT_TRUE(server.store);
  Result<json> answer = query::AnswerQuery(server.store.get(), "posterior", R"({"name": "sim"})");
  ASSERT_FALSE(answer.ok());
  EXPECT_NE(answer.message().find("uses algorithm 'grid'"), std::string::npos) << answer.message();
  Result<json> best = query::AnswerQuery(server.store.get(), "best", R"({"name": "sim"})");
  ASSERT_TRUE(best.ok());
  EXPECT_EQ(best->at("basis"), "lowest_cost");
  EXPECT_FALSE(best->contains("posterior_best"));
}

}  // namespace
}  // namespace gaitopt::server
