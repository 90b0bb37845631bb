// The ask/tell interface every optimiser implements (random, grid, ucl, nelder-mead, annealing).
// An optimiser never owns the loop and never blocks: the scheduler asks it for a point when an agent
// wants work and tells it the cost when a result is stored. Its state is a pure function of the study
// config and the sequence of Ask/Tell calls, so the server rebuilds it after a restart by replaying the
// recorded trials in their ask/tell order. Points are in the study's space order, in natural units.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gait/status.h"
#include "study/study.h"

namespace gaitopt::server {

// An optimiser's model as the server stores it after a result (ServerStore::StorePosterior).
struct ModelSnapshot {
  int observation_count = 0;
  std::string hyperparameters_json;  // the model's parameters (README "gaitopt posterior")
  std::string data;                  // its state over the search space, optimiser-defined bytes
};

// A model update computed off the server's loop (a hyper-parameter refit and the posterior rebuilt under
// it): optimiser-defined, made by a ModelJob's work and handed back to the optimiser that made the job.
struct ModelUpdate {
  virtual ~ModelUpdate() = default;
  // What a replay needs, besides the version, to compute this update again bit for bit (work the job did
  // that depended on when it ran): optimiser-defined text, stored with the install; "" for none.
  virtual std::string Plan() const { return ""; }
};

// Work an optimiser wants done off the loop. `version` is the number of observations it is computed
// from. `work` is self-contained (it holds copies of everything it reads), so any thread may run it once,
// while the optimiser goes on answering Ask and Tell from the model it has.
struct ModelJob {
  int version = 0;
  std::function<std::unique_ptr<ModelUpdate>()> work;
};

class Optimizer {
 public:
  virtual ~Optimizer() = default;
  // The next point to evaluate, or nullopt when the optimiser has nothing more to propose.
  virtual std::optional<Point> Ask() = 0;
  // The measured cost of a point it proposed (lower is better).
  virtual void Tell(const Point& point, double cost) = 0;
  // A proposed point whose trial failed (no cost).
  virtual void TellFailed(const Point& point) = 0;
  // The measured cost of a point it did not propose: a gait a person queued (`study enqueue`) or a result
  // measured by hand (`study tell`). Each optimiser uses it as its method allows (see its header); none
  // counts it as the answer to a point it has out. The point is inside the study's space.
  virtual void Observe(const Point& point, double cost) = 0;
  // The gait the optimiser would hand over now as its best: ucl's largest posterior mean among the arms it
  // has observed, nelder-mead's best
  // vertex, annealing's current point, random's and grid's best measured gait (MeasuredBest). nullopt
  // before it has anything to recommend.
  virtual std::optional<Point> Recommendation() const = 0;
  // The model to store after a result, or nullopt for optimisers without one (all but ucl).
  virtual std::optional<ModelSnapshot> Snapshot() const = 0;

  // Background model updates (only ucl has a model to update). Off (the default): Tell and Observe
  // update the model themselves. On: they only condition the current model, and a model update that
  // falls due is handed out by TakeModelJob, to be run anywhere and installed with InstallModel. The state
  // is then a function of the Ask/Tell sequence and of where in it each update was installed, which the
  // scheduler records (ServerStore::RecordModelUpdate) and a replay repeats with ReplayModelUpdate.
  virtual void SetBackgroundModel(bool /*on*/) {}
  // The update now due, or nullopt when none is or one is out (taken and neither installed nor dropped).
  virtual std::optional<ModelJob> TakeModelJob() { return std::nullopt; }
  // Installs the update of the job taken for `version`.
  virtual void InstallModel(int /*version*/, std::unique_ptr<ModelUpdate> /*update*/) {}
  // The job out will not be installed (its result could not be recorded): the next TakeModelJob makes
  // a fresh one.
  virtual void DropModelJob() {}
  // What installing the job for `version`, whose update had `plan`, did at this point, computed here and
  // now (a replay).
  virtual void ReplayModelUpdate(int /*version*/, const std::string& /*plan*/) {}
};

// The measured gait an optimiser without a model recommends: the one with the most completed trials,
// then the lowest mean cost among those.
class MeasuredBest {
 public:
  void Add(const Point& point, double cost);
  std::optional<Point> Best() const;

 private:
  std::map<Point, std::pair<int, double>> runs_;  // gait -> (completed trials, cost sum)
};

// One completed trial of a study's prior study (usually run in simulation), with its point mapped into
// this study's space order.
struct PriorObservation {
  Point point;
  double cost = 0.0;
};
using PriorData = std::vector<PriorObservation>;

// The optimiser a study's algorithm names, given its prior study's completed trials (empty without a
// prior). Fails when the config is not Valid, for algorithms this build does not have, or when the
// algorithm needs a prior it lacks.
Result<std::unique_ptr<Optimizer>> MakeOptimizer(const StudyConfig& config, const PriorData& prior = {});

// Ok when lower and upper have the same number (>= 1) of finite bounds with lower < upper in each; else
// which one is wrong (the continuous box of nelder-mead and annealing).
Status ValidateBox(const std::vector<double>& lower, const std::vector<double>& upper);

// A deterministic 64-bit generator (splitmix64) whose sequence does not depend on the standard library.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next();
  double Uniform();  // in [0, 1), 53 random bits

 private:
  std::uint64_t state_;
};

}  // namespace gaitopt::server
