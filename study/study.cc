// Study configs: the checks every config passes (read from a file or built in code), the normalised JSON
// the database stores, and the gait fields a study names. Reading a file is study_reader.cc.
#include "study/study.h"
#include "gait/json_text.h"
#include "study/detail/space_names.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <regex>
#include <set>
#include <sstream>


namespace gaitopt {
namespace {

using nlohmann::json;

constexpr double kTwoPi = 2.0 * std::numbers::pi;
// Residual, in the box scaled to the unit cube, below which a vertex counts as lying in the affine
// hull of the ones before it.
constexpr double kDegenerateSimplexResidual = 1e-9;
constexpr std::int64_t kMaxGridSize = 10'000'000;
// A ucl study keeps its posterior over every arm in memory: n observations cost 8·M·n bytes.
constexpr std::int64_t kMaxUclArms = 1'000'000;
constexpr std::int64_t kMaxUclArmsTimesBudget = 125'000'000;  // 1 GB of posterior at the budget

// Checks a config's values, keeping the first failure with the field's study-file path.
class Checker {
 public:
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  void Fail(const std::string& path, const std::string& message) {
    if (error_.empty()) error_ = path + ": " + message;
  }
  // value in [lower, upper], with open ends where the flags say so.
  void Range(const std::string& path, double value, double lower, double upper, bool lower_open = false,
             bool upper_open = false) {
    const bool below = lower_open ? value <= lower : value < lower;
    const bool above = upper_open ? value >= upper : value > upper;
    if (!std::isfinite(value) || below || above)
      Fail(path, std::string("must be in ") + (lower_open ? "(" : "[") + FormatNumber(lower) + ", " + FormatNumber(upper) +
                     (upper_open ? ")" : "]") + ", got " + FormatNumber(value));
  }
  void Range(const std::string& path, std::int64_t value, std::int64_t lower, std::int64_t upper) {
    if (value < lower || value > upper)
      Fail(path, "must be in [" + std::to_string(lower) + ", " + std::to_string(upper) + "], got " +
                     std::to_string(value));
  }
  void Range(const std::string& path, int value, std::int64_t lower, std::int64_t upper) {
    Range(path, static_cast<std::int64_t>(value), lower, upper);
  }
  void OneOf(const std::string& path, const std::string& value, const std::vector<std::string>& allowed) {
    if (std::find(allowed.begin(), allowed.end(), value) != allowed.end()) return;
    std::string list;
    for (const std::string& name : allowed) list += (list.empty() ? "" : ", ") + name;
    Fail(path, "must be one of " + list + "; got '" + value + "'");
  }

 private:
  std::string error_;
};

double* GaitFieldOf(BuehlerGait* gait, const std::string& name) {
  const GaitField* field = FindGaitField(name);
  return field == nullptr ? nullptr : &(gait->*(field->member));
}

// The algorithms this build has, as "algorithm.name" spells them.
const std::vector<std::string>& AlgorithmNames() {
  static const std::vector<std::string> names = {"random", "grid", "nelder-mead", "annealing", "ucl"};
  return names;
}

void CheckAlgorithm(Checker& c, const StudyConfig& config) {
  if (!std::regex_match(config.name, std::regex("[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")))
    c.Fail("name", "must be 1-64 letters, digits, '_', '.' or '-', starting with a letter or digit; got '" +
                       config.name + "'");
  c.OneOf("algorithm.name", config.algorithm, AlgorithmNames());
  c.Range("algorithm.repeats", config.repeats, 1, 1000);
  if (config.repeats != 1 && config.algorithm != "grid")
    c.Fail("algorithm.repeats", "is only meaningful for the grid algorithm");
}

void CheckSpace(Checker& c, const StudyConfig& config) {
  if (std::optional<detail::FieldError> error = detail::SpaceNamesError(config.space))
    return c.Fail(error->path, error->message);
  for (std::size_t i = 0; i < config.space.size() && !c.failed(); ++i) {
    const std::string path = "space[" + std::to_string(i) + "]";
    const ParameterRange& range = config.space[i];
    const GaitField* limits = FindGaitField(range.name);
    c.Range(path + ".lower", range.lower, limits->lower, limits->upper, limits->lower_open, limits->upper_open);
    c.Range(path + ".upper", range.upper, limits->lower, limits->upper, limits->lower_open, limits->upper_open);
    c.Range(path + ".steps", range.steps, 2, 1000);
    if (!c.failed() && !(range.upper > range.lower))
      c.Fail(path + ".upper", "must be greater than lower (" + FormatNumber(range.lower) + "), got " +
                                  FormatNumber(range.upper));
  }
}

void CheckGait(Checker& c, const StudyConfig& config) {
  const std::vector<std::string> searched = config.ParameterNames();
  for (const GaitField& field : GaitFields()) {
    if (std::find(searched.begin(), searched.end(), field.name) != searched.end()) continue;
    c.Range(std::string("gait.") + field.name, config.gait.*(field.member), field.lower, field.upper, field.lower_open,
            field.upper_open);
  }
  for (int leg = 0; leg < kLegCount && !c.failed(); ++leg) {
    const double phase = config.gait.leg_phase_rad[leg];
    if (!(phase >= 0.0 && phase < kTwoPi))
      c.Fail("gait.leg_phase_rad[" + std::to_string(leg) + "]", "must be in [0, 2*pi), got " + FormatNumber(phase));
  }
}

void CheckTrialAndCost(Checker& c, const StudyConfig& config) {
  const TrialSettings& trial = config.trial;
  c.Range("trial.duration_s", trial.duration_s, 0.0, kMaxTrialDurationS, true);
  c.Range("trial.sample_rate_hz", trial.sample_rate_hz, kMinSampleRateHz, kMaxSampleRateHz);
  c.Range("trial.settle_s", trial.settle_s, 0.0, trial.duration_s, false, true);
  c.Range("trial.lease_grace_s", trial.lease_grace_s, 0.5, 3600.0);
  c.Range("trial.max_late_feedback_fraction", trial.max_late_feedback_fraction, 0.0, 1.0);
  c.Range("cost.alpha", config.cost.alpha, 0.0, 1.0);
  c.Range("cost.harmonics", config.cost.harmonics, 1, 50);
  // The window must stay below the lowest driving frequency the study can propose (eq. 2: f < w).
  double lowest_frequency = config.gait.frequency_hz;
  for (const ParameterRange& range : config.space)
    if (range.name == "frequency_hz") lowest_frequency = range.lower;
  c.Range("cost.window_hz", config.cost.window_hz, 0.0, lowest_frequency, true, true);
  c.Range("cost.noise_sd", config.noise_sd, 0.0, 1e6);
  c.OneOf("cost.height_source", config.cost.height_source, {"mocap", "imu"});
  if (!c.failed() && config.cost.settle_s != trial.settle_s)
    c.Fail("cost.settle_s", "must equal trial.settle_s (" + FormatNumber(trial.settle_s) + "), got " +
                                FormatNumber(config.cost.settle_s));
}

void CheckBudget(Checker& c, const StudyConfig& config) {
  if (config.algorithm != "grid") return c.Range("budget", config.budget, 1, 100000);
  const std::int64_t grid = config.GridSize();
  const std::int64_t sweep = grid * config.repeats;
  if (sweep > kMaxGridSize)
    return c.Fail("space", "grid of " + std::to_string(grid) + " arms x " + std::to_string(config.repeats) +
                               " repeats is larger than " + std::to_string(kMaxGridSize));
  c.Range("budget", config.budget, 1, sweep);
}

// d+1 points in space order, inside the box, spanning it.
void CheckInitialSimplex(Checker& c, const StudyConfig& config) {
  const std::string path = "algorithm.initial_simplex";
  const std::vector<Point>& vertices = config.nelder_mead.initial_simplex;
  const std::size_t d = config.space.size();
  if (vertices.size() != d + 1)
    return c.Fail(path, "must be an array of d+1 = " + std::to_string(d + 1) + " points, each an array of " +
                            std::to_string(d) + " numbers in space order");
  for (std::size_t k = 0; k <= d; ++k) {
    const std::string vertex_path = path + "[" + std::to_string(k) + "]";
    if (vertices[k].size() != d)
      return c.Fail(vertex_path, "must be an array of " + std::to_string(d) + " numbers in space order");
    for (std::size_t i = 0; i < d; ++i) {
      const ParameterRange& range = config.space[i];
      const double value = vertices[k][i];
      if (!(std::isfinite(value) && value >= range.lower && value <= range.upper))
        return c.Fail(vertex_path + "[" + std::to_string(i) + "]",
                      "must be in [" + FormatNumber(range.lower) + ", " + FormatNumber(range.upper) + "] (space[" +
                          std::to_string(i) + "], " + range.name + "), got " + FormatNumber(value));
    }
  }
  std::vector<double> lower, upper;
  for (const ParameterRange& range : config.space) {
    lower.push_back(range.lower);
    upper.push_back(range.upper);
  }
  if (std::optional<std::size_t> dependent = FirstAffinelyDependentVertex(vertices, lower, upper))
    c.Fail(path + "[" + std::to_string(*dependent) + "]",
           "lies in the affine hull of the points before it; a degenerate simplex never leaves it, so choose "
           "d+1 points that span the box");
}

// nelder-mead's settings (scipy's names and defaults).
void CheckNelderMead(Checker& c, const StudyConfig& config) {
  const NelderMeadSettings& settings = config.nelder_mead;
  c.Range("algorithm.xatol", settings.xatol, 0.0, 1e6);
  c.Range("algorithm.fatol", settings.fatol, 0.0, 1e6);
  if (c.failed()) return;
  if (!settings.initial_simplex.empty()) return CheckInitialSimplex(c, config);
  if (!config.prior_study)
    c.Fail("algorithm.initial_simplex", "is required when the study has no prior: nelder-mead starts from these d+1 "
                                        "points or from the best d+1 gaits of the prior study");
}

// annealing's settings (the paper's Algorithm 1).
void CheckAnnealing(Checker& c, const StudyConfig& config) {
  const AnnealingSettings& settings = config.annealing;
  c.Range("algorithm.t0", settings.t0, 0.0, 1e6, true);
  c.Range("algorithm.t_min", settings.t_min, 0.0, settings.t0, true, true);
  c.Range("algorithm.cooling", settings.cooling, 0.0, 1.0, true, true);
  if (c.failed()) return;
  if (settings.initial.empty()) return;  // a config built in code: "prior" with a prior, else "random"
  c.OneOf("algorithm.initial", settings.initial, {"prior", "random"});
  if (!c.failed() && settings.initial == "prior" && !config.prior_study)
    c.Fail("algorithm.initial", "is 'prior' but the study has no prior; add \"prior\": {\"study\": ...} or use 'random'");
}

// ucl's settings; the space and budget bound the posterior's memory.
void CheckUcl(Checker& c, const StudyConfig& config) {
  const std::int64_t arms = config.GridSize();
  if (arms > kMaxUclArms)
    return c.Fail("space", "a ucl grid of " + std::to_string(arms) + " arms is larger than " +
                               std::to_string(kMaxUclArms) + "; use fewer steps");
  if (arms * config.budget > kMaxUclArmsTimesBudget)
    return c.Fail("budget", "arms x budget = " + std::to_string(arms * config.budget) + " is larger than " +
                                std::to_string(kMaxUclArmsTimesBudget) + " (the posterior would need over 1 GB)");
  const UclSettings& settings = config.ucl;
  c.OneOf("algorithm.policy", settings.policy, {"argmax", "softmax"});
  c.Range("algorithm.temperature", settings.temperature, 0.0, 1e3, true);
  c.Range("algorithm.exploration", settings.exploration, 0.0, 10.0);
  c.Range("algorithm.horizon", settings.horizon, 0, 1000000);
  c.OneOf("algorithm.failed_arms", settings.failed_arms, {"exclude", "retry"});
  c.Range("algorithm.refit_every", settings.refit_every, 0, 100000);
  c.Range("algorithm.fit_starts", settings.fit_starts, 5, 100);
  c.OneOf("algorithm.prior_model", settings.prior_model, {"affine", "plain"});
  c.OneOf("algorithm.prior_trust", settings.prior_trust, {"evidence", "full"});
  c.Range("algorithm.initial_design", settings.initial_design, 0, 1000);
}


void WriteUcl(const StudyConfig& config, json* algorithm) {
  if (config.algorithm != "ucl") return;
  (*algorithm)["policy"] = config.ucl.policy;
  if (config.ucl.policy == "softmax") (*algorithm)["temperature"] = config.ucl.temperature;
  (*algorithm)["exploration"] = config.ucl.exploration;
  (*algorithm)["horizon"] = config.ucl.horizon;
  (*algorithm)["failed_arms"] = config.ucl.failed_arms;
  (*algorithm)["refit_every"] = config.ucl.refit_every;
  (*algorithm)["fit_starts"] = config.ucl.fit_starts;
  (*algorithm)["prior_model"] = config.ucl.prior_model;
  (*algorithm)["prior_trust"] = config.ucl.prior_trust;
  (*algorithm)["initial_design"] = config.ucl.initial_design;
}

void WriteNelderMead(const StudyConfig& config, json* algorithm) {
  if (config.algorithm != "nelder-mead") return;
  (*algorithm)["xatol"] = config.nelder_mead.xatol;
  (*algorithm)["fatol"] = config.nelder_mead.fatol;
  if (!config.nelder_mead.initial_simplex.empty()) (*algorithm)["initial_simplex"] = config.nelder_mead.initial_simplex;
}

void WriteAnnealing(const StudyConfig& config, json* algorithm) {
  if (config.algorithm != "annealing") return;
  (*algorithm)["t0"] = config.annealing.t0;
  (*algorithm)["t_min"] = config.annealing.t_min;
  (*algorithm)["cooling"] = config.annealing.cooling;
  const std::string resolved = config.prior_study ? "prior" : "random";
  (*algorithm)["initial"] = config.annealing.initial.empty() ? resolved : config.annealing.initial;
}

}  // namespace

namespace detail {

std::optional<FieldError> SpaceNamesError(const std::vector<ParameterRange>& space) {
  if (space.empty() || space.size() > kSearchableParameters.size())
    return FieldError{"space", "must be an array of 1 to 4 parameters (duty, sweep_rad, offset_rad, frequency_hz)"};
  std::set<std::string> seen;
  for (std::size_t i = 0; i < space.size(); ++i) {
    const std::string path = "space[" + std::to_string(i) + "].name";
    if (FindGaitField(space[i].name) == nullptr)
      return FieldError{path, "must be one of duty, sweep_rad, offset_rad, frequency_hz; got '" + space[i].name + "'"};
    if (!seen.insert(space[i].name).second) return FieldError{path, "'" + space[i].name + "' appears twice"};
  }
  return std::nullopt;
}

}  // namespace detail

std::int64_t StudyConfig::GridSize() const {
  std::int64_t size = 1;
  for (const ParameterRange& range : space) {
    size *= range.steps;
    if (size > kMaxGridSize * 1000) return size;  // no overflow; caller rejects it
  }
  return size;
}

BuehlerGait StudyConfig::GaitAt(const std::vector<double>& point) const {
  BuehlerGait at = gait;
  for (std::size_t i = 0; i < space.size() && i < point.size(); ++i) *GaitFieldOf(&at, space[i].name) = point[i];
  return at;
}

std::vector<std::string> StudyConfig::ParameterNames() const {
  std::vector<std::string> names;
  for (const ParameterRange& range : space) names.push_back(range.name);
  return names;
}

const std::array<GaitField, 4>& GaitFields() {
  static const std::array<GaitField, 4> fields = {{
      {"duty", &BuehlerGait::duty, 0.0, 1.0, true, true},
      {"sweep_rad", &BuehlerGait::sweep_rad, 0.0, kTwoPi, false, true},
      {"offset_rad", &BuehlerGait::offset_rad, -kTwoPi, kTwoPi, false, false},
      {"frequency_hz", &BuehlerGait::frequency_hz, 0.0, 20.0, true, false},
  }};
  return fields;
}

const GaitField* FindGaitField(std::string_view name) {
  for (const GaitField& field : GaitFields())
    if (name == field.name) return &field;
  return nullptr;
}

bool SetGaitField(BuehlerGait* gait, std::string_view name, double value) {
  const GaitField* field = FindGaitField(name);
  if (field == nullptr) return false;
  gait->*(field->member) = value;
  return true;
}

std::optional<std::size_t> FirstAffinelyDependentVertex(const std::vector<Point>& vertices,
                                                         const std::vector<double>& lower,
                                                         const std::vector<double>& upper) {
  // Gram–Schmidt (twice, for stability) on the edges from the first vertex, each scaled to the unit box.
  std::vector<std::vector<double>> basis;
  for (std::size_t k = 1; k < vertices.size(); ++k) {
    std::vector<double> edge(lower.size());
    for (std::size_t i = 0; i < edge.size(); ++i) edge[i] = (vertices[k][i] - vertices[0][i]) / (upper[i] - lower[i]);
    for (int pass = 0; pass < 2; ++pass) {
      for (const std::vector<double>& direction : basis) {
        double dot = 0.0;
        for (std::size_t i = 0; i < edge.size(); ++i) dot += edge[i] * direction[i];
        for (std::size_t i = 0; i < edge.size(); ++i) edge[i] -= dot * direction[i];
      }
    }
    double norm = 0.0;
    for (double value : edge) norm += value * value;
    norm = std::sqrt(norm);
    if (!(norm > kDegenerateSimplexResidual)) return k;
    for (double& value : edge) value /= norm;
    basis.push_back(std::move(edge));
  }
  return std::nullopt;
}

bool StudyConfig::Valid(std::string* why) const {
  Checker c;
  CheckAlgorithm(c, *this);
  if (!c.failed()) CheckSpace(c, *this);
  if (!c.failed()) CheckGait(c, *this);
  if (!c.failed()) CheckTrialAndCost(c, *this);
  if (!c.failed()) CheckBudget(c, *this);
  if (!c.failed() && algorithm == "nelder-mead") CheckNelderMead(c, *this);
  if (!c.failed() && algorithm == "annealing") CheckAnnealing(c, *this);
  if (!c.failed() && algorithm == "ucl") CheckUcl(c, *this);
  if (!c.failed() && trial.duration_s - trial.settle_s < 1.0)
    c.Fail("trial.settle_s", "must leave at least 1 s of the trial to score, got " + FormatNumber(trial.settle_s) +
                                 " of " + FormatNumber(trial.duration_s) + " s");
  if (c.failed() && why != nullptr) *why = c.error();
  return !c.failed();
}

Result<StudyConfig> ParseStudy(const std::string& json_text) {
  Result<StudyConfig> config = ReadStudy(json_text);
  if (!config.ok()) return config;
  if (std::string why; !config->Valid(&why)) return Status::InvalidArgument("study file: " + why);
  return config;
}

std::string StudyToJson(const StudyConfig& config) {
  json root;
  root["name"] = config.name;
  root["algorithm"] = {{"name", config.algorithm}, {"seed", config.seed}};
  if (config.algorithm == "grid") root["algorithm"]["repeats"] = config.repeats;
  WriteNelderMead(config, &root["algorithm"]);
  WriteAnnealing(config, &root["algorithm"]);
  WriteUcl(config, &root["algorithm"]);
  root["budget"] = config.budget;
  root["space"] = json::array();
  for (const ParameterRange& range : config.space)
    root["space"].push_back({{"name", range.name}, {"lower", range.lower}, {"upper", range.upper}, {"steps", range.steps}});
  json gait = {{"leg_phase_rad", config.gait.leg_phase_rad}};
  const std::vector<std::string> searched = config.ParameterNames();
  BuehlerGait fixed = config.gait;
  for (const char* name : kSearchableParameters)
    if (std::find(searched.begin(), searched.end(), name) == searched.end()) gait[name] = *GaitFieldOf(&fixed, name);
  root["gait"] = gait;
  root["trial"] = {{"duration_s", config.trial.duration_s},
                   {"sample_rate_hz", config.trial.sample_rate_hz},
                   {"settle_s", config.trial.settle_s},
                   {"lease_grace_s", config.trial.lease_grace_s},
                   {"max_late_feedback_fraction", config.trial.max_late_feedback_fraction}};
  root["cost"] = {{"alpha", config.cost.alpha}, {"harmonics", config.cost.harmonics}, {"window_hz", config.cost.window_hz},
                  {"taper", TaperName(config.cost.taper)}, {"height_source", config.cost.height_source}};
  if (config.noise_sd > 0.0) root["cost"]["noise_sd"] = config.noise_sd;
  if (config.prior_study) root["prior"] = {{"study", *config.prior_study}};
  return root.dump();
}

}  // namespace gaitopt
