// Simulated annealing on a study's continuous box: the paper's Algorithm 1 with the Metropolis rule the
// right way round. One trial at a time:
//
//   the first Ask is the initial gait (the prior's best, or uniform in the box); its cost is cost_old.
//   while T > t_min: Ask proposes the current gait with ONE coordinate j (uniform over the d) redrawn
//   uniformly in its bounds; Tell accepts it when u < exp((cost_old - cost_new) / T), u uniform in [0, 1),
//   so an improvement (or an equal cost) is always accepted; then T <- cooling * T.
//   then Ask returns nullopt for good, and the scheduler completes the study once no trial is running.
//
// That makes ceil(log(t_min / t0) / log(cooling)) proposals after the initial gait (22 with the paper's
// 1, 0.05, 0.87), unless the study's budget ends it sooner.
//
// A gait taken from the prior is evaluated again: its prior cost was measured on another robot (usually
// the simulator), and the Metropolis rule must compare costs measured on this one.
//
// Randomness: one SplitMix64 stream from the study's seed. A random initial gait takes d numbers (one
// per coordinate, in space order) when the optimiser is built; each proposal takes exactly three, j, the
// new value and u, when it is asked, whatever happens to it. So the proposals are a pure function of the
// seed, the initial gait and the Ask/Tell sequence, which the scheduler's replay after a restart needs.
//
// While a point is out Ask returns nullopt (a second agent waits). A failed trial is never accepted (the
// temperature still cools); a failed initial gait leaves cost_old unknown, and the first proposal that
// gets a cost is accepted. A Tell for a point the optimiser is not waiting for is ignored.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "gait/status.h"
#include "server/optimizer.h"
#include "study/study.h"

namespace gaitopt::server {

// One annealing run in plain numbers.
struct AnnealingOptions {
  std::vector<double> lower;  // the box, one entry per parameter, lower < upper
  std::vector<double> upper;
  Point initial;              // the initial gait inside the box; empty: uniform in the box from the seed
  double t0 = 1.0;            // > 0
  double t_min = 0.05;        // in (0, t0)
  double cooling = 0.87;      // in (0, 1)
  std::uint64_t seed = 1;
  // Ok, or which field is wrong and why.
  Status Validate() const;
};

class AnnealingOptimizer : public Optimizer {
 public:
  // Requires options.Validate().ok().
  explicit AnnealingOptimizer(const AnnealingOptions& options);

  std::optional<Point> Ask() override;
  void Tell(const Point& point, double cost) override;
  void TellFailed(const Point& point) override;
  // A gait a person queued or measured: it becomes the current point when it costs less than the
  // current one (or the current one has no cost yet; before the initial gait is asked, it replaces it).
  // While a point is out it waits until that point is judged. The temperature does not change.
  void Observe(const Point& point, double cost) override;
  std::optional<Point> Recommendation() const override { return Current(); }
  std::optional<ModelSnapshot> Snapshot() const override { return std::nullopt; }

  // theta_old and cost_old (nullopt until the initial gait, or a later one, has a cost).
  const Point& Current() const { return current_; }
  std::optional<double> CurrentCost() const { return current_cost_; }
  // The temperature the next proposal is judged at.
  double Temperature() const { return temperature_; }
  // True once T <= t_min: nothing more to propose.
  bool Cooled() const { return temperature_ <= t_min_; }

 private:
  enum class Phase { kInitialNotAsked, kAwaitingInitial, kReady, kAwaitingProposal };

  void Judge(const Point& point, std::optional<double> cost);
  void TakeObserved();

  std::vector<double> lower_;
  std::vector<double> upper_;
  double t_min_;
  double cooling_;
  SplitMix64 rng_;
  Point current_;
  std::optional<double> current_cost_;
  double temperature_;
  Phase phase_ = Phase::kInitialNotAsked;
  Point proposal_;
  double acceptance_draw_ = 0.0;  // u of the proposal that is out
  std::vector<std::pair<Point, double>> observed_;  // Observe'd while a point was out
};

// An annealing study's optimiser: the initial gait is the best of RankPriorGaits (server/nelder_mead.h)
// when algorithm.initial is "prior", else uniform in the box. Fails, naming the problem, when the prior
// has no gait inside the box.
Result<std::unique_ptr<Optimizer>> MakeAnnealing(const StudyConfig& config, const PriorData& prior);

}  // namespace gaitopt::server
