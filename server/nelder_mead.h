// Nelder–Mead on a study's continuous box, as an ask/tell state machine. It proposes exactly
// the points scipy.optimize.minimize(method="Nelder-Mead", bounds=..., options={"initial_simplex": ...,
// "xatol": ..., "fatol": ...}) of scipy 1.10 evaluates, in the same order (tests/golden/
// make_nelder_mead_golden.py checks this to 1e-9): standard coefficients (rho 1, chi 2, psi 0.5,
// sigma 0.5), every new point clipped into the box, the simplex re-sorted by cost after each iteration.
//
// Each vertex evaluation is one trial. Reflection, expansion and the contractions need the previous cost,
// so while one of those points is out Ask returns nullopt (the scheduler tells the agent to wait). The
// d+1 points of the initial simplex and the d points of a shrink do not depend on each other: Ask hands
// them all out at once and Tell takes their costs in any order.
//
// Stopping: when every vertex lies within xatol of the best one in every coordinate and every vertex's
// cost within fatol of the best cost (scipy's test, checked before each iteration), the optimiser has
// converged and Ask returns nullopt for good; the scheduler completes the study once no trial is running.
// The study's budget may end it sooner.
//
// A failed trial (TellFailed, or a cost that is not finite) counts as kFailedTrialCost, worse than any
// measured gait, so the simplex moves away from it; the value is finite so the stopping test stays
// well defined even when several vertices failed.
//
// A Tell for a point the optimiser is not waiting for is ignored. An Observe (a gait a person queued or
// measured) waits for the end of the current iteration; there, after the re-sort, it replaces the worst
// vertex when it costs less and leaves the simplex non-degenerate, and the simplex is sorted again, so
// the next iteration reflects away from the new worst. After convergence it changes nothing. The state
// is a pure function of the options and the Ask/Tell/Observe sequence, which is what the scheduler's
// replay after a restart needs.
#pragma once

#include <cstddef>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "gait/status.h"
#include "server/optimizer.h"
#include "study/study.h"

namespace gaitopt::server {

// The cost a failed trial counts as.
inline constexpr double kFailedTrialCost = std::numeric_limits<double>::max();

// One Nelder–Mead run in plain numbers: the box and the study's nelder-mead settings.
struct NelderMeadOptions {
  std::vector<double> lower;           // the box, one entry per parameter (d of them), lower < upper
  std::vector<double> upper;
  std::vector<Point> initial_simplex;  // d+1 affinely independent vertices inside the box
  double xatol = 1e-4;
  double fatol = 1e-4;
  // Ok, or which field is wrong and why.
  Status Validate() const;
};

class NelderMeadOptimizer : public Optimizer {
 public:
  // Requires options.Validate().ok().
  explicit NelderMeadOptimizer(NelderMeadOptions options);

  std::optional<Point> Ask() override;
  void Tell(const Point& point, double cost) override;
  void TellFailed(const Point& point) override;
  void Observe(const Point& point, double cost) override;
  std::optional<Point> Recommendation() const override {
    return simplex_.empty() ? std::nullopt : std::optional<Point>(BestVertex());
  }
  std::optional<ModelSnapshot> Snapshot() const override { return std::nullopt; }

  // True once the xatol/fatol test has passed.
  bool Converged() const { return step_ == Step::kConverged; }
  // The lowest-cost vertex and its cost (scipy's result x and fun); meaningful once the initial simplex
  // has been evaluated.
  const Point& BestVertex() const { return simplex_.front().point; }
  double BestCost() const { return simplex_.front().cost; }

 private:
  enum class Step { kInitialSimplex, kReflect, kExpand, kContractOutside, kContractInside, kShrink, kConverged };
  struct Vertex {
    Point point;
    double cost = 0.0;
  };
  struct Evaluation {
    Point point;
    bool asked = false;
    bool told = false;
    double cost = 0.0;
  };

  void Record(const Point& point, double cost);
  void Advance();
  void AfterReflection();
  void ReplaceWorst(const Evaluation& evaluation);
  void BeginShrink();
  void EndIteration();
  void TakeObserved();
  bool ToleranceReached() const;
  // centroid_weight * centroid + worst_weight * worst, clipped into the box: scipy's xr, xe, xc and xcc.
  Point Combine(double centroid_weight, double worst_weight) const;
  Point Clip(Point point) const;
  void Propose(Step step, std::vector<Point> points);

  NelderMeadOptions options_;
  std::vector<Vertex> simplex_;     // d+1 vertices, sorted by cost after every iteration
  Step step_ = Step::kInitialSimplex;
  std::vector<Evaluation> batch_;   // the points the current step evaluates
  Point centroid_;                  // of all vertices but the worst, this iteration
  Evaluation reflected_;            // this iteration's reflected point and its cost
  std::vector<Vertex> observed_;    // Observe'd gaits waiting for the end of the iteration
};

// The distinct gaits of a prior study that lie inside the study's box, each with the mean cost of its
// trials (a simulation prior may run each arm several times), lowest mean cost first; equal means keep
// the order in which the prior first ran them. Used for the starting points of nelder-mead and annealing.
std::vector<PriorObservation> RankPriorGaits(const PriorData& prior, const std::vector<ParameterRange>& space);

// A nelder-mead study's optimiser. Its initial simplex is algorithm.initial_simplex when the study file
// gives one, otherwise the best d+1 gaits of the prior (RankPriorGaits order, skipping a gait that is
// affinely dependent on the ones already chosen, e.g. a third one on the line through the first two).
// Their prior costs come from another robot or the simulator, so every vertex is evaluated again here.
// Fails, naming the problem, when the prior has too few such gaits.
Result<std::unique_ptr<Optimizer>> MakeNelderMead(const StudyConfig& config, const PriorData& prior);

}  // namespace gaitopt::server
