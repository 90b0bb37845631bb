#include "server/ucl.h"

#include "query/posterior_snapshot.h"

#include <nlohmann/json.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "server/ucl_index.h"

namespace gaitopt::server {
namespace {

using nlohmann::json;

// Rows of the grid per kernel block when computing the prior mean: bounds its rows x n workspace.
constexpr Eigen::Index kPredictWorkspaceDoubles = 4 << 20;

// The prior GP's posterior mean at every arm, K(grid, X) (K(X, X) + N)^-1 y: one Cholesky of the n prior
// arms, then kernel blocks of grid rows times that vector (the prior's variance is not needed).
Result<Eigen::VectorXd> PriorMeanOverGrid(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                          const Eigen::VectorXd& multipliers, const gp::MaternHyper& hyper,
                                          const Eigen::MatrixXd& grid) {
  Eigen::MatrixXd covariance = gp::KernelMatrix(x, x, hyper);
  covariance.diagonal() += hyper.noise_variance * multipliers;
  const Eigen::LLT<Eigen::MatrixXd> llt(covariance);
  if (llt.info() != Eigen::Success)
    return Status::InvalidArgument("prior mean over the grid: the prior's kernel matrix is not positive definite");
  const Eigen::VectorXd alpha = llt.solve(y);
  if (!alpha.allFinite()) return Status::InvalidArgument("prior mean over the grid: the prior's kernel solve is not finite");
  Eigen::VectorXd mean(grid.rows());
  const Eigen::Index block = std::max<Eigen::Index>(1, kPredictWorkspaceDoubles / std::max<Eigen::Index>(1, x.rows()));
  for (Eigen::Index start = 0; start < grid.rows(); start += block) {
    const Eigen::Index rows = std::min(block, grid.rows() - start);
    mean.segment(start, rows).noalias() = gp::KernelMatrix(grid.middleRows(start, rows), x, hyper) * alpha;
  }
  return mean;
}

// The mode of a hyper-parameter prior: a deterministic start of every fit.
gp::MaternHyper ModeOf(const gp::HyperPrior& prior) {
  gp::MaternHyper mode;
  mode.length_scales = prior.log_length_scale_mean.array().exp().matrix();
  mode.signal_variance = std::exp(prior.log_signal_variance_mean);
  mode.noise_variance = std::exp(prior.log_noise_variance_mean);
  return mode;
}

// The affine prior's rho given the trust p in the prior (UclOptimizer::PriorTrust): the moments of the
// mixture of the prior's model, rho ~ N(1, kUclRhoSd^2), with weight p and of a model without it (rho = 0):
// mean p, variance p kUclRhoSd^2 + p (1 - p).
double RhoMean(double trust) { return trust; }
double RhoSd(double trust) { return std::sqrt(trust * kUclRhoSd * kUclRhoSd + trust * (1.0 - trust)); }

// The prior mean over the grid and the basis [rho_sd m_sim, b_sd] of the robot's GP at that trust.
std::pair<Eigen::VectorXd, Eigen::MatrixXd> PriorTerms(const Eigen::VectorXd& sim_mean, const Eigen::MatrixXd& basis,
                                                       double trust) {
  if (basis.cols() == 0 || trust == 1.0) return {sim_mean, basis};
  Eigen::MatrixXd scaled = basis;
  scaled.col(0) = RhoSd(trust) * sim_mean;
  return {RhoMean(trust) * sim_mean, std::move(scaled)};
}

constexpr std::uint64_t kPriorFitSeed = 0x7072696f72ULL;
constexpr std::uint64_t kTrustFitSeed = 0x7472757374ULL;

}  // namespace

// --- UclOptimizer --------------------------------------------------------------------------------------

UclOptimizer::UclOptimizer(const StudyConfig& config, ArmGrid grid)
    : config_(config), grid_(std::move(grid)), rows_(grid_.ScaledRows()), rng_(config.seed) {
  sim_mean_ = Eigen::VectorXd::Zero(grid_.arms());
  hyper_.length_scales = Eigen::VectorXd::Constant(grid_.dims(), kUclLengthScale);
  hyper_.signal_variance = 1.0;
  hyper_.noise_variance = kUclRobotNoiseVariance;
}

Result<std::unique_ptr<UclOptimizer>> UclOptimizer::Create(const StudyConfig& config, const PriorData& prior) {
  std::unique_ptr<UclOptimizer> optimizer(new UclOptimizer(config, ArmGrid(config.space)));
  optimizer->hyper_source_ = "default";
  if (config.prior_study || !prior.empty()) {
    if (Status status = optimizer->BuildPrior(prior); !status.ok()) return status;
  }
  const int design = config.ucl.initial_design >= 0 ? config.ucl.initial_design : (optimizer->prior_ ? 0 : 2 * optimizer->grid_.dims());
  optimizer->design_ = SpaceFillingArms(optimizer->grid_, design, config.seed);
  optimizer->noise_floor_ = NoiseFloor({}, config.noise_sd, optimizer->reward_sd_);
  optimizer->hyper_.noise_variance = std::max(optimizer->hyper_.noise_variance, optimizer->noise_floor_);
  if (Status status = optimizer->RebuildPosterior(); !status.ok())
    return Status::InvalidArgument("ucl posterior: " + status.message());
  return optimizer;
}

Status UclOptimizer::BuildPrior(const PriorData& prior) {
  Result<PriorSummary> summarised = SummarisePrior(prior, grid_);
  if (!summarised.ok()) return summarised.status();
  PriorSummary summary = std::move(summarised).value();
  const auto n = static_cast<Eigen::Index>(summary.arms.size());
  Eigen::MatrixXd x(n, grid_.dims());
  Eigen::VectorXd y(n), multipliers(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const gp::Observation& arm = summary.arms[static_cast<std::size_t>(i)];
    x.row(i) = rows_.row(arm.arm);
    y(i) = arm.y;
    multipliers(i) = arm.noise_multiplier;
  }
  const std::vector<Eigen::Index> subset = PriorFitSubset(grid_, summary.arms);
  const auto fit_n = static_cast<Eigen::Index>(subset.size());
  Eigen::MatrixXd fit_x(fit_n, grid_.dims());
  Eigen::VectorXd fit_y(fit_n), fit_multipliers(fit_n);
  for (Eigen::Index i = 0; i < fit_n; ++i) {
    const Eigen::Index row = subset[static_cast<std::size_t>(i)];
    fit_x.row(i) = x.row(row);
    fit_y(i) = y(row);
    fit_multipliers(i) = multipliers(row);
  }
  summary.fit_arms = static_cast<int>(fit_n);
  // The prior fit depends on the prior's data only, not on the study's seed: a fixed seed for its starts.
  gp::FitOptions options;
  options.bounds = UclBounds(grid_, kUclNoiseFloor);
  options.prior = gp::HyperPrior::LowDimensional(grid_.dims());
  options.starts_at = {ModeOf(*options.prior), hyper_};
  options.random_starts = config_.ucl.fit_starts - 1;
  options.seed = kPriorFitSeed;
  Result<gp::MaternHyper> fitted = gp::FitHyperparameters(fit_x, fit_y, fit_multipliers, options);
  if (!fitted.ok()) return Status::InvalidArgument("prior study: hyper-parameter fit failed: " + fitted.message());
  Result<Eigen::VectorXd> mean = PriorMeanOverGrid(x, y, multipliers, *fitted, rows_);
  if (!mean.ok()) return mean.status();
  sim_mean_ = std::move(mean).value();
  prior_hyper_ = *fitted;
  reward_mean_ = summary.reward_mean;
  reward_sd_ = summary.reward_sd;
  // The discrepancy has a shape of its own: a simulator smooth on its grid says nothing of how smooth the
  // robot's departures from it are (a coarse prior grid fits long length scales that would stop the
  // search from looking between its arms). The plain prior takes the simulation's kernel, as the paper does.
  if (!Affine()) hyper_.length_scales = fitted->length_scales;
  hyper_.signal_variance = Affine() ? kUclDiscrepancyVariance : fitted->signal_variance;
  hyper_.noise_variance = kUclRobotNoiseVariance;  // the robot's own, never the simulation's
  hyper_source_ = "prior";
  prior_ = std::move(summary);
  if (Affine()) {
    basis_.resize(grid_.arms(), 2);
    basis_.col(0) = kUclRhoSd * sim_mean_;
    basis_.col(1).setConstant(kUclOffsetSd);
  }
  return Status::Ok();
}

bool UclOptimizer::Affine() const { return prior_hyper_.has_value() && config_.ucl.prior_model == "affine"; }

Status UclOptimizer::RebuildPosterior() {
  auto [mean, basis] = PriorTerms(sim_mean_, basis_, prior_trust_);
  Result<gp::GridPosterior> fresh = gp::GridPosterior::Create(rows_, hyper_, std::move(mean), std::move(basis));
  if (!fresh.ok()) return fresh.status();
  fresh->Reserve(config_.budget + 8);
  const std::vector<gp::Observation> batch = StandardisedObservations();
  if (!batch.empty())
    if (Status status = fresh->ObserveBatch(batch); !status.ok()) return status;
  posterior_ = std::move(fresh).value();
  return Status::Ok();
}

std::vector<gp::Observation> UclOptimizer::StandardisedObservations() const {
  std::vector<gp::Observation> observations;
  for (const auto& [arm, reward] : rewards_) observations.push_back({arm, (reward - reward_mean_) / reward_sd_, 1.0});
  return observations;
}

Eigen::VectorXd UclOptimizer::StddevGivenPending() const {
  if (pending_.empty()) return posterior_->stddev();
  Result<Eigen::VectorXd> variance = posterior_->VarianceGivenPending(pending_);
  // A pivot that is not positive (an arm pending many times under a tiny noise) leaves the pending
  // arms out rather than stopping the study.
  if (!variance.ok()) return posterior_->stddev();
  return variance->cwiseMax(0.0).cwiseSqrt();
}

double UclOptimizer::Quantile(int t) const {
  const double weight = prior_trust_ * UclHorizonWeight(t, config_.ucl.horizon) + (1.0 - prior_trust_);
  return config_.ucl.exploration * weight * UclQuantile(t);
}

Eigen::VectorXd UclOptimizer::Index(int t) const {
  return posterior_->mean() + Quantile(t) * StddevGivenPending();
}

bool UclOptimizer::Excluded(int arm) const {
  const auto failed = failures_.find(arm);
  if (failed == failures_.end()) return false;
  const auto observations = std::count_if(rewards_.begin(), rewards_.end(), [arm](const auto& entry) { return entry.first == arm; });
  return failed->second > observations;
}

void UclOptimizer::CountFailure(int arm) {
  if (config_.ucl.failed_arms == "exclude") ++failures_[arm];
}

std::optional<int> UclOptimizer::NextDesignArm() const {
  if (static_cast<std::size_t>(ask_count_) > design_.size()) return std::nullopt;
  for (int arm : design_) {
    const auto same = [arm](const auto& entry) { return entry.first == arm; };
    if (std::find(pending_.begin(), pending_.end(), arm) == pending_.end() &&
        std::none_of(rewards_.begin(), rewards_.end(), same) && !Excluded(arm))
      return arm;
  }
  return std::nullopt;
}

int UclOptimizer::ChooseByIndex() {
  const Eigen::VectorXd q = Index(ask_count_);
  // Pending arms are out of the running while any arm is not pending, excluded failed ones while any arm
  // is not excluded (see the header): with every other arm pending, a pending one is asked again.
  std::vector<bool> eligible(static_cast<std::size_t>(grid_.arms()), true);
  for (const auto& [arm, count] : failures_)
    if (Excluded(arm)) eligible[static_cast<std::size_t>(arm)] = false;
  const std::vector<bool> without_failed = eligible;
  for (int arm : pending_) eligible[static_cast<std::size_t>(arm)] = false;
  if (std::find(eligible.begin(), eligible.end(), true) == eligible.end()) eligible = without_failed;
  if (std::find(eligible.begin(), eligible.end(), true) == eligible.end()) eligible.assign(eligible.size(), true);
  const int best = ChooseLargest(q, eligible, &rng_);
  if (config_.ucl.policy != "softmax") return best;
  Eigen::VectorXd weights = ((q.array() - q(best)) / config_.ucl.temperature).exp().matrix();
  for (int arm = 0; arm < grid_.arms(); ++arm)
    if (!eligible[static_cast<std::size_t>(arm)]) weights(arm) = 0.0;
  const double draw = rng_.Uniform() * weights.sum();
  double cumulative = 0.0;
  for (int arm = 0; arm < grid_.arms(); ++arm) {
    cumulative += weights(arm);
    if (draw < cumulative) return arm;
  }
  return best;
}

std::optional<Point> UclOptimizer::Ask() {
  ++ask_count_;
  const std::optional<int> design_arm = NextDesignArm();
  const int chosen = design_arm ? *design_arm : ChooseByIndex();
  pending_.push_back(chosen);
  steps_.push_back({'a', chosen, ask_count_, 0.0});
  // Its covariance column is computed now, in the one pass over V this trial needs: the Tell that
  // observes it and every Ask until then read it from the cache instead.
  (void)posterior_->CachePendingColumns(pending_);
  PublishLive();
  return grid_.PointOf(chosen);
}

void UclOptimizer::ReleasePending(int arm) {
  auto pending = std::find(pending_.begin(), pending_.end(), arm);
  if (pending != pending_.end()) pending_.erase(pending);
}

void UclOptimizer::Tell(const Point& point, double cost) {
  const std::optional<int> arm = grid_.NearestArm(point);
  if (!arm) return;
  ReleasePending(*arm);
  if (std::isfinite(cost)) {
    ObserveArm(*arm, -cost);
    steps_.push_back({'t', *arm, static_cast<int>(rewards_.size()), -cost});
  } else {
    steps_.push_back({'f', *arm, 0, 0.0});
    CountFailure(*arm);
  }
  (void)posterior_->CachePendingColumns(pending_);  // drops the released arm's column
  PublishLive();
}

void UclOptimizer::TellFailed(const Point& point) {
  const std::optional<int> arm = grid_.NearestArm(point);
  if (!arm) return;
  ReleasePending(*arm);
  steps_.push_back({'f', *arm, 0, 0.0});
  CountFailure(*arm);
  (void)posterior_->CachePendingColumns(pending_);
  PublishLive();
}

void UclOptimizer::Observe(const Point& point, double cost) {
  const std::optional<int> arm = grid_.NearestArm(point);
  if (!arm || !std::isfinite(cost)) return;
  ObserveArm(*arm, -cost);
  steps_.push_back({'t', *arm, static_cast<int>(rewards_.size()), -cost});
  (void)posterior_->CachePendingColumns(pending_);
  PublishLive();
}

struct UclOptimizer::ModelInputs {
  StudyConfig config;
  ArmGrid grid;
  Eigen::MatrixXd rows;
  Eigen::VectorXd sim_mean;
  Eigen::MatrixXd basis;
  bool has_prior = false, affine = false;
  std::optional<gp::MaternHyper> prior_hyper;
  double prior_reward_mean = 0.0, prior_reward_sd = 1.0;
  std::vector<std::pair<int, double>> rewards;  // the first `version` observations, raw
  gp::MaternHyper start;                        // the current kernel: the refit's first start
  double noise_floor = kUclNoiseFloor;
  bool refit = false;
  double prior_trust = 1.0;                     // the current one: kept when none can be computed
};

struct UclOptimizer::Model : ModelUpdate {
  double reward_mean = 0.0, reward_sd = 1.0, noise_floor = kUclNoiseFloor;
  gp::MaternHyper hyper;
  bool refitted = false;
  double prior_trust = 1.0;
  std::optional<gp::MaternHyper> without_prior;
  std::optional<gp::GridPosterior> posterior;  // nullopt when it could not be built
  // The catch-up done with it (CatchUp): conditioned on the observations before `caught_up`, after caching
  // the covariance columns of `columns`; caught_up = 0 when none was done.
  int caught_up = 0;
  std::vector<int> columns;
  std::string Plan() const override {
    if (caught_up == 0) return "";
    return nlohmann::json{{"caught_up", caught_up}, {"columns", columns}}.dump();
  }
};

struct UclOptimizer::Live {
  std::mutex mutex;
  std::vector<std::pair<int, double>> rewards;
  std::vector<int> pending;
};

void UclOptimizer::PublishLive() {
  if (!live_) return;
  std::lock_guard<std::mutex> lock(live_->mutex);
  live_->rewards.insert(live_->rewards.end(), rewards_.begin() + static_cast<std::ptrdiff_t>(live_->rewards.size()),
                        rewards_.end());
  live_->pending = pending_;
}

namespace {

// Conditions `posterior` on rewards[from, to) (standardised by mean and sd) after caching the covariance
// columns of `columns`: the Observes of cached arms then need no pass over V.
void ConditionWithColumns(gp::GridPosterior* posterior, const std::vector<std::pair<int, double>>& rewards,
                          std::size_t from, std::size_t to, const std::vector<int>& columns, double mean, double sd) {
  if (!columns.empty()) (void)posterior->CachePendingColumns(columns);
  // A posterior that cannot take one (a pivot that is not positive) goes on without it, as in ObserveArm.
  for (std::size_t k = from; k < to; ++k) (void)posterior->Observe(rewards[k].first, (rewards[k].second - mean) / sd);
}

}  // namespace

void UclOptimizer::CatchUp(Model* model, int version, Live* live) {
  if (!model->posterior) return;
  std::vector<std::pair<int, double>> rewards;
  std::vector<int> columns;
  {
    std::lock_guard<std::mutex> lock(live->mutex);
    if (live->rewards.size() < static_cast<std::size_t>(version)) return;
    rewards.assign(live->rewards.begin() + version, live->rewards.end());
    columns = live->pending;
  }
  for (const auto& [arm, reward] : rewards) columns.push_back(arm);
  ConditionWithColumns(&*model->posterior, rewards, 0, rewards.size(), columns, model->reward_mean, model->reward_sd);
  model->caught_up = version + static_cast<int>(rewards.size());
  model->columns = std::move(columns);
}

void UclOptimizer::CatchUpFromPlan(Model* model, int version, const std::string& plan) const {
  if (plan.empty() || !model->posterior) return;
  const nlohmann::json parsed = nlohmann::json::parse(plan, nullptr, false);
  if (!parsed.is_object() || !parsed.contains("caught_up") || !parsed["caught_up"].is_number_integer() ||
      !parsed.contains("columns") || !parsed["columns"].is_array())
    return;
  const long long caught_up = parsed["caught_up"].get<long long>();
  if (caught_up < version || caught_up > static_cast<long long>(rewards_.size())) return;
  std::vector<int> columns;
  for (const nlohmann::json& arm : parsed["columns"]) {
    if (!arm.is_number_integer() || arm.get<long long>() < 0 || arm.get<long long>() >= grid_.arms()) return;
    columns.push_back(arm.get<int>());
  }
  ConditionWithColumns(&*model->posterior, rewards_, static_cast<std::size_t>(version),
                       static_cast<std::size_t>(caught_up), columns, model->reward_mean, model->reward_sd);
  model->caught_up = static_cast<int>(caught_up);
  model->columns = std::move(columns);
}

bool UclOptimizer::RefitDue(int after, int through) const {
  const int every = config_.ucl.refit_every;
  if (every <= 0) return false;
  const int last_multiple = through / every * every;
  return last_multiple > after && last_multiple >= UclMinimumFitObservations(grid_.dims());
}

bool UclOptimizer::ModelDue(int after, int through) const {
  return through > after && (!prior_ || RefitDue(after, through));
}

UclOptimizer::ModelInputs UclOptimizer::InputsFor(int version) const {
  ModelInputs inputs{config_, grid_, rows_, sim_mean_, basis_, prior_.has_value(), Affine(), prior_hyper_,
                     prior_ ? prior_->reward_mean : 0.0, prior_ ? prior_->reward_sd : 1.0,
                     {rewards_.begin(), rewards_.begin() + version}, hyper_, noise_floor_,
                     RefitDue(background_ ? model_version_ : version - 1, version), prior_trust_};
  return inputs;
}

std::unique_ptr<UclOptimizer::Model> UclOptimizer::ComputeModel(const ModelInputs& in) {
  auto model = std::make_unique<Model>();
  const auto n = static_cast<Eigen::Index>(in.rewards.size());
  // The standardisation: the prior's, or the rewards' own mean and sample sd (1 while fewer than two differ).
  model->reward_mean = in.prior_reward_mean;
  model->reward_sd = in.prior_reward_sd;
  if (!in.has_prior && n > 0) {
    double sum = 0.0, squares = 0.0;
    for (const auto& [arm, reward] : in.rewards) sum += reward;
    model->reward_mean = sum / static_cast<double>(n);
    for (const auto& [arm, reward] : in.rewards) squares += (reward - model->reward_mean) * (reward - model->reward_mean);
    const double sd = n >= 2 ? std::sqrt(squares / (static_cast<double>(n) - 1.0)) : 0.0;
    model->reward_sd = sd > 0.0 ? sd : 1.0;
  }
  std::vector<gp::Observation> observations;
  for (const auto& [arm, reward] : in.rewards)
    observations.push_back({arm, (reward - model->reward_mean) / model->reward_sd, 1.0});
  model->hyper = in.start;
  model->noise_floor = in.noise_floor;
  if (in.refit) {
    Eigen::MatrixXd x(n, in.grid.dims());
    Eigen::VectorXd y(n);
    std::vector<int> arms;
    std::vector<std::pair<int, double>> values;
    for (Eigen::Index i = 0; i < n; ++i) {
      const gp::Observation& observation = observations[static_cast<std::size_t>(i)];
      x.row(i) = in.rows.row(observation.arm);
      y(i) = observation.y - in.sim_mean(observation.arm);
      arms.push_back(observation.arm);
      values.emplace_back(observation.arm, observation.y);
    }
    model->noise_floor = NoiseFloor(values, in.config.noise_sd, model->reward_sd);
    gp::FitOptions options;
    options.bounds = UclBounds(in.grid, model->noise_floor);
    options.prior = in.prior_hyper && !in.affine ? gp::HyperPrior::CentredOn(in.prior_hyper->length_scales)
                                                 : gp::HyperPrior::LowDimensional(in.grid.dims());
    if (in.prior_hyper)
      options.prior->log_signal_variance_mean =
          std::log(in.affine ? kUclDiscrepancyVariance : in.prior_hyper->signal_variance);
    if (in.basis.cols() > 0) options.basis = in.basis(arms, Eigen::all);
    options.starts_at = {in.start, ModeOf(*options.prior)};
    options.random_starts = in.config.ucl.fit_starts - 1;
    options.seed = in.config.seed + static_cast<std::uint64_t>(n);
    Result<gp::MaternHyper> fitted = gp::FitHyperparameters(x, y, Eigen::VectorXd::Ones(n), options);
    if (fitted.ok()) {
      model->hyper = *fitted;
      model->refitted = true;
    }
  }
  model->prior_trust = in.prior_trust;
  if (in.affine && in.config.ucl.prior_trust == "evidence" && n >= UclMinimumFitObservations(in.grid.dims()))
    if (std::optional<Trust> trust = PriorTrust(in, observations, model->hyper)) {
      model->prior_trust = trust->probability;
      model->without_prior = std::move(trust->without_prior);
    }
  // The posterior under the (new) kernel; a refit whose kernel cannot carry the data falls back to the old one.
  for (int attempt = 0; attempt < 2 && !model->posterior; ++attempt) {
    auto [mean, basis] = PriorTerms(in.sim_mean, in.basis, model->prior_trust);
    const gp::MaternHyper& kernel = model->prior_trust < 0.5 && model->without_prior ? *model->without_prior : model->hyper;
    Result<gp::GridPosterior> fresh = gp::GridPosterior::Create(in.rows, kernel, std::move(mean), std::move(basis));
    if (fresh.ok()) {
      fresh->Reserve(in.config.budget + 8);
      if (observations.empty() || fresh->ObserveBatch(observations).ok()) model->posterior = std::move(fresh).value();
    }
    if (!model->posterior && model->refitted) {
      model->hyper = in.start;
      model->refitted = false;
    } else {
      break;
    }
  }
  return model;
}

std::optional<UclOptimizer::Trust> UclOptimizer::PriorTrust(const ModelInputs& in, const std::vector<gp::Observation>& observations,
                                               const gp::MaternHyper& hyper) {
  const auto n = static_cast<Eigen::Index>(observations.size());
  Eigen::MatrixXd x(n, in.grid.dims());
  Eigen::VectorXd y(n), residual(n);
  std::vector<int> arms;
  for (Eigen::Index i = 0; i < n; ++i) {
    const gp::Observation& observation = observations[static_cast<std::size_t>(i)];
    x.row(i) = in.rows.row(observation.arm);
    y(i) = observation.y;
    residual(i) = observation.y - in.sim_mean(observation.arm);
    arms.push_back(observation.arm);
  }
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(n);
  // The prior's model, under the kernel just fitted (for affine, with its map integrated out).
  const Eigen::MatrixXd basis = in.basis.cols() > 0 ? Eigen::MatrixXd(in.basis(arms, Eigen::all)) : Eigen::MatrixXd();
  Result<gp::LogLikelihood> with_prior =
      gp::LogMarginalLikelihood(x, residual, ones, hyper, false, basis.cols() > 0 ? &basis : nullptr);
  if (!with_prior.ok()) return std::nullopt;
  // The same data without the prior: a GP of its own (fitted as a study without a prior is) plus an unknown
  // offset with b's prior, so that the two differ only in what the simulation says.
  gp::FitOptions options;
  options.bounds = UclBounds(in.grid, in.noise_floor);
  options.prior = gp::HyperPrior::LowDimensional(in.grid.dims());
  options.basis = Eigen::MatrixXd::Constant(n, 1, kUclOffsetSd);
  options.starts_at = {ModeOf(*options.prior)};
  options.random_starts = in.config.ucl.fit_starts - 1;
  options.seed = in.config.seed + static_cast<std::uint64_t>(n) + kTrustFitSeed;
  Result<gp::MaternHyper> fitted = gp::FitHyperparameters(x, y, ones, options);
  if (!fitted.ok()) return std::nullopt;
  Result<gp::LogLikelihood> without = gp::LogMarginalLikelihood(x, y, ones, *fitted, false, &options.basis);
  if (!without.ok()) return std::nullopt;
  // Equal prior odds: P(prior model | data) = 1 / (1 + exp(log p(y | none) - log p(y | prior))).
  const double log_odds = std::clamp(without->value - with_prior->value, -700.0, 700.0);
  return Trust{1.0 / (1.0 + std::exp(log_odds)), *fitted};
}

void UclOptimizer::Install(int version, Model& model) {
  model_version_ = version;
  job_out_ = false;
  noise_floor_ = model.noise_floor;
  if (!model.posterior) return;  // the current posterior stays, with every observation
  reward_mean_ = model.reward_mean;
  reward_sd_ = model.reward_sd;
  hyper_ = model.hyper;
  prior_trust_ = model.prior_trust;
  if (model.refitted) {
    ++fits_;
    hyper_source_ = "refit after " + std::to_string(version) + " observations";
  }
  posterior_ = std::move(*model.posterior);
  // The observations told while the update was computed that its catch-up (CatchUp, on the worker) did
  // not see. A posterior that cannot take one (a pivot that is not positive) goes on without it; the
  // reward stays in rewards_, as in ObserveArm.
  const std::size_t from = static_cast<std::size_t>(std::max(version, model.caught_up));
  for (std::size_t k = from; k < rewards_.size(); ++k)
    (void)posterior_->Observe(rewards_[k].first, (rewards_[k].second - reward_mean_) / reward_sd_);
  (void)posterior_->CachePendingColumns(pending_);
}

void UclOptimizer::ObserveArm(int arm, double reward) {
  rewards_.emplace_back(arm, reward);
  const int n = static_cast<int>(rewards_.size());
  if (!background_ && ModelDue(n - 1, n)) {
    std::unique_ptr<Model> model = ComputeModel(InputsFor(n));
    if (model->posterior) return Install(n, *model);
    noise_floor_ = model->noise_floor;
  }
  // Deterministic, so a replay does the same.
  (void)posterior_->Observe(arm, (reward - reward_mean_) / reward_sd_);
}

std::optional<ModelJob> UclOptimizer::TakeModelJob() {
  const int n = static_cast<int>(rewards_.size());
  if (!background_ || job_out_ || !ModelDue(model_version_, n)) return std::nullopt;
  job_out_ = true;
  auto inputs = std::make_shared<const ModelInputs>(InputsFor(n));
  if (!live_) {
    live_ = std::make_shared<Live>();
    PublishLive();
  }
  std::shared_ptr<Live> live = live_;
  return ModelJob{n, [inputs, live, n]() -> std::unique_ptr<ModelUpdate> {
                    std::unique_ptr<Model> model = ComputeModel(*inputs);
                    CatchUp(model.get(), n, live.get());
                    return model;
                  }};
}

void UclOptimizer::InstallModel(int version, std::unique_ptr<ModelUpdate> update) {
  auto* model = dynamic_cast<Model*>(update.get());
  if (model == nullptr || version > static_cast<int>(rewards_.size())) {
    job_out_ = false;
    return;
  }
  Install(version, *model);
}

void UclOptimizer::ReplayModelUpdate(int version, const std::string& plan) {
  if (version < 0 || version > static_cast<int>(rewards_.size())) return;
  std::unique_ptr<Model> model = ComputeModel(InputsFor(version));
  CatchUpFromPlan(model.get(), version, plan);
  Install(version, *model);
}

std::optional<UclOptimizer::AffineMap> UclOptimizer::Map() const {
  if (!Affine()) return std::nullopt;
  const gp::GridPosterior::Coefficients coefficients = posterior_->BasisPosterior();
  AffineMap map;
  map.rho = RhoMean(prior_trust_) + RhoSd(prior_trust_) * coefficients.mean(0);
  map.b = kUclOffsetSd * coefficients.mean(1);
  const Eigen::Matrix2d scale = Eigen::Vector2d(RhoSd(prior_trust_), kUclOffsetSd).asDiagonal();
  map.covariance = scale * coefficients.covariance * scale;
  return map;
}

std::optional<Point> UclOptimizer::Recommendation() const {
  const Eigen::VectorXd& mean = posterior().mean();
  Eigen::Index best_arm = 0;
  if (posterior().observations().empty()) {
    mean.maxCoeff(&best_arm);
  } else {
    best_arm = posterior().observations().front().arm;
    for (const gp::Observation& observation : posterior().observations())
      if (mean(observation.arm) > mean(best_arm) ||
          (mean(observation.arm) == mean(best_arm) && observation.arm < best_arm))
        best_arm = observation.arm;
  }
  return grid().PointOf(static_cast<int>(best_arm));
}

std::optional<ModelSnapshot> UclOptimizer::Snapshot() const {
  return ModelSnapshot{posterior().observation_count(), HyperparametersJson(), SnapshotData()};
}

std::string UclOptimizer::SnapshotData() const {
  const Eigen::VectorXd sd = posterior_->stddev();
  const Eigen::VectorXd q = Index(ask_count_ + 1);
  const auto arms = static_cast<std::size_t>(grid_.arms());
  std::vector<double> mean_reward(arms), sd_reward(arms), ucl_reward(arms), prior_mean_reward(arms);
  for (std::size_t arm = 0; arm < arms; ++arm) {
    const auto a = static_cast<Eigen::Index>(arm);
    mean_reward[arm] = reward_mean_ + reward_sd_ * posterior_->mean()(a);
    sd_reward[arm] = reward_sd_ * sd(a);
    ucl_reward[arm] = reward_mean_ + reward_sd_ * q(a);
    prior_mean_reward[arm] = reward_mean_ + reward_sd_ * sim_mean_(a);
  }
  std::map<int, int> counts;
  for (const gp::Observation& observation : posterior_->observations()) ++counts[observation.arm];
  json observations = json::array();
  for (const auto& [arm, count] : counts) observations.push_back({arm, count});
  json steps = json::array();
  for (const Step& step : steps_) {
    if (step.kind == 'a') steps.push_back({{"ask", step.t}, {"arm", step.arm}});
    if (step.kind == 't') steps.push_back({{"tell", step.t}, {"arm", step.arm}, {"reward", step.reward}});
    if (step.kind == 'f') steps.push_back({{"failed", true}, {"arm", step.arm}});
  }
  const json header = {{"arms", grid_.arms()},
                       {"observations_total", posterior_->observation_count()},
                       {"next_t", ask_count_ + 1},
                       {"quantile", Quantile(ask_count_ + 1)},
                       {"exploration", config_.ucl.exploration},
                       {"horizon", config_.ucl.horizon},
                       {"pending", pending_},
                       {"observations", observations},
                       {"steps", steps}};
  return query::EncodeSnapshot(header, {{"mean_reward", std::move(mean_reward)},
                                        {"sd_reward", std::move(sd_reward)},
                                        {"ucl_reward", std::move(ucl_reward)},
                                        {"prior_mean_reward", std::move(prior_mean_reward)}});
}

json UclOptimizer::KernelJson(const gp::MaternHyper& hyper) const {
  json length_scales = json::object();
  for (int d = 0; d < grid_.dims(); ++d) length_scales[config_.space[d].name] = hyper.length_scales(d);
  return {{"length_scales", length_scales},
          {"signal_variance", hyper.signal_variance},
          {"noise_variance", hyper.noise_variance}};
}

std::string UclOptimizer::HyperparametersJson() const {
  json document = KernelJson(posterior_->hyper());
  json prior = nullptr;
  if (prior_) {
    prior = KernelJson(*prior_hyper_);
    prior.update({{"arms", prior_->arms.size()},
                  {"trials_used", prior_->trials_used},
                  {"trials_ignored", prior_->trials_ignored},
                  {"fit_arms", prior_->fit_arms}});
  }
  json map = nullptr;
  if (const std::optional<AffineMap> affine = Map()) {
    // In reward units: R_robot = a R_sim + b, from y = rho m + b_std with R = mean + sd y for both.
    map = {{"rho", affine->rho},
           {"b", affine->b},
           {"covariance", {{affine->covariance(0, 0), affine->covariance(0, 1)},
                           {affine->covariance(1, 0), affine->covariance(1, 1)}}},
           {"prior_mean", {RhoMean(prior_trust_), 0.0}},
           {"prior_sd", {RhoSd(prior_trust_), kUclOffsetSd}},
           {"reward_units", {{"a", affine->rho}, {"b", reward_mean_ * (1.0 - affine->rho) + reward_sd_ * affine->b}}}};
  }
  document.update({{"model", !prior_ ? "none" : Affine() ? "affine" : "plain"},
                   {"source", hyper_source_},
                   {"fits", fits_},
                   {"noise_floor", noise_floor_},
                   {"minimum_fit_observations", UclMinimumFitObservations(grid_.dims())},
                   {"reward_mean", reward_mean_},
                   {"reward_sd", reward_sd_},
                   {"prior_trust", prior_trust_},
                   {"fit_with_prior", Affine() ? KernelJson(hyper_) : json(nullptr)},
                   {"prior", prior},
                   {"map", map}});
  return document.dump();
}

Result<std::unique_ptr<Optimizer>> MakeUcl(const StudyConfig& config, const PriorData& prior) {
  Result<std::unique_ptr<UclOptimizer>> optimizer = UclOptimizer::Create(config, prior);
  if (!optimizer.ok()) return optimizer.status();
  return std::unique_ptr<Optimizer>(std::move(optimizer).value());
}

}  // namespace gaitopt::server
