// Tests of the incremental grid posterior (grid_posterior.h): agreement with from-scratch solves,
// pending-arm conditioning, per-point noise, snapshots and error handling.
#include "server/gp/grid_posterior.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "server/gp/gp_regression.h"
#include "tests/gp/gp_test_util.h"

namespace gaitopt::gp {
namespace {

using testing::MakeHyper;
using testing::MaxRelativeError;
using testing::UniformPoints;

constexpr double kFromScratchTolerance = 1e-9;  // relative, per arm (mean against max(|mean|, 1e-3))

bool BitIdentical(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

// A 3-parameter study grid with a non-constant prior and a trial sequence that revisits arms.
struct Study {
  Eigen::MatrixXd grid = UniformPoints(400, 3, 1);
  Eigen::VectorXd prior = (0.3 - 0.5 * grid.col(0).array()).matrix();
  MaternHyper hyper = MakeHyper(Eigen::Vector3d(0.2, 0.45, 0.9), 1.2, 0.02);
  std::vector<Observation> trials;

  explicit Study(int count) {
    const Eigen::MatrixXd draws = UniformPoints(count, 3, 2);
    for (int t = 0; t < count; ++t) {
      // Every fifth trial goes back to an arm tried before, as a bandit does once it has a favourite.
      const int arm = (t % 5 == 4) ? trials[static_cast<std::size_t>(t / 2)].arm
                                   : static_cast<int>(draws(t, 0) * static_cast<double>(grid.rows()));
      const double y = testing::Landscape(grid.row(arm).transpose()) + 0.1 * (draws(t, 1) - 0.5);
      trials.push_back({arm, y, t % 3 == 0 ? 0.5 : 1.0});
    }
  }

  GridPosterior Fresh(const MaternHyper& with) const {
    Result<GridPosterior> created = GridPosterior::Create(grid, with, prior);
    EXPECT_TRUE(created.ok()) << created.message();
    return std::move(created).value();
  }
  GridPosterior Observed(int count) const {
    GridPosterior posterior = Fresh(hyper);
    for (int t = 0; t < count; ++t) {
      const Observation& o = trials[static_cast<std::size_t>(t)];
      EXPECT_TRUE(posterior.Observe(o.arm, o.y, o.noise_multiplier).ok());
    }
    return posterior;
  }
  testing::DensePosterior Reference(int count) const {
    Eigen::MatrixXd x(count, 3);
    Eigen::VectorXd residual(count), noise(count);
    for (int t = 0; t < count; ++t) {
      const Observation& o = trials[static_cast<std::size_t>(t)];
      x.row(t) = grid.row(o.arm);
      residual(t) = o.y - prior(o.arm);
      noise(t) = hyper.noise_variance * o.noise_multiplier;
    }
    return testing::ReferencePosterior(grid, prior, x, residual, noise, hyper);
  }
};

TEST(GridPosterior, IncrementalUpdateMatchesFromScratchSolve) {
  const Study study(60);
  GridPosterior incremental = study.Fresh(study.hyper);
  double worst_mean = 0.0, worst_variance = 0.0;
  for (int t = 1; t <= 60; ++t) {
    const Observation& o = study.trials[static_cast<std::size_t>(t - 1)];
    ASSERT_TRUE(incremental.Observe(o.arm, o.y, o.noise_multiplier).ok());
    if (t % 15 != 0) continue;
    const testing::DensePosterior reference = study.Reference(t);
    worst_mean = std::max(worst_mean, MaxRelativeError(incremental.mean(), reference.mean, 1e-3));
    worst_variance = std::max(worst_variance, MaxRelativeError(incremental.variance(), reference.variance));

    GridPosterior rebuilt = incremental;
    ASSERT_TRUE(rebuilt.Rebuild(study.hyper).ok());
    EXPECT_LT(MaxRelativeError(incremental.mean(), rebuilt.mean(), 1e-3), kFromScratchTolerance) << t;
    EXPECT_LT(MaxRelativeError(incremental.variance(), rebuilt.variance()), kFromScratchTolerance) << t;
    EXPECT_NEAR(incremental.LogMarginalLikelihood(), rebuilt.LogMarginalLikelihood(),
                1e-10 * std::abs(rebuilt.LogMarginalLikelihood()));
  }
  EXPECT_LT(worst_mean, kFromScratchTolerance);
  EXPECT_LT(worst_variance, kFromScratchTolerance);
  std::cout << "incremental vs dense LDLT: max relative error mean " << worst_mean << ", variance "
            << worst_variance << "\n";
}

TEST(GridPosterior, LogMarginalLikelihoodMatchesDenseLikelihood) {
  const Study study(30);
  const GridPosterior posterior = study.Observed(30);
  const auto dense = LogMarginalLikelihood(posterior.ObservedInputs(), posterior.ObservedResiduals(),
                                           posterior.ObservedNoiseMultipliers(), study.hyper, false);
  ASSERT_TRUE(dense.ok()) << dense.message();
  EXPECT_NEAR(posterior.LogMarginalLikelihood(), dense->value, 1e-10 * std::abs(dense->value));
}

TEST(GridPosterior, RebuildWithNewHyperparametersMatchesPosteriorBuiltWithThem) {
  const Study study(40);
  GridPosterior refitted = study.Observed(40);
  const MaternHyper refit = MakeHyper(Eigen::Vector3d(0.3, 0.3, 2.0), 0.7, 0.05);
  ASSERT_TRUE(refitted.Rebuild(refit).ok());
  GridPosterior direct = study.Fresh(refit);
  for (const Observation& o : study.trials) ASSERT_TRUE(direct.Observe(o.arm, o.y, o.noise_multiplier).ok());
  EXPECT_LT(MaxRelativeError(refitted.mean(), direct.mean(), 1e-3), kFromScratchTolerance);
  EXPECT_LT(MaxRelativeError(refitted.variance(), direct.variance()), kFromScratchTolerance);
  EXPECT_EQ(refitted.hyper().signal_variance, 0.7);
  // Observing after a rebuild continues from the refitted state.
  ASSERT_TRUE(refitted.Observe(5, 0.4).ok());
  ASSERT_TRUE(direct.Observe(5, 0.4).ok());
  EXPECT_LT(MaxRelativeError(refitted.variance(), direct.variance()), kFromScratchTolerance);
}

TEST(GridPosterior, ObserveBatchMatchesSequentialObserve) {
  const Study study(35);
  const GridPosterior sequential = study.Observed(35);
  GridPosterior batched = study.Observed(10);
  ASSERT_TRUE(batched.ObserveBatch({study.trials.begin() + 10, study.trials.end()}).ok());
  EXPECT_EQ(batched.observation_count(), 35);
  EXPECT_LT(MaxRelativeError(batched.mean(), sequential.mean(), 1e-3), kFromScratchTolerance);
  EXPECT_LT(MaxRelativeError(batched.variance(), sequential.variance()), kFromScratchTolerance);
}

TEST(GridPosterior, RepeatsAtOneArmEqualTheirMeanWithNoiseOverK) {
  // k trials at an arm with noise sigma^2 tell f what their mean with noise sigma^2 / k does.
  const Study study(1);
  GridPosterior repeated = study.Fresh(study.hyper);
  for (double y : {0.9, 0.4, 0.6, 0.5}) ASSERT_TRUE(repeated.Observe(17, y).ok());
  ASSERT_TRUE(repeated.Observe(230, -0.2).ok());
  GridPosterior summarised = study.Fresh(study.hyper);
  ASSERT_TRUE(summarised.Observe(17, 0.6, 0.25).ok());
  ASSERT_TRUE(summarised.Observe(230, -0.2).ok());
  EXPECT_LT(MaxRelativeError(repeated.mean(), summarised.mean(), 1e-3), kFromScratchTolerance);
  EXPECT_LT(MaxRelativeError(repeated.variance(), summarised.variance()), kFromScratchTolerance);
}

TEST(GridPosterior, PendingArmShrinksVarianceAtAndNearItAndLeavesMeanUnchanged) {
  const Study study(20);
  const GridPosterior posterior = study.Observed(20);
  const Eigen::VectorXd mean_before = posterior.mean();
  const Eigen::VectorXd variance_before = posterior.variance();
  const int pending = 123;
  const Result<Eigen::VectorXd> shrunk = posterior.VarianceGivenPending({pending});
  ASSERT_TRUE(shrunk.ok()) << shrunk.message();

  // The stored state did not move.
  EXPECT_TRUE(BitIdentical(posterior.mean(), mean_before));
  EXPECT_TRUE(BitIdentical(posterior.variance(), variance_before));
  // Never larger anywhere; much smaller at the arm; smaller in proportion to closeness nearby.
  EXPECT_LE(((*shrunk) - variance_before).maxCoeff(), 1e-15);
  EXPECT_LT((*shrunk)(pending), 0.5 * variance_before(pending));
  const Eigen::VectorXd distance =
      ((study.grid.rowwise() - study.grid.row(pending)).array().rowwise() /
       study.hyper.length_scales.transpose().array()).matrix().rowwise().norm();
  for (Eigen::Index a = 0; a < distance.size(); ++a) {
    if (a != pending && distance(a) < 0.3) {
      EXPECT_LT((*shrunk)(a), 0.9 * variance_before(a)) << a;
    }
    if (distance(a) > 6.0) {
      EXPECT_NEAR((*shrunk)(a), variance_before(a), 1e-3 * variance_before(a)) << a;
    }
  }
}

TEST(GridPosterior, PendingEqualsObservingTheCurrentMean) {
  const Study study(25);
  const GridPosterior posterior = study.Observed(25);
  const std::vector<int> pending = {7, 300, 7, 41};
  const Result<Eigen::VectorXd> shrunk = posterior.VarianceGivenPending(pending);
  ASSERT_TRUE(shrunk.ok()) << shrunk.message();
  GridPosterior observed = posterior;
  for (int arm : pending) ASSERT_TRUE(observed.Observe(arm, observed.mean()(arm)).ok());
  EXPECT_LT(MaxRelativeError(*shrunk, observed.variance()), 1e-12);
  EXPECT_LT((observed.mean() - posterior.mean()).cwiseAbs().maxCoeff(), 1e-12);
  // Two pending trials at one arm shrink it more than one.
  const Result<Eigen::VectorXd> once = posterior.VarianceGivenPending({7});
  ASSERT_TRUE(once.ok());
  EXPECT_LT((*shrunk)(7), (*once)(7));
}

TEST(GridPosterior, CachedPendingColumnsGiveTheUncachedPosteriorAndPendingVariance) {
  // A bandit with two trials in flight: before each observation the next two arms are pending, and the
  // cached twin keeps them (CachePendingColumns) while the plain one recomputes from V every time.
  const Study study(40);
  GridPosterior plain = study.Fresh(study.hyper);
  GridPosterior cached = study.Fresh(study.hyper);
  for (int t = 0; t + 2 < 40; ++t) {
    const std::vector<int> pending = {study.trials[static_cast<std::size_t>(t + 1)].arm,
                                      study.trials[static_cast<std::size_t>(t + 2)].arm};
    const Observation& o = study.trials[static_cast<std::size_t>(t)];
    ASSERT_TRUE(cached.CachePendingColumns({o.arm, pending[0], pending[1]}).ok());
    ASSERT_TRUE(plain.Observe(o.arm, o.y, o.noise_multiplier).ok());
    ASSERT_TRUE(cached.Observe(o.arm, o.y, o.noise_multiplier).ok());
    ASSERT_TRUE(cached.CachePendingColumns(pending).ok());
    EXPECT_LE(cached.cached_columns(), 2u);
    EXPECT_LT(MaxRelativeError(cached.mean(), plain.mean(), 1e-3), 1e-10) << t;
    EXPECT_LT(MaxRelativeError(cached.variance(), plain.variance(), 1e-3), 1e-10) << t;
    Result<Eigen::VectorXd> with_cache = cached.VarianceGivenPending(pending);
    Result<Eigen::VectorXd> without = plain.VarianceGivenPending(pending);
    ASSERT_TRUE(with_cache.ok() && without.ok());
    EXPECT_LT(MaxRelativeError(*with_cache, *without, 1e-3), 1e-10) << t;
  }
  // And both against the from-scratch solve.
  EXPECT_LT(MaxRelativeError(cached.mean(), study.Reference(38).mean, 1e-3), kFromScratchTolerance);
  // A rebuild drops the cache; an arm off the grid is refused and changes nothing.
  ASSERT_TRUE(cached.Rebuild(study.hyper).ok());
  EXPECT_EQ(cached.cached_columns(), 0u);
  ASSERT_TRUE(cached.CachePendingColumns({3, 3, 5}).ok());
  EXPECT_EQ(cached.cached_columns(), 2u);
  EXPECT_FALSE(cached.CachePendingColumns({3, static_cast<int>(study.grid.rows())}).ok());
  EXPECT_EQ(cached.cached_columns(), 2u);
}

TEST(GridPosterior, CapacityDoesNotChangeResults) {
  const Study study(30);
  GridPosterior reserved = study.Fresh(study.hyper);
  reserved.Reserve(100);
  for (const Observation& o : study.trials) ASSERT_TRUE(reserved.Observe(o.arm, o.y, o.noise_multiplier).ok());
  const GridPosterior grown = study.Observed(30);
  EXPECT_TRUE(BitIdentical(reserved.mean(), grown.mean()));
  EXPECT_TRUE(BitIdentical(reserved.variance(), grown.variance()));
  EXPECT_GT(reserved.MemoryBytes(), grown.MemoryBytes());
}

TEST(GridPosterior, RejectsBadObservationsWithoutChangingState) {
  const Study study(10);
  GridPosterior posterior = study.Observed(10);
  const Eigen::VectorXd mean = posterior.mean();
  const Eigen::VectorXd variance = posterior.variance();
  const Status out_of_range = posterior.Observe(400, 0.0);
  EXPECT_FALSE(out_of_range.ok());
  EXPECT_NE(out_of_range.message().find("arm 400"), std::string::npos) << out_of_range.message();
  EXPECT_FALSE(posterior.Observe(-1, 0.0).ok());
  EXPECT_FALSE(posterior.Observe(3, std::nan("")).ok());
  EXPECT_FALSE(posterior.Observe(3, 0.0, 0.0).ok());
  EXPECT_FALSE(posterior.ObserveBatch({{2, 0.1, 1.0}, {1000, 0.1, 1.0}}).ok());
  EXPECT_FALSE(posterior.VarianceGivenPending({401}).ok());
  EXPECT_FALSE(posterior.Rebuild(MakeHyper(Eigen::Vector2d(0.1, 0.1), 1.0, 0.1)).ok());
  EXPECT_EQ(posterior.observation_count(), 10);
  EXPECT_TRUE(BitIdentical(posterior.mean(), mean));
  EXPECT_TRUE(BitIdentical(posterior.variance(), variance));
}

TEST(GridPosterior, CholeskyFailureIsAStatusAndLeavesStateUnchanged) {
  // sf2 = 1 with noise far below its precision: the second trial at one arm has pivot^2 = 0.
  Eigen::MatrixXd grid(3, 1);
  grid << 0.0, 0.5, 1.0;
  Result<GridPosterior> created =
      GridPosterior::Create(grid, MakeHyper(Eigen::VectorXd::Constant(1, 0.3), 1.0, 1e-30), Eigen::Vector3d::Zero());
  ASSERT_TRUE(created.ok()) << created.message();
  GridPosterior& posterior = *created;
  ASSERT_TRUE(posterior.Observe(1, 0.5).ok());
  const Eigen::VectorXd variance = posterior.variance();
  const Status repeat = posterior.Observe(1, 0.7);
  ASSERT_FALSE(repeat.ok());
  EXPECT_NE(repeat.message().find("not positive definite"), std::string::npos) << repeat.message();
  EXPECT_EQ(posterior.observation_count(), 1);
  EXPECT_TRUE(BitIdentical(posterior.variance(), variance));
  EXPECT_FALSE(posterior.VarianceGivenPending({1}).ok());
  EXPECT_TRUE(posterior.Observe(0, 0.1).ok());  // and it still accepts informative trials
}

TEST(GridPosterior, CreateNamesTheArgumentAtFault) {
  const Eigen::MatrixXd grid = UniformPoints(10, 2, 4);
  const MaternHyper hyper = MakeHyper(Eigen::Vector2d(0.3, 0.3), 1.0, 0.1);
  const auto short_prior = GridPosterior::Create(grid, hyper, Eigen::VectorXd::Zero(9));
  ASSERT_FALSE(short_prior.ok());
  EXPECT_NE(short_prior.message().find("prior_mean"), std::string::npos) << short_prior.message();
  const auto wrong_dims = GridPosterior::Create(grid, MakeHyper(Eigen::Vector3d::Ones(), 1.0, 0.1),
                                                Eigen::VectorXd::Zero(10));
  ASSERT_FALSE(wrong_dims.ok());
  EXPECT_NE(wrong_dims.message().find("length_scales"), std::string::npos) << wrong_dims.message();
  EXPECT_FALSE(GridPosterior::Create(Eigen::MatrixXd(0, 2), hyper, Eigen::VectorXd(0)).ok());
}

TEST(GridPosterior, PriorHasPriorMeanAndSignalVariance) {
  const Study study(1);
  const GridPosterior posterior = study.Fresh(study.hyper);
  EXPECT_TRUE(BitIdentical(posterior.mean(), study.prior));
  EXPECT_EQ(posterior.variance().minCoeff(), 1.2);
  EXPECT_EQ(posterior.variance().maxCoeff(), 1.2);
  EXPECT_EQ(posterior.LogMarginalLikelihood(), 0.0);
}

}  // namespace
}  // namespace gaitopt::gp
