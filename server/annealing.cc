// Simulated annealing: the paper's Algorithm 1, with its Metropolis rule the right way round (accept when
// u < exp((cost_old - cost_new) / T)).
#include "server/annealing.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "server/nelder_mead.h"

namespace gaitopt::server {
namespace {

// lower + epsilon * (upper - lower), Algorithm 1 lines 4 and 10.
double Redraw(SplitMix64& rng, double lower, double upper) { return rng.Uniform() * (upper - lower) + lower; }

}  // namespace

Status AnnealingOptions::Validate() const {
  if (Status box = ValidateBox(lower, upper); !box.ok()) return box;
  const std::size_t d = lower.size();
  if (!initial.empty()) {
    if (initial.size() != d)
      return Status::InvalidArgument("initial: needs " + std::to_string(d) + " coordinates, got " + std::to_string(initial.size()));
    for (std::size_t i = 0; i < d; ++i)
      if (!(initial[i] >= lower[i] && initial[i] <= upper[i]))
        return Status::InvalidArgument("initial[" + std::to_string(i) + "]: must be in [" + FormatNumber(lower[i]) + ", " +
                             FormatNumber(upper[i]) + "], got " + FormatNumber(initial[i]));
  }
  if (!(std::isfinite(t0) && t0 > 0.0)) return Status::InvalidArgument("t0: must be finite and > 0, got " + FormatNumber(t0));
  if (!(t_min > 0.0 && t_min < t0))
    return Status::InvalidArgument("t_min: must be in (0, t0 = " + FormatNumber(t0) + "), got " + FormatNumber(t_min));
  if (!(cooling > 0.0 && cooling < 1.0)) return Status::InvalidArgument("cooling: must be in (0, 1), got " + FormatNumber(cooling));
  return Status::Ok();
}

AnnealingOptimizer::AnnealingOptimizer(const AnnealingOptions& options)
    : lower_(options.lower),
      upper_(options.upper),
      t_min_(options.t_min),
      cooling_(options.cooling),
      rng_(options.seed),
      current_(options.initial),
      temperature_(options.t0) {
  if (current_.empty())  // Algorithm 1 lines 2-4, one draw per coordinate in space order
    for (std::size_t i = 0; i < lower_.size(); ++i) current_.push_back(Redraw(rng_, lower_[i], upper_[i]));
}

std::optional<Point> AnnealingOptimizer::Ask() {
  switch (phase_) {
    case Phase::kInitialNotAsked:
      phase_ = Phase::kAwaitingInitial;
      return current_;
    case Phase::kReady: {
      if (Cooled()) return std::nullopt;  // Algorithm 1 line 6: while T > Tmin
      // Lines 7-10 and 13, drawn now and always in this order: j, the new value, u.
      const auto d = static_cast<double>(lower_.size());
      const std::size_t j = std::min(lower_.size() - 1, static_cast<std::size_t>(rng_.Uniform() * d));
      proposal_ = current_;
      proposal_[j] = Redraw(rng_, lower_[j], upper_[j]);
      acceptance_draw_ = rng_.Uniform();
      phase_ = Phase::kAwaitingProposal;
      return proposal_;
    }
    case Phase::kAwaitingInitial:
    case Phase::kAwaitingProposal:
      return std::nullopt;
  }
  return std::nullopt;
}

void AnnealingOptimizer::Tell(const Point& point, double cost) {
  Judge(point, std::isfinite(cost) ? std::optional<double>(cost) : std::nullopt);
}

void AnnealingOptimizer::TellFailed(const Point& point) { Judge(point, std::nullopt); }

void AnnealingOptimizer::Observe(const Point& point, double cost) {
  if (!std::isfinite(cost) || point.size() != lower_.size()) return;
  observed_.emplace_back(point, cost);
  if (phase_ == Phase::kInitialNotAsked || phase_ == Phase::kReady) TakeObserved();
}

void AnnealingOptimizer::TakeObserved() {
  for (const auto& [point, cost] : observed_) {
    if (current_cost_ && !(cost < *current_cost_)) continue;
    current_ = point;
    current_cost_ = cost;
    phase_ = Phase::kReady;  // a measured gait stands in for the initial one
  }
  observed_.clear();
}

void AnnealingOptimizer::Judge(const Point& point, std::optional<double> cost) {
  if (phase_ == Phase::kAwaitingInitial && point == current_) {
    current_cost_ = cost;  // line 5
    phase_ = Phase::kReady;
    return TakeObserved();
  }
  if (phase_ != Phase::kAwaitingProposal || point != proposal_) return;
  // Lines 12-16 with the inequality the right way round: accept when u < exp((cost_old - cost_new) / T).
  bool accept = false;
  if (cost) accept = !current_cost_ || acceptance_draw_ < std::exp((*current_cost_ - *cost) / temperature_);
  if (accept) {
    current_ = proposal_;
    current_cost_ = cost;
  }
  temperature_ *= cooling_;  // line 17
  phase_ = Phase::kReady;
  TakeObserved();
}

Result<std::unique_ptr<Optimizer>> MakeAnnealing(const StudyConfig& config, const PriorData& prior) {
  AnnealingOptions options;
  for (const ParameterRange& range : config.space) {
    options.lower.push_back(range.lower);
    options.upper.push_back(range.upper);
  }
  options.t0 = config.annealing.t0;
  options.t_min = config.annealing.t_min;
  options.cooling = config.annealing.cooling;
  options.seed = config.seed;
  const std::string initial =
      config.annealing.initial.empty() ? (config.prior_study ? "prior" : "random") : config.annealing.initial;
  if (initial == "prior") {
    if (!config.prior_study) return Status::InvalidArgument("annealing: algorithm.initial is \"prior\" but the study has no prior");
    const std::vector<PriorObservation> ranked = RankPriorGaits(prior, config.space);
    if (ranked.empty())
      return Status::InvalidArgument("annealing: prior study '" + *config.prior_study + "' has no completed trial inside the box (" +
                           std::to_string(prior.size()) +
                           " completed trials); use algorithm.initial \"random\" or run more of the prior");
    options.initial = ranked.front().point;
  } else if (initial != "random") {
    return Status::InvalidArgument("annealing: algorithm.initial must be \"prior\" or \"random\", got \"" + initial + "\"");
  }
  if (Status valid = options.Validate(); !valid.ok()) return Status::InvalidArgument("annealing: " + valid.message());
  return std::unique_ptr<Optimizer>(new AnnealingOptimizer(options));
}

}  // namespace gaitopt::server
