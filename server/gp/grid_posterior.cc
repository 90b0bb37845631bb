#include "server/gp/grid_posterior.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <iterator>
#include <limits>
#include <numbers>
#include <string>
#include <utility>

#include <Eigen/Cholesky>

#include "server/gp/detail/stream_kernels.h"

namespace gaitopt::gp {
namespace {

using detail::SubtractColumnsTimes;
using detail::SubtractColumnsTimesTwo;

bool PositiveFinite(double value) { return std::isfinite(value) && value > 0.0; }

Status PivotError(int arm, double pivot_squared) {
  return Status::InvalidArgument("posterior covariance is not positive definite at arm " + std::to_string(arm) +
                       " (Cholesky pivot^2 = " + std::to_string(pivot_squared) +
                       "); the noise variance is too small for this many repeats");
}

// Arms per block when streaming over V (M x n): about 2 MiB of V per block (measured best on this
// machine between 256 KiB and 4 MiB), so that a block read once
// from memory serves every column computed from it while it sits in cache.
Eigen::Index StreamBlockRows(Eigen::Index observations) {
  constexpr Eigen::Index kBlockDoubles = 262144;
  return std::max<Eigen::Index>(64, kBlockDoubles / std::max<Eigen::Index>(observations, 1)) / 8 * 8;
}

// Arms per block of the from-scratch rebuild: about 512 KiB of V, which stays in L2 through the n passes
// of the forward substitution over it.
Eigen::Index RebuildBlockRows(Eigen::Index observations) {
  constexpr Eigen::Index kBlockDoubles = 65536;
  return std::max<Eigen::Index>(64, kBlockDoubles / std::max<Eigen::Index>(observations, 1)) / 8 * 8;
}

}  // namespace

Result<GridPosterior> GridPosterior::Create(Eigen::MatrixXd grid, const MaternHyper& hyper,
                                            Eigen::VectorXd prior_mean, Eigen::MatrixXd basis) {
  if (grid.rows() < 1 || grid.cols() < 1) return Status::InvalidArgument("grid must have at least one arm and one column");
  if (!grid.allFinite()) return Status::InvalidArgument("grid has a value that is not finite");
  if (prior_mean.size() != grid.rows()) {
    return Status::InvalidArgument("prior_mean has " + std::to_string(prior_mean.size()) + " entries; the grid has " +
                         std::to_string(grid.rows()) + " arms");
  }
  if (!prior_mean.allFinite()) return Status::InvalidArgument("prior_mean has a value that is not finite");
  std::string why;
  if (!hyper.Valid(static_cast<int>(grid.cols()), &why)) return Status::InvalidArgument("hyper-parameters: " + why);
  if (basis.cols() > 0 && (basis.rows() != grid.rows() || !basis.allFinite()))
    return Status::InvalidArgument("basis must have one finite row per arm (" + std::to_string(grid.rows()) + "), got " +
                         std::to_string(basis.rows()));
  if (basis.cols() == 0) basis.resize(grid.rows(), 0);

  GridPosterior posterior;
  posterior.grid_ = std::move(grid);
  posterior.prior_mean_ = std::move(prior_mean);
  posterior.basis_ = std::move(basis);
  posterior.SetHyper(hyper);
  posterior.cross_.resize(posterior.grid_.rows(), 0);
  posterior.mean_ = posterior.prior_mean_;
  posterior.variance_ =
      (hyper.signal_variance + posterior.basis_.rowwise().squaredNorm().array()).matrix();
  return posterior;
}

Status GridPosterior::CheckObservation(const Observation& observation) const {
  if (observation.arm < 0 || observation.arm >= grid_.rows()) {
    return Status::InvalidArgument("arm " + std::to_string(observation.arm) + " is out of range [0, " +
                         std::to_string(grid_.rows()) + ")");
  }
  if (!std::isfinite(observation.y)) return Status::InvalidArgument("observed value y is not finite");
  if (!PositiveFinite(observation.noise_multiplier)) {
    return Status::InvalidArgument("noise_multiplier must be positive and finite (got " +
                         std::to_string(observation.noise_multiplier) + ")");
  }
  return Status::Ok();
}

void GridPosterior::SetHyper(const MaternHyper& hyper) {
  hyper_ = hyper;
  scaled_grid_ = ScalePoints(grid_, hyper_.length_scales);
}

void GridPosterior::Reserve(int observations) {
  if (observations > cross_.cols()) {
    cross_.conservativeResize(grid_.rows(), observations);
    cholesky_.conservativeResize(observations, observations);
    whitened_.conservativeResize(observations);
  }
}

void GridPosterior::EnsureCapacity(Eigen::Index observations) {
  if (observations <= cross_.cols()) return;
  Reserve(static_cast<int>(std::max<Eigen::Index>({observations, 2 * cross_.cols(), 8})));
}

Status GridPosterior::Observe(int arm, double y, double noise_multiplier) {
  const Observation observation{arm, y, noise_multiplier};
  if (Status status = CheckObservation(observation); !status.ok()) return status;
  if (deferred_limit_ > 0) {
    if (observation_count() - synchronised_ >= deferred_limit_) Synchronise();
    return ObserveDeferred(observation);
  }
  Synchronise();  // rows deferred before deferral was turned off
  const Eigen::Index n = static_cast<Eigen::Index>(observations_.size());

  // Bordered Cholesky: the new row of L is l = L^-1 k(X, x_arm), which is column `arm` of V already.
  // (Before the first observation V has no columns; taking a row of it would offset its null data.)
  const Eigen::VectorXd border = n == 0 ? Eigen::VectorXd() : Eigen::VectorXd(cross_.row(arm).head(n).transpose());
  const Eigen::VectorXd* cached = CachedColumn(arm);
  // sf2 + noise - |l|^2 in this order (a cached column gives |l|^2 as sf2 - Cov(arm, arm)), so that a noise
  // below sf2's rounding is lost the same way on both paths and a repeat it cannot carry fails.
  const double prior_variance = PriorVariance(arm);
  const double explained = cached ? prior_variance - (*cached)(arm) : border.squaredNorm();
  const double pivot_squared = prior_variance + hyper_.noise_variance * noise_multiplier - explained;
  if (!PositiveFinite(pivot_squared)) return PivotError(arm, pivot_squared);
  const double pivot = std::sqrt(pivot_squared);

  EnsureCapacity(n + 1);
  // w gains one entry by forward substitution.
  const double whitened = (y - prior_mean_(arm) - border.dot(whitened_.head(n))) / pivot;
  // The new row of V, (k(x_arm, grid) - l^T V) / pivot, written as column n of V^T, and the updates of
  // mean and variance by that row alone, in one streaming pass over V block by block of arms.
  auto row = cross_.col(n);
  const Eigen::Index block = StreamBlockRows(n);
  for (Eigen::Index begin = 0; begin < grid_.rows(); begin += block) {
    const Eigen::Index count = std::min(block, grid_.rows() - begin);
    auto segment = row.segment(begin, count);
    if (cached) {
      segment = cached->segment(begin, count);
    } else {
      KernelRowRange(begin, arm, segment);
      SubtractColumnsTimes(cross_.data() + begin, cross_.rows(), count, n, border.data(), segment.data());
    }
    segment /= pivot;
    mean_.segment(begin, count) += whitened * segment;
    variance_.segment(begin, count) -= segment.cwiseAbs2();
  }

  // Every cached covariance column loses the part the new observation explains.
  for (auto& [cached_arm, column] : column_cache_) column -= row(cached_arm) * row;
  cholesky_.row(n).head(n) = border.transpose();
  cholesky_.col(n).head(n).setZero();
  cholesky_(n, n) = pivot;
  whitened_(n) = whitened;
  observations_.push_back(observation);
  synchronised_ = observation_count();
  ForgetFreshArms();  // their mean and variance predate this observation
  return Status::Ok();
}

Status GridPosterior::ObserveBatch(const std::vector<Observation>& batch) {
  for (const Observation& observation : batch) {
    if (Status status = CheckObservation(observation); !status.ok()) return status;
  }
  const std::size_t old_count = observations_.size();
  observations_.insert(observations_.end(), batch.begin(), batch.end());
  Status status = Rebuild(hyper_);
  if (!status.ok()) observations_.resize(old_count);
  return status;
}

Status GridPosterior::Rebuild(const MaternHyper& hyper) {
  std::string why;
  if (!hyper.Valid(dims(), &why)) return Status::InvalidArgument("hyper-parameters: " + why);
  const Eigen::Index n = static_cast<Eigen::Index>(observations_.size());
  Eigen::MatrixXd covariance = KernelMatrix(ObservedInputs(), ObservedInputs(), hyper);
  if (basis_.cols() > 0) {
    const Eigen::MatrixXd observed_basis = ObservedBasis();
    covariance.noalias() += observed_basis * observed_basis.transpose();
  }
  covariance.diagonal() += hyper.noise_variance * ObservedNoiseMultipliers();
  const Eigen::LLT<Eigen::MatrixXd> llt(covariance);
  const auto diagonal = llt.matrixLLT().diagonal();
  if (n > 0 && (llt.info() != Eigen::Success || !diagonal.allFinite() || (diagonal.array() <= 0.0).any())) {
    return Status::InvalidArgument("K(X, X) + noise is not positive definite under the new hyper-parameters");
  }
  SetHyper(hyper);
  RecomputeFrom(llt.matrixL());
  return Status::Ok();
}

void GridPosterior::RecomputeFrom(const Eigen::MatrixXd& cholesky_lower) {
  column_cache_.clear();
  ForgetFreshArms();
  synchronised_ = observation_count();
  const Eigen::Index n = static_cast<Eigen::Index>(observations_.size());
  EnsureCapacity(n);
  cholesky_.topLeftCorner(n, n) = cholesky_lower;
  const auto lower = cholesky_.topLeftCorner(n, n).triangularView<Eigen::Lower>();
  whitened_.head(n) = ObservedResiduals();
  lower.solveInPlace(whitened_.head(n));
  const Eigen::MatrixXd lower_t = cholesky_lower.transpose();  // row j of L contiguous

  // V^T = K(grid, X) L^-T, block by block of arms: the block's n kernel columns, their forward
  // substitution, and its mean and variance, all while the block sits in cache, so that no M x n
  // temporary exists and V is written once.
  const Eigen::Index block = RebuildBlockRows(n);
  for (Eigen::Index begin = 0; begin < grid_.rows(); begin += block) {
    const Eigen::Index count = std::min(block, grid_.rows() - begin);
    auto cross = cross_.block(begin, 0, count, n);
    for (Eigen::Index i = 0; i < n; ++i) KernelRowRange(begin, observations_[static_cast<std::size_t>(i)].arm, cross.col(i));
    if (n > 0) detail::ForwardSubstituteColumns(cross.data(), cross_.rows(), count, n, lower_t.data());
    mean_.segment(begin, count) = prior_mean_.segment(begin, count) + cross * whitened_.head(n);
    variance_.segment(begin, count) =
        (hyper_.signal_variance + basis_.middleRows(begin, count).rowwise().squaredNorm().array() -
         cross.rowwise().squaredNorm().array()).matrix();
  }
}

Eigen::VectorXd GridPosterior::stddev() const { return variance_.cwiseMax(0.0).cwiseSqrt(); }

Result<Eigen::VectorXd> GridPosterior::VarianceGivenPending(const std::vector<int>& pending_arms,
                                                            double noise_multiplier) const {
  if (!synchronised()) return Status::InvalidArgument("the posterior has deferred rows; Synchronise first");
  for (int arm : pending_arms) {
    if (Status status = CheckObservation({arm, 0.0, noise_multiplier}); !status.ok()) return status;
  }
  const Eigen::Index p = static_cast<Eigen::Index>(pending_arms.size());
  Eigen::VectorXd variance = variance_;
  if (p == 0) return variance;
  // Extra rows of V for the pending arms, as Observe would append them (stored transposed, M x p): first
  // the raw rows, the covariance columns Cov(f(P_j), f(grid)), cached or from one pass over V ...
  Eigen::MatrixXd pending_cross(grid_.rows(), p);
  std::vector<int> missing;
  std::vector<Eigen::Index> missing_at;
  for (Eigen::Index j = 0; j < p; ++j) {
    const int arm = pending_arms[static_cast<std::size_t>(j)];
    if (const Eigen::VectorXd* cached = CachedColumn(arm)) {
      pending_cross.col(j) = *cached;
    } else {
      missing.push_back(arm);
      missing_at.push_back(j);
    }
  }
  if (!missing.empty()) {
    const Eigen::MatrixXd fresh = CovarianceColumns(missing);
    for (std::size_t k = 0; k < missing.size(); ++k) pending_cross.col(missing_at[k]) = fresh.col(static_cast<Eigen::Index>(k));
  }
  // ... then the bordered Cholesky of the pending block: row j also removes rows 0..j-1, O(M p^2).
  for (Eigen::Index j = 0; j < p; ++j) {
    const int arm = pending_arms[static_cast<std::size_t>(j)];
    const Eigen::VectorXd pending_border = pending_cross.row(arm).head(j).transpose();
    const double prior_variance = PriorVariance(arm);
    const double pivot_squared = prior_variance + hyper_.noise_variance * noise_multiplier -
                                 (prior_variance - pending_cross(arm, j)) - pending_border.squaredNorm();
    if (!PositiveFinite(pivot_squared)) return PivotError(arm, pivot_squared);
    auto row = pending_cross.col(j);
    if (j > 0) row.noalias() -= pending_cross.leftCols(j) * pending_border;
    row /= std::sqrt(pivot_squared);
    variance -= row.cwiseAbs2();
  }
  return variance;
}

Eigen::MatrixXd GridPosterior::CovarianceColumns(const std::vector<int>& arms) const {
  const Eigen::Index n = static_cast<Eigen::Index>(observations_.size());
  const Eigen::Index p = static_cast<Eigen::Index>(arms.size());
  Eigen::MatrixXd borders(n, p), columns(grid_.rows(), p);
  if (n > 0)  // before the first observation V has no columns (and no data to take rows of)
    for (Eigen::Index j = 0; j < p; ++j) borders.col(j) = cross_.row(arms[static_cast<std::size_t>(j)]).head(n).transpose();
  // k(P_j, grid) - l_j^T V, block by block of arms so that a block of V read once serves every column.
  const Eigen::Index block = StreamBlockRows(n);
  for (Eigen::Index begin = 0; begin < grid_.rows(); begin += block) {
    const Eigen::Index count = std::min(block, grid_.rows() - begin);
    for (Eigen::Index j = 0; j < p; ++j) {
      KernelRowRange(begin, arms[static_cast<std::size_t>(j)], columns.col(j).segment(begin, count));
    }
    Eigen::Index j = 0;
    for (; j + 2 <= p; j += 2) {
      SubtractColumnsTimesTwo(cross_.data() + begin, cross_.rows(), count, n, borders.col(j).data(),
                              borders.col(j + 1).data(), columns.col(j).data() + begin,
                              columns.col(j + 1).data() + begin);
    }
    if (j < p) {
      SubtractColumnsTimes(cross_.data() + begin, cross_.rows(), count, n, borders.col(j).data(),
                           columns.col(j).data() + begin);
    }
  }
  return columns;
}

void GridPosterior::KernelRowRange(Eigen::Index begin, int arm, Eigen::Ref<Eigen::VectorXd> out) const {
  MaternRowScaledRange(scaled_grid_, begin, scaled_grid_.row(arm).transpose(), hyper_.signal_variance, out);
  if (basis_.cols() > 0) out.noalias() += basis_.middleRows(begin, out.size()) * basis_.row(arm).transpose();
}

double GridPosterior::PriorVariance(int arm) const {
  return basis_.cols() > 0 ? hyper_.signal_variance + basis_.row(arm).squaredNorm() : hyper_.signal_variance;
}

Eigen::MatrixXd GridPosterior::ObservedBasis() const {
  Eigen::MatrixXd rows(static_cast<Eigen::Index>(observations_.size()), basis_.cols());
  for (std::size_t i = 0; i < observations_.size(); ++i)
    rows.row(static_cast<Eigen::Index>(i)) = basis_.row(observations_[i].arm);
  return rows;
}

GridPosterior::Coefficients GridPosterior::BasisPosterior() const {
  const Eigen::Index n = static_cast<Eigen::Index>(observations_.size());
  const Eigen::Index p = basis_.cols();
  Coefficients coefficients{Eigen::VectorXd::Zero(p), Eigen::MatrixXd::Identity(p, p)};
  if (p == 0 || n == 0) return coefficients;
  Eigen::MatrixXd whitened_basis = ObservedBasis();  // G = L^-1 H(X)
  cholesky_.topLeftCorner(n, n).triangularView<Eigen::Lower>().solveInPlace(whitened_basis);
  coefficients.mean = whitened_basis.transpose() * whitened_.head(n);
  coefficients.covariance -= whitened_basis.transpose() * whitened_basis;
  return coefficients;
}

const Eigen::VectorXd* GridPosterior::CachedColumn(int arm) const {
  for (const auto& [cached_arm, column] : column_cache_)
    if (cached_arm == arm) return &column;
  return nullptr;
}

Status GridPosterior::CachePendingColumns(const std::vector<int>& arms) {
  for (int arm : arms) {
    if (Status status = CheckObservation({arm, 0.0, 1.0}); !status.ok()) return status;
  }
  if (deferred_limit_ > 0) {  // a cached column would need every deferred row
    column_cache_.clear();
    return Status::Ok();
  }
  std::vector<std::pair<int, Eigen::VectorXd>> kept;
  std::vector<int> missing;
  for (int arm : arms) {
    const auto same = [arm](const auto& entry) { return entry.first == arm; };
    if (std::any_of(kept.begin(), kept.end(), same) || std::find(missing.begin(), missing.end(), arm) != missing.end())
      continue;
    auto found = std::find_if(column_cache_.begin(), column_cache_.end(), same);
    if (found != column_cache_.end()) {
      kept.push_back(std::move(*found));
    } else {
      missing.push_back(arm);
    }
  }
  if (!missing.empty()) {
    const Eigen::MatrixXd fresh = CovarianceColumns(missing);
    for (std::size_t k = 0; k < missing.size(); ++k) kept.emplace_back(missing[k], fresh.col(static_cast<Eigen::Index>(k)));
  }
  column_cache_ = std::move(kept);
  return Status::Ok();
}

double GridPosterior::LogMarginalLikelihood() const {
  const Eigen::Index n = static_cast<Eigen::Index>(observations_.size());
  if (n == 0) return 0.0;
  return -0.5 * whitened_.head(n).squaredNorm() -
         cholesky_.topLeftCorner(n, n).diagonal().array().log().sum() -
         0.5 * static_cast<double>(n) * std::log(2.0 * std::numbers::pi);
}

Eigen::MatrixXd GridPosterior::ObservedInputs() const {
  Eigen::MatrixXd inputs(static_cast<Eigen::Index>(observations_.size()), grid_.cols());
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    inputs.row(static_cast<Eigen::Index>(i)) = grid_.row(observations_[i].arm);
  }
  return inputs;
}

Eigen::VectorXd GridPosterior::ObservedResiduals() const {
  Eigen::VectorXd residuals(static_cast<Eigen::Index>(observations_.size()));
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    residuals(static_cast<Eigen::Index>(i)) = observations_[i].y - prior_mean_(observations_[i].arm);
  }
  return residuals;
}

Eigen::VectorXd GridPosterior::ObservedNoiseMultipliers() const {
  Eigen::VectorXd multipliers(static_cast<Eigen::Index>(observations_.size()));
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    multipliers(static_cast<Eigen::Index>(i)) = observations_[i].noise_multiplier;
  }
  return multipliers;
}

std::size_t GridPosterior::MemoryBytes() const {
  const auto doubles = grid_.size() + scaled_grid_.size() + prior_mean_.size() + basis_.size() + cholesky_.size() +
                       whitened_.size() + cross_.size() + mean_.size() + variance_.size() +
                       hyper_.length_scales.size();
  auto cached = static_cast<Eigen::Index>(column_cache_.size()) * grid_.rows();
  for (const FreshArm& fresh : fresh_arms_) cached += static_cast<Eigen::Index>(fresh.rows.capacity());
  cached += static_cast<Eigen::Index>(fresh_index_.capacity() / 2);
  return static_cast<std::size_t>(doubles + cached) * sizeof(double) + observations_.capacity() * sizeof(Observation);
}

// --- Deferred rows and lazy UCL ----------------------------------------------------------------------

void GridPosterior::SetDeferredRows(int rows) {
  deferred_limit_ = std::max(0, rows);
  if (deferred_limit_ > 0) column_cache_.clear();
}

double GridPosterior::KernelValue(int a, int b) const {
  const double s2 = (scaled_grid_.row(a) - scaled_grid_.row(b)).squaredNorm();
  double value = Matern52FromScaledSquare(s2, hyper_.signal_variance);
  if (basis_.cols() > 0) value += basis_.row(a).dot(basis_.row(b));
  return value;
}

GridPosterior::FreshArm& GridPosterior::BringUpToDate(int arm) {
  if (fresh_index_.empty()) fresh_index_.assign(static_cast<std::size_t>(arms()), -1);
  int& position = fresh_index_[static_cast<std::size_t>(arm)];
  if (position < 0) {
    position = static_cast<int>(fresh_arms_.size());
    fresh_arms_.push_back({arm, synchronised_, {}, mean_(arm), variance_(arm)});
  }
  FreshArm& fresh = fresh_arms_[static_cast<std::size_t>(position)];
  // Forward substitution of the arm's kernel column through the rows it lacks: V(j, arm) =
  // (k(x_j, arm) - L(j, :j) V(:j, arm)) / L(j, j).
  for (int j = fresh.through; j < observation_count(); ++j) {
    double value = KernelValue(observations_[static_cast<std::size_t>(j)].arm, arm);
    for (int k = 0; k < synchronised_; ++k) value -= cholesky_(j, k) * cross_(arm, k);
    for (int k = synchronised_; k < j; ++k) value -= cholesky_(j, k) * fresh.rows[static_cast<std::size_t>(k - synchronised_)];
    value /= cholesky_(j, j);
    fresh.rows.push_back(value);
    fresh.mean += whitened_(j) * value;
    fresh.variance -= value * value;
  }
  fresh.through = observation_count();
  return fresh;
}

Eigen::VectorXd GridPosterior::ColumnOfV(int arm, const FreshArm& fresh) const {
  Eigen::VectorXd column(observation_count());
  for (int k = 0; k < synchronised_; ++k) column(k) = cross_(arm, k);
  for (int k = synchronised_; k < observation_count(); ++k) column(k) = fresh.rows[static_cast<std::size_t>(k - synchronised_)];
  return column;
}

Status GridPosterior::ObserveDeferred(const Observation& observation) {
  const Eigen::Index n = observation_count();
  const Eigen::VectorXd border = ColumnOfV(observation.arm, BringUpToDate(observation.arm));
  const double pivot_squared =
      PriorVariance(observation.arm) + hyper_.noise_variance * observation.noise_multiplier - border.squaredNorm();
  if (!PositiveFinite(pivot_squared)) return PivotError(observation.arm, pivot_squared);
  const double pivot = std::sqrt(pivot_squared);
  EnsureCapacity(n + 1);
  cholesky_.row(n).head(n) = border.transpose();
  cholesky_.col(n).head(n).setZero();
  cholesky_(n, n) = pivot;
  whitened_(n) = (observation.y - prior_mean_(observation.arm) - border.dot(whitened_.head(n))) / pivot;
  observations_.push_back(observation);
  return Status::Ok();
}

void GridPosterior::Synchronise() {
  const Eigen::Index n = observation_count();
  const Eigen::Index first = synchronised_;
  if (first >= n) return;
  std::vector<Eigen::VectorXd> lower_rows;  // L(j, :j), contiguous
  for (Eigen::Index j = first; j < n; ++j) lower_rows.emplace_back(cholesky_.row(j).head(j).transpose());
  // Every deferred row for a block of arms while the block sits in cache: one pass over V for all of them.
  const Eigen::Index block = StreamBlockRows(n);
  for (Eigen::Index begin = 0; begin < grid_.rows(); begin += block) {
    const Eigen::Index count = std::min(block, grid_.rows() - begin);
    for (Eigen::Index j = first; j < n; ++j) {
      auto segment = cross_.col(j).segment(begin, count);
      KernelRowRange(begin, observations_[static_cast<std::size_t>(j)].arm, segment);
      SubtractColumnsTimes(cross_.data() + begin, cross_.rows(), count, j, lower_rows[static_cast<std::size_t>(j - first)].data(),
                           segment.data());
      segment /= cholesky_(j, j);
      mean_.segment(begin, count) += whitened_(j) * segment;
      variance_.segment(begin, count) -= segment.cwiseAbs2();
    }
  }
  synchronised_ = static_cast<int>(n);
  ForgetFreshArms();
}

void GridPosterior::ForgetFreshArms() {
  for (const FreshArm& fresh : fresh_arms_) fresh_index_[static_cast<std::size_t>(fresh.arm)] = -1;
  fresh_arms_.clear();
}

Result<GridPosterior::Leaders> GridPosterior::UclLeaders(double quantile, const std::vector<int>& pending_arms,
                                                         const std::vector<bool>& eligible,
                                                         double relative_tolerance) {
  if (!std::isfinite(quantile)) return Status::InvalidArgument("the UCL quantile is not finite");
  if (eligible.size() != static_cast<std::size_t>(arms()) || std::find(eligible.begin(), eligible.end(), true) == eligible.end())
    return Status::InvalidArgument("eligible must flag at least one of the " + std::to_string(arms()) + " arms");
  for (int arm : pending_arms)
    if (Status status = CheckObservation({arm, 0.0, 1.0}); !status.ok()) return status;
  const int n = observation_count();

  // The pending block: Cov(P, P) + noise, its Cholesky factor, and V's columns at the pending arms.
  std::vector<Eigen::VectorXd> pending_columns;
  Eigen::LLT<Eigen::MatrixXd> pending_factor;
  bool with_pending = !pending_arms.empty();
  if (with_pending) {
    const auto p = static_cast<Eigen::Index>(pending_arms.size());
    for (int arm : pending_arms) pending_columns.push_back(ColumnOfV(arm, BringUpToDate(arm)));
    Eigen::MatrixXd covariance(p, p);
    for (Eigen::Index a = 0; a < p; ++a)
      for (Eigen::Index b = 0; b <= a; ++b)
        covariance(a, b) = covariance(b, a) =
            KernelValue(pending_arms[static_cast<std::size_t>(a)], pending_arms[static_cast<std::size_t>(b)]) -
            pending_columns[static_cast<std::size_t>(a)].dot(pending_columns[static_cast<std::size_t>(b)]);
    covariance.diagonal().array() += hyper_.noise_variance;
    pending_factor.compute(covariance);
    with_pending = pending_factor.info() == Eigen::Success && pending_factor.matrixLLT().diagonal().minCoeff() > 0.0;
  }
  // The exact index of one arm, brought up to date.
  const auto exact = [&](int arm) {
    FreshArm& fresh = BringUpToDate(arm);
    double variance = fresh.variance;
    if (with_pending) {
      const Eigen::VectorXd column = ColumnOfV(arm, fresh);
      Eigen::VectorXd cross(static_cast<Eigen::Index>(pending_arms.size()));
      for (std::size_t j = 0; j < pending_arms.size(); ++j)
        cross(static_cast<Eigen::Index>(j)) = KernelValue(arm, pending_arms[j]) - column.dot(pending_columns[j]);
      pending_factor.matrixL().solveInPlace(cross);
      variance -= cross.squaredNorm();
    }
    return fresh.mean + quantile * std::sqrt(std::max(variance, 0.0));
  };

  // The bound of every arm from its synchronised state.
  const double deferred_squares = whitened_.segment(synchronised_, n - synchronised_).squaredNorm();
  const double spread = std::sqrt(deferred_squares + quantile * quantile);
  const auto bound = [&](Eigen::Index arm) { return mean_(arm) + std::sqrt(std::max(variance_(arm), 0.0)) * spread; };

  Leaders leaders;
  std::vector<std::pair<int, double>> evaluated;  // (arm, exact Q)
  const auto threshold = [&](double best) { return best - relative_tolerance * std::max(1.0, std::abs(best)); };
  // The few arms of the largest bounds first, to set a best value to prune against.
  constexpr std::size_t kFirst = 16;
  std::vector<std::pair<double, int>> top;  // a min-heap of (bound, arm)
  for (Eigen::Index arm = 0; arm < arms(); ++arm) {
    if (!eligible[static_cast<std::size_t>(arm)]) continue;
    const double b = bound(arm);
    if (top.size() < kFirst) {
      top.emplace_back(b, static_cast<int>(arm));
      std::push_heap(top.begin(), top.end(), std::greater<>());
    } else if (b > top.front().first) {
      std::pop_heap(top.begin(), top.end(), std::greater<>());
      top.back() = {b, static_cast<int>(arm)};
      std::push_heap(top.begin(), top.end(), std::greater<>());
    }
  }
  double best = -std::numeric_limits<double>::infinity();
  std::vector<bool> done(static_cast<std::size_t>(arms()), false);
  for (const auto& [b, arm] : top) {
    evaluated.emplace_back(arm, exact(arm));
    done[static_cast<std::size_t>(arm)] = true;
    best = std::max(best, evaluated.back().second);
  }
  std::vector<int> contenders;
  const double cut = threshold(best);
  for (Eigen::Index arm = 0; arm < arms(); ++arm)
    if (eligible[static_cast<std::size_t>(arm)] && !done[static_cast<std::size_t>(arm)] && bound(arm) >= cut)
      contenders.push_back(static_cast<int>(arm));

  if (contenders.size() > static_cast<std::size_t>(kLeaderCandidateLimit)) {
    // Too loose to prune: every arm, the eager way.
    Synchronise();
    evaluated.clear();
    Eigen::VectorXd variance = variance_;
    if (with_pending) {
      Result<Eigen::VectorXd> given = VarianceGivenPending(pending_arms);
      if (given.ok()) variance = std::move(given).value();
    }
    best = -std::numeric_limits<double>::infinity();
    for (Eigen::Index arm = 0; arm < arms(); ++arm) {
      if (!eligible[static_cast<std::size_t>(arm)]) continue;
      evaluated.emplace_back(static_cast<int>(arm), mean_(arm) + quantile * std::sqrt(std::max(variance(arm), 0.0)));
      best = std::max(best, evaluated.back().second);
    }
    leaders.exhaustive = true;
  } else {
    for (int arm : contenders) {
      if (bound(arm) < threshold(best)) continue;  // pruned by a better value found meanwhile
      evaluated.emplace_back(arm, exact(arm));
      best = std::max(best, evaluated.back().second);
    }
  }
  leaders.evaluated = static_cast<int>(evaluated.size());
  std::sort(evaluated.begin(), evaluated.end());
  const double final_cut = threshold(best);
  for (const auto& [arm, q] : evaluated) {
    if (q < final_cut) continue;
    leaders.arms.push_back(arm);
    leaders.index.push_back(q);
  }
  return leaders;
}

}  // namespace gaitopt::gp
