// Nelder–Mead as a state machine over the steps of scipy 1.10's _minimize_neldermead
// (scipy/optimize/_optimize.py). Each arithmetic expression is written in scipy's order of operations
// so the points agree to the last bit, not just to a tolerance.
#include "server/nelder_mead.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <utility>

namespace gaitopt::server {
namespace {

// scipy's non-adaptive coefficients: reflection, expansion, contraction, shrink.
constexpr double kRho = 1.0;
constexpr double kChi = 2.0;
constexpr double kPsi = 0.5;
constexpr double kSigma = 0.5;

std::string VertexPath(std::size_t vertex, std::size_t coordinate) {
  return "initial_simplex[" + std::to_string(vertex) + "][" + std::to_string(coordinate) + "]";
}

std::vector<double> Lowers(const std::vector<ParameterRange>& space) {
  std::vector<double> lower;
  for (const ParameterRange& range : space) lower.push_back(range.lower);
  return lower;
}

std::vector<double> Uppers(const std::vector<ParameterRange>& space) {
  std::vector<double> upper;
  for (const ParameterRange& range : space) upper.push_back(range.upper);
  return upper;
}

bool InsideBox(const Point& point, const std::vector<double>& lower, const std::vector<double>& upper) {
  if (point.size() != lower.size()) return false;
  for (std::size_t i = 0; i < point.size(); ++i)
    if (!(point[i] >= lower[i] && point[i] <= upper[i])) return false;
  return true;
}

}  // namespace

Status NelderMeadOptions::Validate() const {
  if (Status box = ValidateBox(lower, upper); !box.ok()) return box;
  const std::size_t d = lower.size();
  if (initial_simplex.size() != d + 1)
    return Status::InvalidArgument("initial_simplex: needs d+1 = " + std::to_string(d + 1) + " vertices, got " +
                         std::to_string(initial_simplex.size()));
  for (std::size_t k = 0; k < initial_simplex.size(); ++k) {
    if (initial_simplex[k].size() != d)
      return Status::InvalidArgument("initial_simplex[" + std::to_string(k) + "]: needs " + std::to_string(d) +
                           " coordinates, got " + std::to_string(initial_simplex[k].size()));
    for (std::size_t i = 0; i < d; ++i) {
      const double value = initial_simplex[k][i];
      if (!(std::isfinite(value) && value >= lower[i] && value <= upper[i]))
        return Status::InvalidArgument(VertexPath(k, i) + ": must be in [" + FormatNumber(lower[i]) + ", " + FormatNumber(upper[i]) +
                             "], got " + FormatNumber(value));
    }
  }
  if (std::optional<std::size_t> dependent = FirstAffinelyDependentVertex(initial_simplex, lower, upper))
    return Status::InvalidArgument("initial_simplex[" + std::to_string(*dependent) +
                         "]: lies in the affine hull of the vertices before it; a degenerate simplex cannot search "
                         "the whole box");
  if (!(std::isfinite(xatol) && xatol >= 0.0)) return Status::InvalidArgument("xatol: must be finite and >= 0, got " + FormatNumber(xatol));
  if (!(std::isfinite(fatol) && fatol >= 0.0)) return Status::InvalidArgument("fatol: must be finite and >= 0, got " + FormatNumber(fatol));
  return Status::Ok();
}

NelderMeadOptimizer::NelderMeadOptimizer(NelderMeadOptions options) : options_(std::move(options)) {
  // scipy: sim = np.clip(initial_simplex, lower_bound, upper_bound); fsim = np.full((N + 1,), np.inf).
  std::vector<Point> vertices;
  for (const Point& vertex : options_.initial_simplex) {
    vertices.push_back(Clip(vertex));
    simplex_.push_back({vertices.back(), std::numeric_limits<double>::infinity()});
  }
  centroid_.assign(options_.lower.size(), 0.0);
  Propose(Step::kInitialSimplex, std::move(vertices));
}

std::optional<Point> NelderMeadOptimizer::Ask() {
  for (Evaluation& evaluation : batch_) {
    if (evaluation.asked) continue;
    evaluation.asked = true;
    return evaluation.point;
  }
  return std::nullopt;  // converged, or waiting for the cost of a point already out
}

void NelderMeadOptimizer::Tell(const Point& point, double cost) {
  Record(point, std::isfinite(cost) ? cost : kFailedTrialCost);
}

void NelderMeadOptimizer::TellFailed(const Point& point) { Record(point, kFailedTrialCost); }

void NelderMeadOptimizer::Observe(const Point& point, double cost) {
  if (step_ == Step::kConverged || !std::isfinite(cost) || point.size() != options_.lower.size()) return;
  observed_.push_back({Clip(point), cost});
}

// Each observed gait, in the order observed, replaces the worst vertex when it is better and keeps the
// simplex non-degenerate. Called with the simplex sorted; leaves it sorted.
void NelderMeadOptimizer::TakeObserved() {
  for (const Vertex& observed : observed_) {
    if (!(observed.cost < simplex_.back().cost)) continue;
    const Vertex worst = simplex_.back();
    simplex_.back() = observed;
    std::vector<Point> vertices;
    for (const Vertex& vertex : simplex_) vertices.push_back(vertex.point);
    if (FirstAffinelyDependentVertex(vertices, options_.lower, options_.upper)) {
      simplex_.back() = worst;
      continue;
    }
    std::stable_sort(simplex_.begin(), simplex_.end(),
                     [](const Vertex& a, const Vertex& b) { return a.cost < b.cost; });
  }
  observed_.clear();
}

void NelderMeadOptimizer::Record(const Point& point, double cost) {
  auto waiting = std::find_if(batch_.begin(), batch_.end(), [&](const Evaluation& evaluation) {
    return evaluation.asked && !evaluation.told && evaluation.point == point;
  });
  if (waiting == batch_.end()) return;
  waiting->told = true;
  waiting->cost = cost;
  if (std::all_of(batch_.begin(), batch_.end(), [](const Evaluation& evaluation) { return evaluation.told; }))
    Advance();
}

// Every point of the current step has its cost: take the branch scipy takes.
void NelderMeadOptimizer::Advance() {
  const std::size_t n = simplex_.size() - 1;
  switch (step_) {
    case Step::kInitialSimplex:
      for (std::size_t k = 0; k <= n; ++k) simplex_[k].cost = batch_[k].cost;
      return EndIteration();
    case Step::kReflect:
      reflected_ = batch_.front();
      return AfterReflection();
    case Step::kExpand:
      // if fxe < fxr: sim[-1] = xe else: sim[-1] = xr
      ReplaceWorst(batch_.front().cost < reflected_.cost ? batch_.front() : reflected_);
      return EndIteration();
    case Step::kContractOutside:
      // if fxc <= fxr: sim[-1] = xc else: doshrink = 1
      if (!(batch_.front().cost <= reflected_.cost)) return BeginShrink();
      ReplaceWorst(batch_.front());
      return EndIteration();
    case Step::kContractInside:
      // if fxcc < fsim[-1]: sim[-1] = xcc else: doshrink = 1
      if (!(batch_.front().cost < simplex_[n].cost)) return BeginShrink();
      ReplaceWorst(batch_.front());
      return EndIteration();
    case Step::kShrink:
      for (std::size_t j = 1; j <= n; ++j) simplex_[j] = {batch_[j - 1].point, batch_[j - 1].cost};
      return EndIteration();
    case Step::kConverged:
      return;
  }
}

void NelderMeadOptimizer::AfterReflection() {
  const std::size_t n = simplex_.size() - 1;
  const double fxr = reflected_.cost;
  if (fxr < simplex_[0].cost) {
    // xe = (1 + rho * chi) * xbar - rho * chi * sim[-1]
    return Propose(Step::kExpand, {Combine(1 + kRho * kChi, -(kRho * kChi))});
  }
  if (fxr < simplex_[n - 1].cost) {  // fsim[-2]
    ReplaceWorst(reflected_);
    return EndIteration();
  }
  if (fxr < simplex_[n].cost) {
    // xc = (1 + psi * rho) * xbar - psi * rho * sim[-1]
    return Propose(Step::kContractOutside, {Combine(1 + kPsi * kRho, -(kPsi * kRho))});
  }
  // xcc = (1 - psi) * xbar + psi * sim[-1]
  Propose(Step::kContractInside, {Combine(1 - kPsi, kPsi)});
}

void NelderMeadOptimizer::ReplaceWorst(const Evaluation& evaluation) {
  simplex_.back() = {evaluation.point, evaluation.cost};
}

void NelderMeadOptimizer::BeginShrink() {
  // for j in one2np1: sim[j] = np.clip(sim[0] + sigma * (sim[j] - sim[0]), lower_bound, upper_bound)
  const Point& best = simplex_.front().point;
  std::vector<Point> points;
  for (std::size_t j = 1; j < simplex_.size(); ++j) {
    Point point(best.size());
    for (std::size_t i = 0; i < best.size(); ++i) point[i] = best[i] + kSigma * (simplex_[j].point[i] - best[i]);
    points.push_back(Clip(std::move(point)));
  }
  Propose(Step::kShrink, std::move(points));
}

// scipy's `finally` block and the top of its loop: re-sort, test for convergence, reflect.
void NelderMeadOptimizer::EndIteration() {
  // ind = np.argsort(fsim). numpy's default argsort is an introsort that sorts fewer than 17 elements
  // by insertion, which keeps equal costs in their order: a stable sort. (The golden cases have no
  // ties between different points, so they do not depend on this.)
  std::stable_sort(simplex_.begin(), simplex_.end(),
                   [](const Vertex& a, const Vertex& b) { return a.cost < b.cost; });
  TakeObserved();
  if (ToleranceReached()) {
    step_ = Step::kConverged;
    batch_.clear();
    return;
  }
  // xbar = np.add.reduce(sim[:-1], 0) / N: the first N vertices summed in order, then divided.
  const std::size_t n = simplex_.size() - 1;
  for (std::size_t i = 0; i < centroid_.size(); ++i) {
    double sum = simplex_[0].point[i];
    for (std::size_t k = 1; k < n; ++k) sum += simplex_[k].point[i];
    centroid_[i] = sum / static_cast<double>(n);
  }
  // xr = (1 + rho) * xbar - rho * sim[-1]
  Propose(Step::kReflect, {Combine(1 + kRho, -kRho)});
}

// max(abs(sim[1:] - sim[0])) <= xatol and max(abs(fsim[0] - fsim[1:])) <= fatol
bool NelderMeadOptimizer::ToleranceReached() const {
  const Vertex& best = simplex_.front();
  double largest_step = 0.0;
  double largest_cost_gap = 0.0;
  for (std::size_t k = 1; k < simplex_.size(); ++k) {
    for (std::size_t i = 0; i < best.point.size(); ++i)
      largest_step = std::max(largest_step, std::abs(simplex_[k].point[i] - best.point[i]));
    largest_cost_gap = std::max(largest_cost_gap, std::abs(best.cost - simplex_[k].cost));
  }
  return largest_step <= options_.xatol && largest_cost_gap <= options_.fatol;
}

// a * xbar + b * sim[-1]. IEEE x - y is x + (-y) exactly, so scipy's "a * xbar - c * sim[-1]" is this
// with b = -c, bit for bit.
Point NelderMeadOptimizer::Combine(double centroid_weight, double worst_weight) const {
  const Point& worst = simplex_.back().point;
  Point point(worst.size());
  for (std::size_t i = 0; i < worst.size(); ++i) point[i] = centroid_weight * centroid_[i] + worst_weight * worst[i];
  return Clip(std::move(point));
}

// np.clip(x, lower, upper), which numpy computes as min(max(x, lower), upper) with max(a, b) = a > b ? a : b.
Point NelderMeadOptimizer::Clip(Point point) const {
  for (std::size_t i = 0; i < point.size(); ++i) {
    const double raised = point[i] > options_.lower[i] ? point[i] : options_.lower[i];
    point[i] = raised < options_.upper[i] ? raised : options_.upper[i];
  }
  return point;
}

void NelderMeadOptimizer::Propose(Step step, std::vector<Point> points) {
  step_ = step;
  batch_.clear();
  for (Point& point : points) batch_.push_back({std::move(point), false, false, 0.0});
}

std::vector<PriorObservation> RankPriorGaits(const PriorData& prior, const std::vector<ParameterRange>& space) {
  const std::vector<double> lower = Lowers(space);
  const std::vector<double> upper = Uppers(space);
  struct Gait {
    Point point;
    double cost_sum = 0.0;
    int trials = 0;
  };
  std::vector<Gait> gaits;  // in the order the prior first ran them
  std::map<Point, std::size_t> index;
  for (const PriorObservation& observation : prior) {
    if (!std::isfinite(observation.cost) || !InsideBox(observation.point, lower, upper)) continue;
    auto [found, inserted] = index.emplace(observation.point, gaits.size());
    if (inserted) gaits.push_back({observation.point});
    gaits[found->second].cost_sum += observation.cost;
    ++gaits[found->second].trials;
  }
  std::vector<PriorObservation> ranked;
  for (const Gait& gait : gaits) ranked.push_back({gait.point, gait.cost_sum / gait.trials});
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const PriorObservation& a, const PriorObservation& b) { return a.cost < b.cost; });
  return ranked;
}

Result<std::unique_ptr<Optimizer>> MakeNelderMead(const StudyConfig& config, const PriorData& prior) {
  NelderMeadOptions options;
  options.lower = Lowers(config.space);
  options.upper = Uppers(config.space);
  options.xatol = config.nelder_mead.xatol;
  options.fatol = config.nelder_mead.fatol;
  const std::size_t needed = config.space.size() + 1;
  if (!config.nelder_mead.initial_simplex.empty()) {
    options.initial_simplex = config.nelder_mead.initial_simplex;
  } else {
    if (!config.prior_study)
      return Status::InvalidArgument("nelder-mead: needs algorithm.initial_simplex or a prior study to start from");
    const std::vector<PriorObservation> ranked = RankPriorGaits(prior, config.space);
    for (const PriorObservation& gait : ranked) {
      options.initial_simplex.push_back(gait.point);
      if (FirstAffinelyDependentVertex(options.initial_simplex, options.lower, options.upper))
        options.initial_simplex.pop_back();
      if (options.initial_simplex.size() == needed) break;
    }
    if (options.initial_simplex.size() < needed)
      return Status::InvalidArgument("nelder-mead: the initial simplex needs d+1 = " + std::to_string(needed) +
                           " affinely independent gaits inside the box, but prior study '" + *config.prior_study +
                           "' has only " + std::to_string(options.initial_simplex.size()) + " (of " +
                           std::to_string(ranked.size()) + " distinct gaits inside the box in " +
                           std::to_string(prior.size()) +
                           " completed trials); give algorithm.initial_simplex or run more of the prior");
  }
  if (Status valid = options.Validate(); !valid.ok()) return Status::InvalidArgument("nelder-mead: " + valid.message());
  return std::unique_ptr<Optimizer>(new NelderMeadOptimizer(std::move(options)));
}

}  // namespace gaitopt::server
