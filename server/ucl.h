// The `ucl` optimiser: the Upper Credible Limit bandit of Reverdy, Srivastava and Leonard over
// the study's grid of arms (ucl_model.h), on a Gaussian-process posterior (server/gp), optionally seeded by
// a prior study, usually run in simulation.
//
// Reward. r = -C (the cost of eqs. 2-4), standardised as y = (r - reward_mean) / reward_sd.
//  - With a prior study: reward_mean and reward_sd are the mean and (population) standard deviation of
//    the prior's completed trials' rewards. The prior is summarised per arm (SummarisePrior) and a GP is
//    fitted to the summaries by MAP (PriorFitSubset's deterministic subset of at most kUclPriorFitArms);
//    its posterior mean over the grid, conditioned on every summarised arm, is m_sim.
//    - prior_model "affine" (the default): the robot is rho * m_sim + b + delta + noise (Kennedy and
//      O'Hagan's autoregressive prior), (rho, b) ~ N((1, 0), diag(kUclRhoSd^2, kUclOffsetSd^2)) integrated
//      out exactly (GridPosterior's basis), delta a Matern GP with a kernel of its own (the simulation's
//      smoothness says nothing of the discrepancy's); a faithful simulator then guides the search from
//      trial 1 and a shifted, scaled or partly wrong one is overruled by the robot's data.
//    - prior_model "plain" (the paper's): prior mean m_sim, the prior fit's kernel, the robot's own noise.
//    - prior_trust "evidence" (affine only; the default "full" keeps p = 1): after each model update from
//      UclMinimumFitObservations on, p = PriorTrust, the probability of the affine model against one
//      without the prior (a GP fitted as without a prior, plus the offset b) from their log marginal
//      likelihoods at even odds. The posterior then takes the moments of that model average: rho ~ N(p,
//      p kUclRhoSd^2 + p (1 - p)) (prior mean p m_sim), w_t -> p w_t + 1 - p, and for p < 1/2 the kernel
//      fitted without the prior; the affine fit stays the next refit's start.
//  - Without a prior: zero prior mean; reward_mean and reward_sd are the mean and sample sd of the
//    rewards so far (1 while fewer than two differ), and the posterior is rebuilt as they change. The first
//    initial_design asks are SpaceFillingArms (seeded).
//  Never inherited: the robot's noise. It starts at kUclRobotNoiseVariance and is fitted with the rest.
//
// Background models (SetBackgroundModel, every study the scheduler creates): Tell only conditions the
// current posterior (under the current standardisation); the refit, restandardisation and rebuild that
// fall due are a ModelJob computed from the first `version` observations, installed later with the
// observations told meanwhile conditioned on again. A refit is due when a multiple of refit_every (at least
// UclMinimumFitObservations) lies between the last update's version and this one. Without it, all of
// that happens inside the Tell that makes it due (a refit exactly at multiples of refit_every).
//
// Fits. After every refit_every-th observation, from UclMinimumFitObservations(d) on, the kernel's
// hyper-parameters are refitted by MAP (ucl_model.h: priors, bounds, NoiseFloor from the study's
// cost.noise_sd and the scatter of repeated arms) from the current values and fit_starts - 1 seeded draws
// (seed + n), and the posterior is rebuilt. A fit that fails keeps the old values.
//
// Proposals. At the t-th Ask (t = 1, 2, ...), Q_a = mu_a + c * w_t * sigma_a * PhiInverse(1 - 1/(K t)), K =
// sqrt(2 pi e) (UclQuantile), c = exploration, w_t = UclHorizonWeight(t, horizon) (c = 1 and horizon 0 are
// the paper's index; README "The ucl optimiser" says why a prior study's horizon is its budget), with mu and sigma the posterior of the standardised reward; sigma is
// conditioned on the pending arms (asked, not yet told or failed) as if observed at the current mean
// (GridPosterior::VarianceGivenPending). A pending arm is also not proposed again while any arm is not
// pending: N agents asking at once get N different arms. Policy "argmax" takes the largest Q, ties drawn
// from the study's seed (ChooseLargest); "softmax" draws arm a with probability proportional to
// exp((Q_a - max Q) / temperature). Ask never runs out; the budget ends the study.
//
// Tell standardises the reward and conditions the posterior; it releases one pending instance of the arm.
// TellFailed releases the pending arm and, with failed_arms "exclude" (the default), counts against it: an
// arm whose failed trials outnumber its observations is not proposed (nor as a space-filling start) while
// another arm is not excluded, even pending, so a gait the robot cannot run is not tried again and again;
// a later result at it (a queued or hand-entered one) brings it back. A cost that is not finite is treated as a failure. Observe
// conditions the posterior on a gait it did not propose (on the arm nearest it; the scheduler accepts
// only gaits on the grid) and releases nothing.
//
// The state is a pure function of the config, the prior data and the Ask/Tell sequence (the scheduler
// replays it after a restart). Not thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "gait/status.h"
#include "server/gp/gp_regression.h"
#include "server/gp/grid_posterior.h"
#include "server/optimizer.h"
#include "study/study.h"
#include "server/ucl_model.h"

namespace gaitopt::server {

class UclOptimizer : public Optimizer {
 public:
  // Fits the prior (when `prior` is not empty) and builds the posterior. Fails when the prior has too
  // few usable trials or its fit fails.
  static Result<std::unique_ptr<UclOptimizer>> Create(const StudyConfig& config, const PriorData& prior);

  std::optional<Point> Ask() override;
  void Tell(const Point& point, double cost) override;
  void TellFailed(const Point& point) override;
  void Observe(const Point& point, double cost) override;
  // Of the arms with observations, the one of the largest posterior mean reward (ties: the lowest index);
  // before the first observation, the largest over the grid.
  std::optional<Point> Recommendation() const override;
  // observation_count, HyperparametersJson() and SnapshotData().
  std::optional<ModelSnapshot> Snapshot() const override;
  void SetBackgroundModel(bool on) override { background_ = on; }
  std::optional<ModelJob> TakeModelJob() override;
  void InstallModel(int version, std::unique_ptr<ModelUpdate> update) override;
  void DropModelJob() override { job_out_ = false; }
  void ReplayModelUpdate(int version, const std::string& plan) override;
  // The observations the last model update was computed from.
  int model_version() const { return model_version_; }

  // The standard deviation of the standardised reward at every arm given the pending arms, and the UCL
  // index Q the Ask at step t would rank the arms by.
  Eigen::VectorXd StddevGivenPending() const;
  Eigen::VectorXd Index(int t) const;
  // The multiplier of sigma in Q at step t: exploration * UclQuantile(t).
  double Quantile(int t) const;

  const gp::GridPosterior& posterior() const { return *posterior_; }
  const ArmGrid& grid() const { return grid_; }
  const std::vector<int>& pending() const { return pending_; }
  int ask_count() const { return ask_count_; }
  // failed_arms "exclude": the arm's failed trials outnumber its observations (it is not proposed while
  // another arm can be).
  bool Excluded(int arm) const;
  double reward_mean() const { return reward_mean_; }
  double reward_sd() const { return reward_sd_; }

  // The stored snapshot (documented in README "gaitopt posterior"): per arm, in reward units R = -C,
  // mean_reward, sd_reward (without pending), ucl_reward (the index the next Ask ranks by, given the
  // pending arms) and prior_mean_reward, plus the pending arms, the observation counts and the ask/tell
  // steps; in query/posterior_snapshot.h's binary format 3.
  std::string SnapshotData() const;
  // The model (README "gaitopt posterior"): {"model": "none" | "plain" | "affine", "length_scales": {name:
  // l}, "signal_variance", "noise_variance" (the current kernel: delta's for affine), "source", "fits",
  // "noise_floor", "minimum_fit_observations", "reward_mean", "reward_sd", "prior": null | {"arms",
  // "trials_used", "trials_ignored", "fit_arms", "length_scales", "signal_variance", "noise_variance"},
  // "map": null | {"rho", "b", "covariance", "prior_sd", "reward_units": {"a", "b"}}}.
  std::string HyperparametersJson() const;

  // The prior mean of the standardised reward at every arm (m_sim, or 0 without a prior).
  const Eigen::VectorXd& prior_mean() const { return sim_mean_; }
  // The posterior mean of (rho, b) of the affine prior and its covariance (standardised units); nullopt
  // for the other models.
  struct AffineMap {
    double rho = 1.0, b = 0.0;
    Eigen::Matrix2d covariance;
  };
  std::optional<AffineMap> Map() const;
  const gp::MaternHyper& hyper() const { return hyper_; }
  // The prior fit's kernel (nullopt without a prior).
  const std::optional<gp::MaternHyper>& prior_hyper() const { return prior_hyper_; }
  int fits() const { return fits_; }

 private:
  // One Ask, Tell or failure, for the exported step log.
  struct Step {
    char kind;     // 'a' ask, 't' tell, 'f' failure
    int arm;
    int t;         // the ask's t, or the observation count after a tell
    double reward; // tells only
  };

  // Everything a model update reads, copied (ModelJob::work runs on another thread), and what it makes.
  struct ModelInputs;
  struct Model;
  UclOptimizer(const StudyConfig& config, ArmGrid grid);
  Status BuildPrior(const PriorData& prior);
  Status RebuildPosterior();
  void ObserveArm(int arm, double reward);
  // Whether the model update for observations (after, through] is due: a restandardisation (no prior)
  // or a refit (RefitDue).
  bool ModelDue(int after, int through) const;
  bool RefitDue(int after, int through) const;
  ModelInputs InputsFor(int version) const;
  static std::unique_ptr<Model> ComputeModel(const ModelInputs& inputs);
  // P(the prior's model | the observations) against a model without the prior, at even prior odds;
  // nullopt when either likelihood cannot be computed.
  struct Trust {
    double probability = 1.0;
    gp::MaternHyper without_prior;  // the kernel fitted without the prior
  };
  static std::optional<Trust> PriorTrust(const ModelInputs& inputs, const std::vector<gp::Observation>& observations,
                                          const gp::MaternHyper& hyper);
  // What the loop has told and asked since, shared with the model job (ModelJob::work runs on another thread).
  struct Live;
  // Conditions a computed model on the observations after its version that `live` holds now, first caching
  // the covariance columns of their arms and of the pending ones (one pass over V, off the loop), and
  // records that in the model's plan.
  static void CatchUp(Model* model, int version, Live* live);
  // The same catch-up from a plan (a replay), on rewards_.
  void CatchUpFromPlan(Model* model, int version, const std::string& plan) const;
  void PublishLive();
  // Installs a computed model: its posterior, with the observations after `version` conditioned on again.
  void Install(int version, Model& model);
  std::optional<int> NextDesignArm() const;
  void CountFailure(int arm);
  int ChooseByIndex();
  nlohmann::json KernelJson(const gp::MaternHyper& hyper) const;
  bool Affine() const;
  std::vector<gp::Observation> StandardisedObservations() const;
  void ReleasePending(int arm);

  StudyConfig config_;
  ArmGrid grid_;
  Eigen::MatrixXd rows_;                 // M x d scaled grid
  std::optional<gp::GridPosterior> posterior_;  // always set once Create returns
  std::optional<PriorSummary> prior_;
  std::optional<gp::MaternHyper> prior_hyper_;  // the prior fit's kernel
  Eigen::VectorXd sim_mean_;             // m_sim over the grid (zeros without a prior)
  Eigen::MatrixXd basis_;                // affine only: M x 2, rows [kUclRhoSd m_sim(arm), kUclOffsetSd]
  gp::MaternHyper hyper_;                // the study GP's kernel (delta's for affine)
  std::string hyper_source_;
  int fits_ = 0;
  double noise_floor_ = kUclNoiseFloor;
  double reward_mean_ = 0.0;
  double reward_sd_ = 1.0;
  double prior_trust_ = 1.0;                     // PriorTrust at the last model update (1 before any)
  std::vector<std::pair<int, double>> rewards_;  // every observation, raw reward, in Tell order
  std::vector<int> pending_;                     // asked and not yet told, in ask order (repeats allowed)
  std::vector<int> design_;                      // the space-filling start (no prior)
  std::map<int, int> failures_;                  // failed trials per arm (failed_arms "exclude")
  std::vector<Step> steps_;
  int ask_count_ = 0;
  SplitMix64 rng_;
  bool background_ = false;
  bool job_out_ = false;   // a ModelJob taken and not yet installed or dropped
  int model_version_ = 0;  // observations the last model update was computed from
  std::shared_ptr<Live> live_;  // rewards_ and pending_ as the model jobs see them
};

Result<std::unique_ptr<Optimizer>> MakeUcl(const StudyConfig& config, const PriorData& prior);

}  // namespace gaitopt::server
