// bo_function_agent: an agent whose "robot" is a known test function, for the bo_suite benchmark
// (tests/bench/bo_suite.py). It joins a study on a running gaitopt-server through the real agent runtime
// (announce, ask for work, deliver through the durable outbox), and answers each assignment with a
// trace whose mean ground speed is v = c - y, where y = f_bias(arm) + noise_sd * z. With the study's
// cost.alpha = 0 the server scores the trial as cost = -v = y - c, so cost differences are exactly the
// function's differences plus the noise.
//
// The point: the study file (--study-file) gives the searched parameters in space order, each with its
// [lower, upper] and steps. An assignment's gait values are mapped back to their grid indices i_d (and
// refused as a failed trial when they are not a grid arm), then to u_d = i_d / (steps_d - 1) in [0, 1] and
// affinely onto the function's domain, axis d of the space to coordinate d of the function.
//
// The noise of the k-th evaluation (k = 0, 1, ...) of arm a is noise_sd * StandardNormal(seed, a, k):
// splitmix64 hashing and Box-Muller (bo_suite.py computes the same numbers), so every method that
// evaluates an arm for the k-th time under the same seed sees the same noise.
//
// --prior-bias transforms f when the agent fills a prior study (u in the unit cube, range = max - min of f
// over the study's grid):
//   shift:  f(reflect(u - 0.2)) on every axis (reflected at the box's faces): the optimum moves by +0.2
//   scale:  0.5 * f + 0.5 * range
//   region: f minus a Gaussian bump (radius 0.15 in u) centred at the interior arm farthest from every
//           near-optimal arm, deep enough to put a false optimum 0.2 * range below the true one
// The speed offset c is --speed-offset, by default max over the grid of f_bias + 10 * noise_sd + 1 (so v
// stays positive). A prior study and the study it seeds must use the same c, or the prior is off by the
// difference: bo_suite.py passes one c per function to every agent.
//
// --print-grid prints the grid, f at every arm (unbiased and biased), c and the function's domain as JSON
// and exits without joining DDS.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "program/program.h"
#include "agent/agent_runtime.h"
#include "agent/body.h"

namespace {

using gaitopt::Result;
using gaitopt::Status;

// --- the test functions ---------------------------------------------------------------------------

struct TestFunction {
  std::string name;
  std::vector<std::pair<double, double>> domain;  // [lower, upper] per coordinate
  std::function<double(const std::vector<double>&)> value;
};

double Branin(const std::vector<double>& x) {
  const double pi = std::numbers::pi;
  const double b = 5.1 / (4.0 * pi * pi), c = 5.0 / pi, t = 1.0 / (8.0 * pi);
  const double inner = x[1] - b * x[0] * x[0] + c * x[0] - 6.0;
  return inner * inner + 10.0 * (1.0 - t) * std::cos(x[0]) + 10.0;
}

double SixHumpCamel(const std::vector<double>& x) {
  const double a = x[0] * x[0], b = x[1] * x[1];
  return (4.0 - 2.1 * a + a * a / 3.0) * a + x[0] * x[1] + (-4.0 + 4.0 * b) * b;
}

// ln of Goldstein-Price: its raw range spans six decades.
double LogGoldsteinPrice(const std::vector<double>& x) {
  const double x1 = x[0], x2 = x[1];
  const double s = x1 + x2 + 1.0, d = 2.0 * x1 - 3.0 * x2;
  const double first = 1.0 + s * s * (19.0 - 14.0 * x1 + 3.0 * x1 * x1 - 14.0 * x2 + 6.0 * x1 * x2 + 3.0 * x2 * x2);
  const double second = 30.0 + d * d * (18.0 - 32.0 * x1 + 12.0 * x1 * x1 + 48.0 * x2 - 36.0 * x1 * x2 + 27.0 * x2 * x2);
  return std::log(first * second);
}

double Hartmann3(const std::vector<double>& x) {
  static constexpr double kAlpha[4] = {1.0, 1.2, 3.0, 3.2};
  static constexpr double kA[4][3] = {{3.0, 10.0, 30.0}, {0.1, 10.0, 35.0}, {3.0, 10.0, 30.0}, {0.1, 10.0, 35.0}};
  static constexpr double kP[4][3] = {
      {0.3689, 0.1170, 0.2673}, {0.4699, 0.4387, 0.7470}, {0.1091, 0.8732, 0.5547}, {0.0381, 0.5743, 0.8828}};
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    double exponent = 0.0;
    for (int j = 0; j < 3; ++j) exponent += kA[i][j] * (x[j] - kP[i][j]) * (x[j] - kP[i][j]);
    sum += kAlpha[i] * std::exp(-exponent);
  }
  return -sum;
}

double StyblinskiTang(const std::vector<double>& x) {
  double sum = 0.0;
  for (double xi : x) sum += xi * xi * xi * xi - 16.0 * xi * xi + 5.0 * xi;
  return 0.5 * sum;
}

std::vector<TestFunction> TestFunctions() {
  return {
      {"branin", {{-5.0, 10.0}, {0.0, 15.0}}, Branin},
      {"six-hump-camel", {{-2.0, 2.0}, {-1.0, 1.0}}, SixHumpCamel},
      {"goldstein-price-log", {{-2.0, 2.0}, {-2.0, 2.0}}, LogGoldsteinPrice},
      {"hartmann-3", {{0.0, 1.0}, {0.0, 1.0}, {0.0, 1.0}}, Hartmann3},
      {"styblinski-tang-4", {{-5.0, 5.0}, {-5.0, 5.0}, {-5.0, 5.0}, {-5.0, 5.0}}, StyblinskiTang},
  };
}

// --- the grid of the study -------------------------------------------------------------------------

struct Axis {
  std::string name;  // duty, sweep_rad, offset_rad or frequency_hz
  double lower = 0.0;
  double upper = 1.0;
  int steps = 2;
  // As the server computes it (study/study.h): the last value is exactly `upper`.
  double Value(int index) const { return index == steps - 1 ? upper : lower + (upper - lower) * index / (steps - 1); }
};

// Arms are numbered as the server's grid numbers them: first parameter slowest.
struct Grid {
  std::vector<Axis> axes;
  int Arms() const {
    int arms = 1;
    for (const Axis& axis : axes) arms *= axis.steps;
    return arms;
  }
  std::vector<int> Indices(int arm) const {
    std::vector<int> indices(axes.size());
    for (int d = static_cast<int>(axes.size()) - 1; d >= 0; --d) {
      indices[d] = arm % axes[d].steps;
      arm /= axes[d].steps;
    }
    return indices;
  }
  std::vector<double> Unit(int arm) const {
    const std::vector<int> indices = Indices(arm);
    std::vector<double> unit(axes.size());
    for (std::size_t d = 0; d < axes.size(); ++d) unit[d] = static_cast<double>(indices[d]) / (axes[d].steps - 1);
    return unit;
  }
};

Result<Grid> ReadGrid(const std::string& path, std::string* study_name) {
  std::ifstream in(path);
  if (!in) return Status::InvalidArgument("cannot open study file " + path);
  try {
    const nlohmann::json study = nlohmann::json::parse(in);
    if (study_name->empty()) *study_name = study.at("name").get<std::string>();
    Grid grid;
    for (const nlohmann::json& entry : study.at("space")) {
      Axis axis{entry.at("name").get<std::string>(), entry.at("lower").get<double>(), entry.at("upper").get<double>(),
                entry.at("steps").get<int>()};
      if (axis.steps < 2 || !(axis.upper > axis.lower)) return Status::InvalidArgument(path + ": bad range for " + axis.name);
      grid.axes.push_back(axis);
    }
    return grid;
  } catch (const nlohmann::json::exception& error) {
    return Status::InvalidArgument(path + ": " + error.what());
  }
}

double GaitValue(const gaitopt::BuehlerGait& gait, const std::string& name) {
  if (name == "duty") return gait.duty;
  if (name == "sweep_rad") return gait.sweep_rad;
  if (name == "offset_rad") return gait.offset_rad;
  return gait.frequency_hz;
}

// The arm whose grid values the gait carries; an error when a value is not on its axis's grid.
Result<int> ArmOf(const Grid& grid, const gaitopt::BuehlerGait& gait) {
  int arm = 0;
  for (const Axis& axis : grid.axes) {
    const double value = GaitValue(gait, axis.name);
    const int index = static_cast<int>(std::lround((value - axis.lower) / (axis.upper - axis.lower) * (axis.steps - 1)));
    if (index < 0 || index >= axis.steps || std::abs(value - axis.Value(index)) > 1e-9 * (axis.upper - axis.lower))
      return Status::InvalidArgument(axis.name + " = " + gaitopt::FormatNumber(value) + " is not a grid value");
    arm = arm * axis.steps + index;
  }
  return arm;
}

// --- the function over the grid, with the prior's bias ---------------------------------------------

std::vector<double> ToDomain(const TestFunction& function, const std::vector<double>& unit) {
  std::vector<double> x(unit.size());
  for (std::size_t d = 0; d < unit.size(); ++d)
    x[d] = function.domain[d].first + unit[d] * (function.domain[d].second - function.domain[d].first);
  return x;
}

double Reflect(double u) { return u < 0.0 ? -u : (u > 1.0 ? 2.0 - u : u); }

// The interior arm (every u in [0.2, 0.8], or any arm if there is none) farthest from the arms within
// 5% of the range of the grid's minimum: where the biased prior puts its false optimum.
int DecoyArm(const Grid& grid, const std::vector<double>& values, double minimum, double range) {
  std::vector<std::vector<double>> near_optimal;
  for (int arm = 0; arm < grid.Arms(); ++arm)
    if (values[arm] <= minimum + 0.05 * range) near_optimal.push_back(grid.Unit(arm));
  int decoy = 0;
  double farthest = -1.0;
  for (bool interior_only : {true, false}) {
    for (int arm = 0; arm < grid.Arms(); ++arm) {
      const std::vector<double> unit = grid.Unit(arm);
      if (interior_only && std::any_of(unit.begin(), unit.end(), [](double u) { return u < 0.2 || u > 0.8; })) continue;
      double nearest = INFINITY;
      for (const std::vector<double>& optimum : near_optimal) {
        double squared = 0.0;
        for (std::size_t d = 0; d < unit.size(); ++d) squared += (unit[d] - optimum[d]) * (unit[d] - optimum[d]);
        nearest = std::min(nearest, squared);
      }
      if (nearest > farthest) {
        farthest = nearest;
        decoy = arm;
      }
    }
    if (farthest >= 0.0) break;
  }
  return decoy;
}

struct Landscape {
  std::vector<double> values;         // f at every arm
  std::vector<double> biased_values;  // f_bias at every arm (= values without a bias)
  double speed_offset = 0.0;          // c
  int decoy_arm = -1;                 // region bias only
};

Landscape MakeLandscape(const TestFunction& function, const Grid& grid, const std::string& bias, double noise_sd) {
  Landscape land;
  for (int arm = 0; arm < grid.Arms(); ++arm) land.values.push_back(function.value(ToDomain(function, grid.Unit(arm))));
  const auto [low, high] = std::minmax_element(land.values.begin(), land.values.end());
  const double minimum = *low, range = *high - *low;
  land.biased_values = land.values;
  if (bias == "region") land.decoy_arm = DecoyArm(grid, land.values, minimum, range);
  const std::vector<double> decoy = land.decoy_arm >= 0 ? grid.Unit(land.decoy_arm) : std::vector<double>{};
  const double depth = land.decoy_arm >= 0 ? land.values[land.decoy_arm] - minimum + 0.2 * range : 0.0;
  for (int arm = 0; arm < grid.Arms(); ++arm) {
    std::vector<double> unit = grid.Unit(arm);
    double& biased = land.biased_values[arm];
    if (bias == "shift") {
      for (double& u : unit) u = Reflect(u - 0.2);
      biased = function.value(ToDomain(function, unit));
    } else if (bias == "scale") {
      biased = 0.5 * land.values[arm] + 0.5 * range;
    } else if (bias == "region") {
      double squared = 0.0;
      for (std::size_t d = 0; d < unit.size(); ++d) squared += (unit[d] - decoy[d]) * (unit[d] - decoy[d]);
      biased = land.values[arm] - depth * std::exp(-squared / (2.0 * 0.15 * 0.15));
    }
  }
  land.speed_offset = *std::max_element(land.biased_values.begin(), land.biased_values.end()) + 10.0 * noise_sd + 1.0;
  return land;
}

// --- the noise --------------------------------------------------------------------------------------

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// N(0, 1) for the visit-th evaluation of an arm under a seed (Box-Muller on two hashed uniforms).
double StandardNormal(std::uint64_t seed, std::uint64_t arm, std::uint64_t visit) {
  const std::uint64_t first = SplitMix64(SplitMix64(SplitMix64(seed) ^ arm) ^ visit);
  const std::uint64_t second = SplitMix64(first);
  const double u1 = (static_cast<double>(first >> 11) + 0.5) * 0x1p-53;  // in (0, 1)
  const double u2 = static_cast<double>(second >> 11) * 0x1p-53;         // in [0, 1)
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// --- the Body ---------------------------------------------------------------------------------------

class FunctionBody : public gaitopt::agent::Body {
 public:
  FunctionBody(Grid grid, Landscape landscape, double noise_sd, std::uint64_t seed, bool biased)
      : grid_(std::move(grid)), landscape_(std::move(landscape)), noise_sd_(noise_sd), seed_(seed), biased_(biased) {}

  gaitopt::TrialOutcome RunTrial(const gaitopt::TrialRequest& request, const std::atomic<bool>&) override {
    gaitopt::TrialOutcome outcome;
    Result<int> arm = ArmOf(grid_, request.gait);
    if (!arm.ok()) {
      outcome.kind = gaitopt::OutcomeKind::kFailed;
      outcome.reason = "function agent: " + arm.message();
      return outcome;
    }
    const int visit = visits_[*arm]++;
    const double noise = noise_sd_ * StandardNormal(seed_, static_cast<std::uint64_t>(*arm), static_cast<std::uint64_t>(visit));
    const double observed = landscape_.biased_values[*arm] + noise;
    const double speed_mps = landscape_.speed_offset - observed;
    best_ = std::min(best_, landscape_.values[*arm]);
    ++trials_;
    spdlog::info("trial {} (#{}): arm {} visit {}: {} {:.6g}, noise {:+.4g}, speed {:.6g} m/s; best f so far {:.6g}",
                 request.trial_id, trials_, *arm, visit, biased_ ? "biased f" : "f", landscape_.biased_values[*arm], noise,
                 speed_mps, best_);
    outcome.kind = gaitopt::OutcomeKind::kCompleted;
    outcome.trace = StraightTrack(request, speed_mps);
    return outcome;
  }

 private:
  // A straight track along x at constant speed and constant height: the server's mean ground speed
  // (gait/cost.h) is then speed_mps whatever the settle time.
  static gaitopt::Trace StraightTrack(const gaitopt::TrialRequest& request, double speed_mps) {
    gaitopt::Trace trace;
    trace.sample_rate_hz = request.sample_rate_hz;
    const auto samples = static_cast<std::size_t>(std::llround(request.duration_s * request.sample_rate_hz));
    for (std::size_t i = 0; i < samples; ++i) {
      const double t_s = static_cast<double>(i) / request.sample_rate_hz;
      trace.t_s.push_back(t_s);
      trace.x_m.push_back(speed_mps * t_s);
      trace.y_m.push_back(0.0);
      trace.z_m.push_back(0.1);
    }
    return trace;
  }

  Grid grid_;
  Landscape landscape_;
  double noise_sd_;
  std::uint64_t seed_;
  bool biased_;
  std::map<int, int> visits_;
  int trials_ = 0;
  double best_ = INFINITY;
};

nlohmann::json GridDocument(const TestFunction& function, const Grid& grid, const Landscape& land,
                            const std::string& bias, double noise_sd) {
  nlohmann::json axes = nlohmann::json::array();
  for (const Axis& axis : grid.axes)
    axes.push_back({{"name", axis.name}, {"lower", axis.lower}, {"upper", axis.upper}, {"steps", axis.steps}});
  nlohmann::json domain = nlohmann::json::array();
  for (const auto& [lower, upper] : function.domain) domain.push_back({lower, upper});
  return {{"function", function.name}, {"domain", domain}, {"space", axes}, {"arms", grid.Arms()},
          {"order", "first parameter slowest"}, {"prior_bias", bias}, {"noise_sd", noise_sd},
          {"speed_offset", land.speed_offset}, {"decoy_arm", land.decoy_arm >= 0 ? nlohmann::json(land.decoy_arm) : nlohmann::json()},
          {"values", land.values}, {"biased_values", land.biased_values}};
}

struct Options {
  gaitopt::agent::AgentOptions agent;
  std::string study_file;
  std::string function;
  double noise_sd = 0.0;
  std::uint64_t seed = 1;
  std::string prior_bias = "none";
  std::optional<double> speed_offset;
  bool print_grid = false;
};

int Run(Options options, const gaitopt::program::ProgramOptions& program) {
  Result<Grid> grid = ReadGrid(options.study_file, &options.agent.study);
  if (!grid.ok()) {
    std::cerr << "bo_function_agent: " << grid.message() << "\n";
    return 1;
  }
  std::vector<TestFunction> functions = TestFunctions();
  const auto function = std::find_if(functions.begin(), functions.end(),
                                     [&](const TestFunction& f) { return f.name == options.function; });
  if (function->domain.size() != grid->axes.size()) {
    std::cerr << "bo_function_agent: " << function->name << " has " << function->domain.size()
              << " coordinates but the study searches " << grid->axes.size() << " parameters\n";
    return 2;
  }
  Landscape land = MakeLandscape(*function, *grid, options.prior_bias, options.noise_sd);
  if (options.speed_offset) land.speed_offset = *options.speed_offset;
  if (options.print_grid) {
    std::cout << GridDocument(*function, *grid, land, options.prior_bias, options.noise_sd).dump() << "\n";
    return 0;
  }
  gaitopt::agent::AgentOptions& agent = options.agent;
  if (agent.agent_id.empty()) agent.agent_id = gaitopt::agent::DefaultAgentId(agent.kind);
  if (agent.outbox_path.empty()) agent.outbox_path = agent.agent_id + ".outbox.db";
  agent.domain_id = program.domain_id;
  agent.dds_config = program.dds_config;
  spdlog::info("agent {} on study {}: {} over {} arms, prior bias {}, noise sd {:.6g} (seed {}), speed offset {:.6g}",
               agent.agent_id, agent.study, function->name, grid->Arms(), options.prior_bias, options.noise_sd,
               options.seed, land.speed_offset);
  FunctionBody body(*grid, std::move(land), options.noise_sd, options.seed, options.prior_bias != "none");
  Result<std::unique_ptr<gaitopt::agent::AgentRuntime>> runtime = gaitopt::agent::AgentRuntime::Create(agent, &body);
  if (!runtime.ok()) {
    std::cerr << "bo_function_agent: " << runtime.message() << "\n";
    return 1;
  }
  Result<gaitopt::agent::AgentSummary> summary = (*runtime)->Run(gaitopt::program::StopRequested());
  if (!summary.ok()) {
    std::cerr << "bo_function_agent: " << summary.message() << "\n";
    return 1;
  }
  spdlog::info("agent {} ran {} trial(s): {}", agent.agent_id, summary->trials_run, summary->Describe());
  return summary->results_rejected == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bo_function_agent: an agent that answers a study's trials from a known noisy test function "
               "(the bo_suite benchmark)"};
  gaitopt::program::ProgramOptions program;
  Options options;
  std::vector<std::string> names;
  for (const TestFunction& function : TestFunctions()) names.push_back(function.name);
  app.add_option("--study", options.agent.study, "study to work on (default: the study file's name)");
  app.add_option("--study-file", options.study_file, "the study's JSON file: its space gives the grid")
      ->required()->check(CLI::ExistingFile);
  app.add_option("--function", options.function, "test function")->required()->check(CLI::IsMember(names));
  app.add_option("--noise-sd", options.noise_sd, "sd of the Gaussian noise added to f (default 0)")
      ->check(CLI::Range(0.0, 1e12));
  app.add_option("--seed", options.seed, "noise seed (default 1)");
  app.add_option("--prior-bias", options.prior_bias, "bias transform of f, for filling a prior study (default none)")
      ->check(CLI::IsMember({"none", "shift", "scale", "region"}));
  app.add_option("--speed-offset", options.speed_offset,
                 "c in the speed v = c - f - noise, m/s (default: max of f over the grid + 10 noise sd + 1)");
  app.add_option("--agent-id", options.agent.agent_id, "agent id (default sim-<host>-<pid>)");
  app.add_option("--outbox", options.agent.outbox_path, "outbox SQLite file (default <agent-id>.outbox.db)");
  app.add_option("--max-trials", options.agent.max_trials, "stop after this many trials (0 = until the study is complete)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--print-grid", options.print_grid, "print the grid and f at every arm as JSON and exit (no DDS)");
  gaitopt::program::AddProgramOptions(app, &program);
  if (int status = gaitopt::program::ParseCommandLine(app, argc, argv); status >= 0) return status;
  gaitopt::program::SetupLogging("bo_function_agent", program.log_level);
  gaitopt::program::InstallStopSignals();
  return Run(options, program);
}
