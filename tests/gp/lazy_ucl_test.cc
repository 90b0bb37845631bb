// Tests of the lazy UCL argmax (GridPosterior::UclLeaders with deferred rows): the arm it picks, and its
// ties, are those of the full index computed densely, over many random studies; its deferred posterior
// equals the eager one once synchronised.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "server/gp/grid_posterior.h"
#include "tests/gp/gp_test_util.h"

namespace gaitopt::gp {
namespace {

using testing::MakeHyper;
using testing::UniformPoints;

constexpr double kTieTolerance = 1e-12;  // as the ucl optimiser's ChooseLargest

// The leaders of the full index, from a dense solve of everything told (mean) and of everything told
// plus the pending arms (variance given pending), by ReferencePosterior's own LDLT: independent of the
// grid posterior's incremental algebra.
std::vector<int> DenseLeaders(const Eigen::MatrixXd& grid, const Eigen::VectorXd& prior, const MaternHyper& hyper,
                              const std::vector<Observation>& told, const std::vector<int>& pending,
                              const std::vector<bool>& eligible, double quantile) {
  const auto rows = [&](const std::vector<int>& arms, Eigen::MatrixXd* x, Eigen::VectorXd* residual, Eigen::VectorXd* noise,
                        const std::vector<double>& y, const std::vector<double>& multiplier) {
    const auto n = static_cast<Eigen::Index>(arms.size());
    x->resize(n, grid.cols());
    residual->resize(n);
    noise->resize(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      x->row(i) = grid.row(arms[static_cast<std::size_t>(i)]);
      (*residual)(i) = y[static_cast<std::size_t>(i)] - prior(arms[static_cast<std::size_t>(i)]);
      (*noise)(i) = hyper.noise_variance * multiplier[static_cast<std::size_t>(i)];
    }
  };
  std::vector<int> arms;
  std::vector<double> y, multiplier;
  for (const Observation& o : told) {
    arms.push_back(o.arm);
    y.push_back(o.y);
    multiplier.push_back(o.noise_multiplier);
  }
  Eigen::MatrixXd x;
  Eigen::VectorXd residual, noise;
  rows(arms, &x, &residual, &noise, y, multiplier);
  const testing::DensePosterior posterior = testing::ReferencePosterior(grid, prior, x, residual, noise, hyper);
  Eigen::VectorXd variance = posterior.variance;
  if (!pending.empty()) {
    for (int arm : pending) {
      arms.push_back(arm);
      y.push_back(prior(arm));  // any value: the variance does not depend on it
      multiplier.push_back(1.0);
    }
    rows(arms, &x, &residual, &noise, y, multiplier);
    variance = testing::ReferencePosterior(grid, prior, x, residual, noise, hyper).variance;
  }
  const Eigen::VectorXd q = posterior.mean.array() + quantile * variance.array().max(0.0).sqrt();
  double best = -INFINITY;
  for (Eigen::Index a = 0; a < q.size(); ++a)
    if (eligible[static_cast<std::size_t>(a)]) best = std::max(best, q(a));
  std::vector<int> leaders;
  for (Eigen::Index a = 0; a < q.size(); ++a)
    if (eligible[static_cast<std::size_t>(a)] && q(a) >= best - kTieTolerance * std::max(1.0, std::abs(best)))
      leaders.push_back(static_cast<int>(a));
  return leaders;
}

TEST(LazyUcl, LeadersAreTheDenseArgmaxOverRandomStudiesWithPendingArms) {
  int steps = 0, pruned = 0, evaluated = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    std::mt19937_64 random(seed);
    const int dims = 2 + static_cast<int>(seed % 3);
    const int arm_count = 300 + static_cast<int>(random() % 900);
    const Eigen::MatrixXd grid = UniformPoints(arm_count, dims, seed);
    const Eigen::VectorXd prior = (0.2 * grid.col(0).array() - 0.1).matrix();
    Eigen::VectorXd scales(dims);
    for (int i = 0; i < dims; ++i) scales(i) = 0.1 + 0.4 * static_cast<double>(random() % 1000) / 1000.0;
    const MaternHyper hyper = MakeHyper(scales, 1.0, 0.01 + 0.05 * static_cast<double>(seed % 4));
    Result<GridPosterior> created = GridPosterior::Create(grid, hyper, prior);
    ASSERT_TRUE(created.ok()) << created.message();
    GridPosterior lazy = std::move(created).value();
    lazy.SetDeferredRows(1 + static_cast<int>(seed % 8));
    std::vector<Observation> told;
    for (int t = 1; t <= 30; ++t) {
      const int arm = (t % 4 == 0 && !told.empty()) ? told[random() % told.size()].arm
                                                     : static_cast<int>(random() % static_cast<std::uint64_t>(arm_count));
      const double y = testing::Landscape(grid.row(arm).transpose()) +
                       0.1 * (static_cast<double>(random() % 1000) / 1000.0 - 0.5);
      told.push_back({arm, y, t % 3 == 0 ? 0.5 : 1.0});
      ASSERT_TRUE(lazy.Observe(arm, y, told.back().noise_multiplier).ok());
      std::vector<int> pending;
      for (std::uint64_t p = random() % 4; p > 0; --p) pending.push_back(static_cast<int>(random() % static_cast<std::uint64_t>(arm_count)));
      std::vector<bool> eligible(static_cast<std::size_t>(arm_count), true);
      for (int arm_pending : pending) eligible[static_cast<std::size_t>(arm_pending)] = false;
      for (int excluded = 0; excluded < 20; ++excluded) eligible[random() % eligible.size()] = false;
      const double quantile = 0.5 + 2.5 * static_cast<double>(random() % 1000) / 1000.0;

      Result<GridPosterior::Leaders> leaders = lazy.UclLeaders(quantile, pending, eligible, kTieTolerance);
      ASSERT_TRUE(leaders.ok()) << leaders.message();
      EXPECT_EQ(leaders->arms, DenseLeaders(grid, prior, hyper, told, pending, eligible, quantile))
          << "seed " << seed << " step " << t;
      ++steps;
      if (!leaders->exhaustive) ++pruned;
      evaluated += leaders->evaluated;
    }
  }
  // The bound must do its work: most steps prune, evaluating a few per cent of the arms.
  EXPECT_GT(pruned, steps * 3 / 4) << pruned << " of " << steps << " steps pruned";
  std::cout << "lazy UCL: " << pruned << " of " << steps << " steps pruned, " << evaluated / steps
            << " arms evaluated per step on average\n";
}

TEST(LazyUcl, WithoutDataEveryEligibleArmTies) {
  // More arms than kLeaderCandidateLimit, all in contention: the bound cannot prune, every arm is ranked.
  const Eigen::MatrixXd grid = UniformPoints(1000, 2, 3);
  Result<GridPosterior> created =
      GridPosterior::Create(grid, MakeHyper(Eigen::Vector2d(0.3, 0.3), 1.0, 0.05), Eigen::VectorXd::Zero(1000));
  ASSERT_TRUE(created.ok());
  created->SetDeferredRows(4);
  std::vector<bool> eligible(1000, true);
  eligible[7] = false;
  Result<GridPosterior::Leaders> leaders = created->UclLeaders(1.5, {}, eligible, kTieTolerance);
  ASSERT_TRUE(leaders.ok());
  EXPECT_EQ(leaders->arms.size(), 999u);
  EXPECT_TRUE(leaders->exhaustive);
  EXPECT_EQ(std::find(leaders->arms.begin(), leaders->arms.end(), 7), leaders->arms.end());
}

TEST(LazyUcl, DeferredPosteriorEqualsEagerOnceSynchronised) {
  const Eigen::MatrixXd grid = UniformPoints(700, 3, 5);
  const Eigen::VectorXd prior = (0.3 - 0.5 * grid.col(1).array()).matrix();
  Eigen::MatrixXd basis(700, 2);
  basis.col(0) = 0.4 * prior;
  basis.col(1).setConstant(0.3);
  const MaternHyper hyper = MakeHyper(Eigen::Vector3d(0.2, 0.4, 0.7), 0.8, 0.03);
  Result<GridPosterior> eager = GridPosterior::Create(grid, hyper, prior, basis);
  Result<GridPosterior> lazy = GridPosterior::Create(grid, hyper, prior, basis);
  ASSERT_TRUE(eager.ok() && lazy.ok());
  lazy->SetDeferredRows(5);
  const Eigen::MatrixXd draws = UniformPoints(40, 2, 9);
  std::vector<bool> eligible(700, true);
  for (int t = 0; t < 40; ++t) {
    const int arm = t % 6 == 5 ? 11 : static_cast<int>(draws(t, 0) * 700);
    const double y = std::sin(4.0 * grid(arm, 0)) + 0.2 * draws(t, 1);
    ASSERT_TRUE(eager->Observe(arm, y).ok());
    ASSERT_TRUE(lazy->Observe(arm, y).ok());
    // With a basis the dense reference does not apply; the eager posterior is the reference (its basis is
    // checked against numpy in affine_golden_test).
    Result<GridPosterior::Leaders> leaders = lazy->UclLeaders(2.0, {3, 5}, eligible, kTieTolerance);
    ASSERT_TRUE(leaders.ok());
    Result<Eigen::VectorXd> variance = eager->VarianceGivenPending({3, 5});
    ASSERT_TRUE(variance.ok());
    Eigen::Index best = 0;
    (eager->mean().array() + 2.0 * variance->array().max(0.0).sqrt()).maxCoeff(&best);
    ASSERT_EQ(leaders->arms.size(), 1u);
    EXPECT_EQ(leaders->arms[0], best) << "step " << t;
  }
  EXPECT_FALSE(lazy->VarianceGivenPending({3}).ok() && !lazy->synchronised());
  lazy->Synchronise();
  EXPECT_TRUE(lazy->synchronised());
  EXPECT_LT(testing::MaxRelativeError(lazy->mean(), eager->mean(), 1e-3), 1e-10);
  EXPECT_LT((lazy->variance() - eager->variance()).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_NEAR(lazy->LogMarginalLikelihood(), eager->LogMarginalLikelihood(), 1e-9);
}

TEST(LazyUcl, BadArgumentsAreRefusedByName) {
  const Eigen::MatrixXd grid = UniformPoints(50, 2, 4);
  Result<GridPosterior> created =
      GridPosterior::Create(grid, MakeHyper(Eigen::Vector2d(0.3, 0.3), 1.0, 0.05), Eigen::VectorXd::Zero(50));
  ASSERT_TRUE(created.ok());
  EXPECT_FALSE(created->UclLeaders(NAN, {}, std::vector<bool>(50, true), kTieTolerance).ok());
  EXPECT_FALSE(created->UclLeaders(1.0, {}, std::vector<bool>(49, true), kTieTolerance).ok());
  EXPECT_FALSE(created->UclLeaders(1.0, {}, std::vector<bool>(50, false), kTieTolerance).ok());
  Result<GridPosterior::Leaders> off_grid = created->UclLeaders(1.0, {50}, std::vector<bool>(50, true), kTieTolerance);
  ASSERT_FALSE(off_grid.ok());
  EXPECT_NE(off_grid.message().find("out of range"), std::string::npos) << off_grid.message();
}

}  // namespace
}  // namespace gaitopt::gp
