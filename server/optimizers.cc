// The random and grid optimisers, and MakeOptimizer over every algorithm.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "server/annealing.h"
#include "server/nelder_mead.h"
#include "server/optimizer.h"
#include "server/ucl.h"

namespace gaitopt::server {

std::uint64_t SplitMix64::Next() {
  std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double SplitMix64::Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

void MeasuredBest::Add(const Point& point, double cost) {
  auto& [count, sum] = runs_[point];
  ++count;
  sum += cost;
}

std::optional<Point> MeasuredBest::Best() const {
  std::optional<Point> best;
  std::pair<int, double> best_key{0, 0.0};
  for (const auto& [point, run] : runs_) {
    const double mean = run.second / run.first;
    if (!best || run.first > best_key.first || (run.first == best_key.first && mean < best_key.second)) {
      best = point;
      best_key = {run.first, mean};
    }
  }
  return best;
}

namespace {

// Uniform random points in the continuous box, from the study's seed. An observed gait counts towards
// the recommendation only.
class RandomOptimizer : public Optimizer {
 public:
  explicit RandomOptimizer(const StudyConfig& config) : space_(config.space), rng_(config.seed) {}
  std::optional<Point> Ask() override {
    Point point;
    for (const ParameterRange& range : space_) point.push_back(range.lower + (range.upper - range.lower) * rng_.Uniform());
    return point;
  }
  void Tell(const Point& point, double cost) override { measured_.Add(point, cost); }
  void TellFailed(const Point&) override {}
  void Observe(const Point& point, double cost) override { measured_.Add(point, cost); }
  std::optional<Point> Recommendation() const override { return measured_.Best(); }
  std::optional<ModelSnapshot> Snapshot() const override { return std::nullopt; }

 private:
  std::vector<ParameterRange> space_;
  SplitMix64 rng_;
  MeasuredBest measured_;
};

// Every arm of the grid, `repeats` times, first parameter varying slowest; then nothing. This is how a
// simulation prior is filled. An observed gait counts towards the recommendation only.
class GridOptimizer : public Optimizer {
 public:
  explicit GridOptimizer(const StudyConfig& config)
      : space_(config.space), arms_(config.GridSize()), total_(config.GridSize() * config.repeats) {}
  std::optional<Point> Ask() override {
    if (next_ >= total_) return std::nullopt;
    std::int64_t index = next_++ % arms_;
    Point point(space_.size());
    for (std::size_t d = space_.size(); d-- > 0;) {
      point[d] = space_[d].GridValue(static_cast<int>(index % space_[d].steps));
      index /= space_[d].steps;
    }
    return point;
  }
  void Tell(const Point& point, double cost) override { measured_.Add(point, cost); }
  void TellFailed(const Point&) override {}
  void Observe(const Point& point, double cost) override { measured_.Add(point, cost); }
  std::optional<Point> Recommendation() const override { return measured_.Best(); }
  std::optional<ModelSnapshot> Snapshot() const override { return std::nullopt; }

 private:
  std::vector<ParameterRange> space_;
  MeasuredBest measured_;
  std::int64_t arms_;
  std::int64_t total_;
  std::int64_t next_ = 0;
};

}  // namespace

Status ValidateBox(const std::vector<double>& lower, const std::vector<double>& upper) {
  const std::size_t d = lower.size();
  if (d == 0 || upper.size() != d) return Status::InvalidArgument("the box needs the same number (>= 1) of lower and upper bounds");
  for (std::size_t i = 0; i < d; ++i)
    if (!std::isfinite(lower[i]) || !std::isfinite(upper[i]) || !(lower[i] < upper[i]))
      return Status::InvalidArgument("box[" + std::to_string(i) + "]: lower (" + FormatNumber(lower[i]) +
                           ") must be below upper (" + FormatNumber(upper[i]) + ")");
  return Status::Ok();
}

Result<std::unique_ptr<Optimizer>> MakeOptimizer(const StudyConfig& config, const PriorData& prior) {
  // Configs built in code (benchmarks, a changed seed) pass the same checks as a study file.
  if (std::string why; !config.Valid(&why)) return Status::InvalidArgument("study: " + why);
  if (config.algorithm == "random") return std::unique_ptr<Optimizer>(new RandomOptimizer(config));
  if (config.algorithm == "grid") return std::unique_ptr<Optimizer>(new GridOptimizer(config));
  if (config.algorithm == "nelder-mead") return MakeNelderMead(config, prior);
  if (config.algorithm == "annealing") return MakeAnnealing(config, prior);
  if (config.algorithm == "ucl") return MakeUcl(config, prior);
  return Status::InvalidArgument("algorithm '" + config.algorithm + "' is not available in this build");
}

}  // namespace gaitopt::server
