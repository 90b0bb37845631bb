// The Gaussian-process posterior over a discrete grid of arms, updated one observation at a time in
// O(n·M): n observations, M arms, d parameters.
//
// The state, for observations at arms a_1..a_n with values y and noise multipliers m:
//   L      the n x n lower Cholesky factor of K(X, X) + N, N = diag(noise_variance * m)
//   V      L^-1 K(X, grid), n x M (stored transposed, M x n, so that a new observation appends a column)
//   w      L^-1 (y - prior(X))                       (whitened residuals)
//   mean   prior + V^T w                              (posterior mean of f at every arm)
//   var    sf2 - colwise sum of V^2                   (posterior variance of f at every arm)
// Observe() borders L with one row, appends one row of V and updates mean and var from that row alone;
// Rebuild() recomputes everything from the observations, for new hyper-parameters.
//
// A basis H (M x p, optional) adds the fixed low-rank term H H^T to the kernel: k(a, b) = k_matern(a, b) +
// h_a . h_b. With H = [m_sim, 1] C, C the Cholesky factor of B, this is the linear mean rho * m_sim + b with
// (rho, b) ~ N(beta0, B) integrated out (Rasmussen and Williams, GPML §2.7; Kennedy and O'Hagan's
// autoregressive prior): the caller passes the prior mean H beta0 and the posterior stays exact, with
// every update below unchanged in cost but for O(p·M) per kernel row. BasisPosterior() gives the
// posterior of the coefficients.
//
// Conventions. Grid rows are in the study's scaled units; the caller standardises the outputs and supplies
// the prior mean over the grid. Observation i has noise variance noise_variance * multiplier_i (an arm
// summarised from k runs: multiplier 1/k). Arms may be observed any number of times. No jitter is added
// anywhere: when a new Cholesky pivot is not positive (noise far too small for a repeated arm), the call
// returns an error and the posterior is unchanged. variance() is the raw downdated value, which rounding can
// leave a hair below 0 (order 1e-16 sf2); stddev() clamps it at 0.
//
// Errors are values; nothing here throws on bad input (std::bad_alloc aside) or aborts. Not thread-safe:
// one writer at a time; const members may run concurrently with each other. Copyable and movable.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gait/status.h"
#include "server/gp/matern.h"

namespace gaitopt::gp {

struct Observation {
  int arm = 0;                    // row of the grid
  double y = 0.0;                 // standardised output (reward), same units as the prior mean
  double noise_multiplier = 1.0;  // > 0; this point's noise is noise_variance * noise_multiplier
};

class GridPosterior {
 public:
  // The prior: no observations, mean = prior_mean, variance = sf2 everywhere. grid is M x d (M >= 1,
  // d >= 1, finite), hyper must be Valid(d), prior_mean has M finite entries. Fails with a message
  // naming the argument otherwise.
  // basis: M x p (p >= 0) finite, or empty for none.
  static Result<GridPosterior> Create(Eigen::MatrixXd grid, const MaternHyper& hyper, Eigen::VectorXd prior_mean,
                                      Eigen::MatrixXd basis = Eigen::MatrixXd());

  // Conditions on y observed at `arm` with noise noise_variance * noise_multiplier, in O(n·M): one
  // kernel row over the grid, one gemv with the stored V, O(M) updates of mean and variance. Fails (and
  // changes nothing) when arm is out of range, y is not finite, the multiplier is not positive and finite,
  // or the new Cholesky pivot is not positive.
  Status Observe(int arm, double y, double noise_multiplier = 1.0);

  // Appends all of `batch` and recomputes the posterior from scratch (as Rebuild does): O(n^2·M) but
  // blocked, so faster than that many Observe calls when restoring many observations at once. The result
  // equals the sequential one to rounding, not bit for bit. All or nothing: on failure nothing changes.
  Status ObserveBatch(const std::vector<Observation>& batch);

  // Recomputes L, V, w, mean and var from the stored observations under new hyper-parameters (after a
  // refit): O(n^3 + n·M·d + n^2·M). Fails (and keeps the old hyper-parameters and state) when hyper is not
  // Valid for the grid or K(X, X) + N is not positive definite under it.
  Status Rebuild(const MaternHyper& hyper);

  // Preallocates room for `observations` in total so that Observe never reallocates V before then (V
  // otherwise grows by doubling, copying M·n doubles each time). Untouched capacity is not resident.
  void Reserve(int observations);

  // The posterior mean and variance of f at every arm (M entries), and sqrt(max(variance, 0)).
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& variance() const { return variance_; }
  Eigen::VectorXd stddev() const;

  // The posterior variance after also conditioning on a trial at each of `pending_arms` (repeats allowed)
  // as if it had been observed at the current mean with noise noise_variance * noise_multiplier: the mean
  // would not move, so only the variance is returned. O(p·(n + p)·M) time and M·p extra memory; the stored
  // state does not change. Fails when an arm is out of range, the multiplier is not positive and finite,
  // or a pivot is not positive.
  Result<Eigen::VectorXd> VarianceGivenPending(const std::vector<int>& pending_arms,
                                               double noise_multiplier = 1.0) const;

  // Keeps the posterior covariance column Cov(f(arm), f(grid)) (M entries) of each distinct arm of `arms`
  // and drops the others, computing the missing ones in one streaming pass over V (O(n·M) for any
  // number of them). Observe of a kept arm then needs no pass over V (its new row of V is that column over
  // the pivot), VarianceGivenPending of kept arms none either, and every kept column is downdated in O(M)
  // per observation. A bandit with trials in flight keeps its pending arms here: each trial then costs one
  // pass over V instead of two. Rebuild and ObserveBatch clear the cache.
  // Results agree with the uncached ones to rounding, and are a deterministic function of the call
  // sequence. Fails (and changes nothing) when an arm is off the grid.
  Status CachePendingColumns(const std::vector<int>& arms);
  std::size_t cached_columns() const { return column_cache_.size(); }

  // Deferred rows (lazy UCL). With SetDeferredRows(k), k > 0, Observe appends the observation to L and w
  // but computes its row of V only for the arm observed, leaving up to k rows to compute for the other arms
  // in one pass later (Synchronise, or the k+1-th deferred Observe): mean(), variance() and the cached
  // columns then hold the posterior as of synchronised_observations() observations, not all of them.
  // UclLeaders needs no synchronised state: it brings only the arms that can still win up to date.
  // VarianceGivenPending and CachePendingColumns synchronise first (CachePendingColumns keeps nothing while
  // rows are deferred). k = 0 (the default) is the eager posterior. Results agree with the eager ones to
  // rounding and are a deterministic function of the call sequence.
  void SetDeferredRows(int rows);
  // Computes every deferred row of V for every arm, updating mean and variance: one pass over V for all
  // of them (O(n·M·deferred)).
  void Synchronise();
  int synchronised_observations() const { return synchronised_; }
  bool synchronised() const { return synchronised_ == observation_count(); }

  // The arms whose Q = mean + quantile * sd given `pending_arms` (as VarianceGivenPending) is within
  // relative_tolerance * max(1, |max Q|) of the largest among `eligible` arms (M flags; at least one set),
  // in ascending order with their Q: the argmax of the UCL index and its ties, exactly as the full index
  // would give them (to rounding). Branch and bound: with the hyper-parameters fixed, Q at an arm last
  // brought up to date m observations ago is at most mean + sd * sqrt(|w_m..n|^2 + quantile^2) (Cauchy-
  // Schwarz on the deferred rows; pending arms only lower sd), so only arms whose bound reaches the best
  // value found are brought up to date, each in O(n * deferred). When more than kLeaderCandidateLimit arms
  // remain in contention (a bound too loose to prune, e.g. no data), it synchronises and ranks every arm.
  // A pending set whose covariance is not positive definite is left out, as UclOptimizer does. Fails when
  // quantile is not finite, an arm is off the grid, or `eligible` has the wrong size or no arm set.
  struct Leaders {
    std::vector<int> arms;
    std::vector<double> index;
    int evaluated = 0;       // arms brought up to date and evaluated exactly
    bool exhaustive = false; // every arm was ranked (the bound did not prune enough)
  };
  static constexpr int kLeaderCandidateLimit = 512;
  Result<Leaders> UclLeaders(double quantile, const std::vector<int>& pending_arms, const std::vector<bool>& eligible,
                             double relative_tolerance);

  // log p(y - prior(X) | X, hyper) of the observations so far (0 with none), from the stored L and w.
  double LogMarginalLikelihood() const;

  // The inputs of a hyper-parameter refit: X (n x d grid rows), y - prior(X), and the multipliers, to pass
  // to FitHyperparameters (gp_regression.h) before Rebuild.
  Eigen::MatrixXd ObservedInputs() const;
  Eigen::VectorXd ObservedResiduals() const;
  Eigen::VectorXd ObservedNoiseMultipliers() const;

  // The posterior of the basis coefficients c (prior N(0, I), so that the kernel's extra term is H c):
  // mean G^T w and covariance I - G^T G with G = L^-1 H(X). p = 0 gives empty results. O(n^2 p).
  struct Coefficients {
    Eigen::VectorXd mean;
    Eigen::MatrixXd covariance;
  };
  Coefficients BasisPosterior() const;
  const Eigen::MatrixXd& basis() const { return basis_; }
  // The observed arms' rows of the basis (n x p), for a refit's FitOptions::basis.
  Eigen::MatrixXd ObservedBasis() const;
  // k(arm, arm) before any observation: sf2 + |h_arm|^2.
  double PriorVariance(int arm) const;

  const std::vector<Observation>& observations() const { return observations_; }
  int arms() const { return static_cast<int>(grid_.rows()); }
  int dims() const { return static_cast<int>(grid_.cols()); }
  int observation_count() const { return static_cast<int>(observations_.size()); }
  const Eigen::MatrixXd& grid() const { return grid_; }
  const Eigen::VectorXd& prior_mean() const { return prior_mean_; }
  const MaternHyper& hyper() const { return hyper_; }
  // Bytes held by the posterior's matrices, capacity included (V dominates: 8·M·capacity).
  std::size_t MemoryBytes() const;


 private:
  GridPosterior() = default;
  // Ok when the observation's arm is on the grid, y is finite and the multiplier positive and finite.
  Status CheckObservation(const Observation& observation) const;
  void EnsureCapacity(Eigen::Index observations);
  void SetHyper(const MaternHyper& hyper);
  // Recomputes the state from observations_ under hyper_, given the Cholesky factor of K(X, X) + N.
  void RecomputeFrom(const Eigen::MatrixXd& cholesky_lower);
  // out(i) = k(g_arm, g_{begin+i}), basis term included, for the arms [begin, begin + out.size()).
  void KernelRowRange(Eigen::Index begin, int arm, Eigen::Ref<Eigen::VectorXd> out) const;
  // The cached covariance column of `arm`, or null.
  const Eigen::VectorXd* CachedColumn(int arm) const;
  // Cov(f(arms[j]), f(grid)) as column j (M x arms.size()), from one streaming pass over V.
  Eigen::MatrixXd CovarianceColumns(const std::vector<int>& arms) const;

  Eigen::MatrixXd grid_;         // M x d, scaled units
  Eigen::MatrixXd scaled_grid_;  // ScalePoints(grid_, length scales), for MaternRowScaled
  Eigen::VectorXd prior_mean_;   // M
  Eigen::MatrixXd basis_;        // M x p, p = 0 without a basis
  MaternHyper hyper_;
  std::vector<Observation> observations_;
  Eigen::MatrixXd cholesky_;     // capacity x capacity; the top-left n x n is L
  Eigen::VectorXd whitened_;     // capacity; the first n entries are w
  Eigen::MatrixXd cross_;        // M x capacity; the first n columns are V^T
  Eigen::VectorXd mean_;         // M
  Eigen::VectorXd variance_;     // M
  std::vector<std::pair<int, Eigen::VectorXd>> column_cache_;  // (arm, its covariance column), CachePendingColumns

  // Deferred rows. V's rows [synchronised_, n) exist only for the arms in fresh_arms_, which hold them (and
  // their mean and variance) up to `through` observations.
  struct FreshArm {
    int arm = 0;
    int through = 0;            // rows [synchronised_, through) are in `rows`
    std::vector<double> rows;   // V(synchronised_ + k, arm)
    double mean = 0.0, variance = 0.0;  // as of `through` observations
  };
  // Observe without the pass over V (SetDeferredRows).
  Status ObserveDeferred(const Observation& observation);
  // The arm brought up to date through every observation: its rows of V computed from the stored ones.
  FreshArm& BringUpToDate(int arm);
  // V(j, arm) for j < n, from the stored rows or the arm's fresh ones (BringUpToDate first).
  Eigen::VectorXd ColumnOfV(int arm, const FreshArm& fresh) const;
  double KernelValue(int a, int b) const;
  void ForgetFreshArms();
  int deferred_limit_ = 0;
  int synchronised_ = 0;        // rows of V computed for every arm
  std::vector<FreshArm> fresh_arms_;
  std::vector<int> fresh_index_;  // arm -> its position in fresh_arms_, or -1 (sized M on first use)
};

}  // namespace gaitopt::gp
