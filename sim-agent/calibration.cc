#include "sim-agent/calibration.h"
#include "gait/json_text.h"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>

#include <nlohmann/json.hpp>

namespace gaitopt::sim {
namespace {

struct GridField {
  const char* name;
  std::vector<double> GammaGrid::*values;
  double ModelParams::*member;
};

const GridField kGridFields[] = {
    {"leg_stiffness_n_per_m", &GammaGrid::leg_stiffness_n_per_m, &ModelParams::leg_stiffness_n_per_m},
    {"joint_damping_nms_per_rad", &GammaGrid::joint_damping_nms_per_rad, &ModelParams::joint_damping_nms_per_rad},
    {"max_joint_torque_nm", &GammaGrid::max_joint_torque_nm, &ModelParams::max_joint_torque_nm},
    {"leg_mass_kg", &GammaGrid::leg_mass_kg, &ModelParams::leg_mass_kg},
};

std::string Describe(const Gamma& g) {
  std::ostringstream out;
  out << "leg_stiffness_n_per_m = " << g.leg_stiffness_n_per_m << ", joint_damping_nms_per_rad = "
      << g.joint_damping_nms_per_rad << ", max_joint_torque_nm = " << g.max_joint_torque_nm
      << ", leg_mass_kg = " << g.leg_mass_kg;
  return out.str();
}

Status CheckGridValues(const GridField& field, const nlohmann::json& list, std::vector<double>* values) {
  const std::string name = field.name;
  if (!list.is_array() || list.empty()) return Status::InvalidArgument("grid: " + name + " must be a non-empty list of numbers");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string where = name + "[" + std::to_string(i) + "]";
    if (!list[i].is_number() || !std::isfinite(list[i].get<double>()))
      return Status::InvalidArgument("grid: " + where + " must be a finite number, got " + list[i].dump());
    const double value = list[i].get<double>();
    if (!values->empty() && !(value > values->back()))
      return Status::InvalidArgument("grid: " + name + " must be strictly increasing, but " + where + " = " + list[i].dump() +
                           " follows " + nlohmann::json(values->back()).dump());
    // The range is ModelParams' own, judged with every other parameter at its default.
    ModelParams probe;
    probe.*field.member = value;
    if (std::string why; !probe.Valid(&why)) return Status::InvalidArgument("grid: " + where + ": " + why);
    values->push_back(value);
  }
  return Status::Ok();
}

// Cost of one sample at one set of parameters, or why it has none.
Result<double> SimulatedCost(QrhexModel* model, const CalibrationSample& sample, const CostSettings& cost) {
  Result<TrialRecord> record = model->Run({sample.gait, sample.duration_s, sample.sample_rate_hz});
  if (!record.ok()) return record.status();
  Result<GaitMetrics> metrics = ScoreTrace(record->trace, sample.gait.frequency_hz, cost);
  if (!metrics.ok()) return metrics.status();
  return metrics->cost;
}

Status CheckSamples(const std::vector<CalibrationSample>& samples, const CostSettings& cost) {
  if (samples.empty()) return Status::InvalidArgument("calibration needs at least one sample");
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const std::string where = "sample " + std::to_string(i) + ": ";
    if (std::string why; !samples[i].gait.Valid(&why)) return Status::InvalidArgument(where + "gait: " + why);
    if (std::string why; !cost.Valid(samples[i].gait.frequency_hz, &why))
      return Status::InvalidArgument(where + "cost settings: " + why);
    if (!std::isfinite(samples[i].physical_cost)) return Status::InvalidArgument(where + "physical_cost must be finite");
  }
  return Status::Ok();
}

// Every point of grid, in GammaGrid::At order, with its SSE still to be found. Fails naming the first
// point that makes base invalid.
Result<std::vector<CalibrationPoint>> GridPoints(const GammaGrid& grid, const ModelParams& base) {
  std::vector<CalibrationPoint> points(grid.size());
  for (std::size_t p = 0; p < points.size(); ++p) {
    points[p].gamma = grid.At(p, base);
    if (std::string why; !WithGamma(base, points[p].gamma).Valid(&why))
      return Status::InvalidArgument("grid point " + std::to_string(p) + " (" + Describe(points[p].gamma) +
                           ") makes the model invalid: " + why);
  }
  return points;
}

// Runs every sample at every grid point: worker threads each take the next grid point no worker has
// taken, while the calling thread reports progress.
class GridFit {
 public:
  // Fills in the sse and failure of grid's points; samples, base, cost and *grid must outlive Run.
  GridFit(const std::vector<CalibrationSample>& samples, const ModelParams& base, const CostSettings& cost,
          std::vector<CalibrationPoint>* grid)
      : samples_(samples), base_(base), cost_(cost), grid_(*grid), sim_costs_(grid->size() * samples.size(), 0.0) {}

  // Fits every grid point with min(threads, grid points) workers, calling progress (may be empty) on
  // this thread, and returns when every worker has stopped. Fails only when a thread cannot be started.
  Status Run(int threads, const std::function<void(int done, int total)>& progress) {
    const int workers = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(threads), grid_.size()));
    if (Status status = StartWorkers(workers); !status.ok()) return status;
    ReportProgress(progress);
    for (std::thread& thread : pool_) thread.join();
    return Status::Ok();
  }

  // The simulated cost of sample s at grid point p; after Run.
  double SimCost(std::size_t p, std::size_t s) const { return sim_costs_[p * samples_.size() + s]; }

 private:
  // Runs the samples at grid point p until one fails, summing the squared cost differences.
  void FitPoint(std::size_t p) {
    CalibrationPoint& point = grid_[p];
    QrhexModel model(WithGamma(base_, point.gamma));
    for (std::size_t s = 0; s < samples_.size() && point.failure.empty(); ++s) {
      Result<double> simulated = SimulatedCost(&model, samples_[s], cost_);
      if (!simulated.ok()) {
        point.failure = "sample " + std::to_string(s) + ": " + simulated.message();
        point.sse = std::numeric_limits<double>::infinity();
        break;
      }
      sim_costs_[p * samples_.size() + s] = *simulated;
      const double difference = *simulated - samples_[s].physical_cost;
      point.sse += difference * difference;
    }
  }

  // One worker: fits grid points until none is left, then counts itself out.
  void Work() {
    for (std::size_t p = next_point_++; p < grid_.size(); p = next_point_++) {
      FitPoint(p);
      std::lock_guard<std::mutex> lock(mutex_);
      done_ += static_cast<int>(samples_.size());
      changed_.notify_one();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    --running_;
    changed_.notify_one();
  }

  // Starts the workers. When one cannot be started, stops and joins those that were, and fails.
  Status StartWorkers(int workers) {
    try {
      for (int t = 0; t < workers; ++t) {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          ++running_;
        }
        pool_.emplace_back([this] { Work(); });
      }
    } catch (const std::system_error& error) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        --running_;  // the thread that failed to start
      }
      next_point_ = grid_.size();  // the started workers stop after their current point
      for (std::thread& thread : pool_) thread.join();
      return Status::Internal(std::string("cannot start calibration threads: ") + error.what());
    }
    return Status::Ok();
  }

  // Calls progress, without the lock held, each time the trials done change, until every worker stopped.
  void ReportProgress(const std::function<void(int done, int total)>& progress) {
    const int total = static_cast<int>(grid_.size() * samples_.size());
    std::unique_lock<std::mutex> lock(mutex_);
    int reported = -1;
    for (;;) {
      changed_.wait(lock, [&] { return done_ != reported || running_ == 0; });
      if (done_ != reported && progress) {
        reported = done_;
        const int now = done_;
        lock.unlock();
        progress(now, total);
        lock.lock();
      }
      reported = done_;
      if (running_ == 0) break;
    }
  }

  const std::vector<CalibrationSample>& samples_;
  const ModelParams& base_;
  const CostSettings& cost_;
  std::vector<CalibrationPoint>& grid_;
  // sim_costs_[p * samples + s]: written by exactly one worker each; read after the join.
  std::vector<double> sim_costs_;
  std::vector<std::thread> pool_;
  std::atomic<std::size_t> next_point_{0};
  std::mutex mutex_;
  std::condition_variable changed_;
  int done_ = 0;     // trials done; guarded by mutex_
  int running_ = 0;  // workers started and not yet stopped; guarded by mutex_
};

// result with gamma* set from its fitted grid: the point with the least SSE (the first on ties) among
// those no sample failed at. Fails when every grid point failed.
Result<CalibrationResult> BestFit(CalibrationResult result, const GridFit& fit,
                                  const std::vector<CalibrationSample>& samples, const ModelParams& base) {
  const std::size_t points = result.grid.size();
  std::size_t best = points;
  for (std::size_t p = 0; p < points; ++p)
    if (result.grid[p].failure.empty() && (best == points || result.grid[p].sse < result.grid[best].sse)) best = p;
  if (best == points) return Status::InvalidArgument("every grid point failed; the first: " + result.grid[0].failure);
  result.gamma = result.grid[best].gamma;
  result.params = WithGamma(base, result.gamma);
  result.sse = result.grid[best].sse;
  result.rms = std::sqrt(result.sse / static_cast<double>(samples.size()));
  for (std::size_t s = 0; s < samples.size(); ++s) {
    result.sim_costs.push_back(fit.SimCost(best, s));
    result.physical_costs.push_back(samples[s].physical_cost);
  }
  return result;
}

}  // namespace

ModelParams WithGamma(const ModelParams& base, const Gamma& gamma) {
  ModelParams params = base;
  params.leg_stiffness_n_per_m = gamma.leg_stiffness_n_per_m;
  params.joint_damping_nms_per_rad = gamma.joint_damping_nms_per_rad;
  params.max_joint_torque_nm = gamma.max_joint_torque_nm;
  params.leg_mass_kg = gamma.leg_mass_kg;
  return params;
}

Gamma GammaOf(const ModelParams& p) {
  return {p.leg_stiffness_n_per_m, p.joint_damping_nms_per_rad, p.max_joint_torque_nm, p.leg_mass_kg};
}

std::size_t GammaGrid::size() const {
  std::size_t points = 1;
  for (const GridField& field : kGridFields) points *= std::max<std::size_t>(1, (this->*field.values).size());
  return points;
}

Gamma GammaGrid::At(std::size_t index, const ModelParams& base) const {
  ModelParams params = base;
  for (int f = 3; f >= 0; --f) {  // leg_mass_kg fastest
    const std::vector<double>& values = this->*kGridFields[f].values;
    if (values.empty()) continue;
    params.*kGridFields[f].member = values[index % values.size()];
    index /= values.size();
  }
  return GammaOf(params);
}

Result<GammaGrid> ParseGammaGrid(const std::string& text) {
  Result<nlohmann::json> parsed = ParseJsonText(text);
  if (!parsed.ok()) return parsed.status().Prefixed("grid is ");
  const nlohmann::json document = std::move(parsed).value();
  if (!document.is_object()) return Status::InvalidArgument("grid must be a JSON object of lists keyed by parameter name");
  GammaGrid grid;
  for (const auto& [key, list] : document.items()) {
    const GridField* field = nullptr;
    for (const GridField& candidate : kGridFields)
      if (key == candidate.name) field = &candidate;
    if (field == nullptr)
      return Status::InvalidArgument("grid: unknown key \"" + key +
                           "\" (allowed: leg_stiffness_n_per_m, joint_damping_nms_per_rad, max_joint_torque_nm, "
                           "leg_mass_kg)");
    if (Status status = CheckGridValues(*field, list, &(grid.*field->values)); !status.ok()) return status;
  }
  return grid;
}

Result<GammaGrid> LoadGammaGrid(const std::string& path) {
  Result<std::string> text = ReadTextFile(path, "grid file", kMaxJsonBytes);
  if (!text.ok()) return text.status();
  Result<GammaGrid> grid = ParseGammaGrid(*text);
  if (!grid.ok()) return Status::InvalidArgument(path + ": " + grid.message());
  return grid;
}

Result<CalibrationResult> Calibrate(const std::vector<CalibrationSample>& samples, const GammaGrid& grid,
                                    const ModelParams& base, const CostSettings& cost, int threads,
                                    std::function<void(int done, int total)> progress) {
  if (Status status = CheckSamples(samples, cost); !status.ok()) return status;
  if (threads < 1) return Status::InvalidArgument("threads must be >= 1, got " + std::to_string(threads));
  Result<std::vector<CalibrationPoint>> points = GridPoints(grid, base);
  if (!points.ok()) return points.status();
  CalibrationResult result;
  result.grid = std::move(points).value();
  GridFit fit(samples, base, cost, &result.grid);
  if (Status status = fit.Run(threads, progress); !status.ok()) return status;
  return BestFit(std::move(result), fit, samples, base);
}

}  // namespace gaitopt::sim
