// Reading a study file: JSON types, required and unknown keys, and the defaults that depend on other
// fields. Nothing here checks a value's range; StudyConfig::Valid does that for read and built configs
// alike, so ParseStudy is ReadStudy followed by Valid.
#include "study/study.h"
#include "gait/json_text.h"
#include "study/detail/space_names.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <limits>
#include <set>

namespace gaitopt {
namespace {

using nlohmann::json;

// Reads JSON objects field by field, collecting the first error with its JSON path.
class Reader {
 public:
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  void Fail(const std::string& path, const std::string& message) {
    if (error_.empty()) error_ = path + ": " + message;
  }

  bool RequireObject(const json& value, const std::string& path) {
    if (!value.is_object()) Fail(path, "must be an object");
    return !failed();
  }
  void RejectUnknown(const json& object, const std::string& path, const std::set<std::string>& known) {
    for (auto it = object.begin(); it != object.end(); ++it)
      if (!known.count(it.key())) Fail(path.empty() ? it.key() : path + "." + it.key(), "unknown key");
  }
  // The number at key; `fallback` when absent and optional.
  double Number(const json& object, const std::string& key, const std::string& path, std::optional<double> fallback) {
    const std::string where = Where(path, key);
    if (!object.contains(key)) {
      if (!fallback) Fail(where, "is required");
      return fallback.value_or(0.0);
    }
    if (!object.at(key).is_number()) {
      Fail(where, "must be a number");
      return 0.0;
    }
    return object.at(key).get<double>();
  }
  // The integer at key; `fallback` when absent and optional. Refuses what an int cannot hold.
  int Integer(const json& object, const std::string& key, const std::string& path, std::optional<int> fallback) {
    const std::string where = Where(path, key);
    if (!object.contains(key)) {
      if (!fallback) Fail(where, "is required");
      return fallback.value_or(0);
    }
    const json& value = object.at(key);
    if (!value.is_number_integer()) {
      Fail(where, "must be an integer");
      return 0;
    }
    constexpr std::int64_t kLowest = std::numeric_limits<int>::min(), kHighest = std::numeric_limits<int>::max();
    if (value.is_number_unsigned() && value.get<std::uint64_t>() > static_cast<std::uint64_t>(kHighest)) {
      Fail(where, "must be a 32-bit integer, got " + value.dump());
      return 0;
    }
    const std::int64_t number = value.get<std::int64_t>();
    if (number < kLowest || number > kHighest) {
      Fail(where, "must be a 32-bit integer, got " + std::to_string(number));
      return 0;
    }
    return static_cast<int>(number);
  }
  std::string String(const json& object, const std::string& key, const std::string& path,
                     std::optional<std::string> fallback) {
    const std::string where = Where(path, key);
    if (!object.contains(key)) {
      if (!fallback) Fail(where, "is required");
      return fallback.value_or("");
    }
    if (!object.at(key).is_string()) {
      Fail(where, "must be a string");
      return "";
    }
    return object.at(key).get<std::string>();
  }

 private:
  static std::string Where(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  std::string error_;
};

// The keys each algorithm adds under "algorithm".
const std::set<std::string>& NelderMeadKeys() {
  static const std::set<std::string> keys = {"initial_simplex", "xatol", "fatol"};
  return keys;
}
const std::set<std::string>& AnnealingKeys() {
  static const std::set<std::string> keys = {"t0", "t_min", "cooling", "initial"};
  return keys;
}
const std::set<std::string>& UclKeys() {
  static const std::set<std::string> keys = {"policy",     "temperature", "exploration", "horizon", "failed_arms", "refit_every",
                                             "fit_starts", "prior_model", "prior_trust", "initial_design"};
  return keys;
}

void ReadAlgorithm(Reader& r, const json& root, StudyConfig* config) {
  if (!root.contains("algorithm")) return r.Fail("algorithm", "is required");
  const json& algorithm = root.at("algorithm");
  if (!r.RequireObject(algorithm, "algorithm")) return;
  std::set<std::string> known = {"name", "seed", "repeats"};
  known.insert(NelderMeadKeys().begin(), NelderMeadKeys().end());
  known.insert(AnnealingKeys().begin(), AnnealingKeys().end());
  known.insert(UclKeys().begin(), UclKeys().end());
  r.RejectUnknown(algorithm, "algorithm", known);
  config->algorithm = r.String(algorithm, "name", "algorithm", std::nullopt);
  if (algorithm.contains("seed") &&
      (!algorithm.at("seed").is_number_unsigned() && !(algorithm.at("seed").is_number_integer() &&
                                                        algorithm.at("seed").get<std::int64_t>() >= 0)))
    r.Fail("algorithm.seed", "must be a non-negative integer");
  else if (algorithm.contains("seed"))
    config->seed = algorithm.at("seed").get<std::uint64_t>();
  config->repeats = r.Integer(algorithm, "repeats", "algorithm", 1);
}

void ReadSpace(Reader& r, const json& root, StudyConfig* config) {
  if (!root.contains("space")) return r.Fail("space", "is required");
  const json& space = root.at("space");
  if (!space.is_array()) return r.Fail("space", "must be an array of 1 to 4 parameters (duty, sweep_rad, offset_rad, frequency_hz)");
  for (std::size_t i = 0; i < space.size() && !r.failed(); ++i) {
    const std::string path = "space[" + std::to_string(i) + "]";
    if (!r.RequireObject(space[i], path)) return;
    r.RejectUnknown(space[i], path, {"name", "lower", "upper", "steps"});
    ParameterRange range;
    range.name = r.String(space[i], "name", path, std::nullopt);
    range.lower = r.Number(space[i], "lower", path, std::nullopt);
    range.upper = r.Number(space[i], "upper", path, std::nullopt);
    range.steps = r.Integer(space[i], "steps", path, std::nullopt);
    config->space.push_back(range);
  }
  // The names decide which gait fields the file must give, so they are checked before the gait is read.
  if (std::optional<detail::FieldError> error = detail::SpaceNamesError(config->space))
    r.Fail(error->path, error->message);
}

void ReadGait(Reader& r, const json& root, StudyConfig* config) {
  const json gait = root.value("gait", json::object());
  if (!r.RequireObject(gait, "gait")) return;
  r.RejectUnknown(gait, "gait", {"frequency_hz", "duty", "sweep_rad", "offset_rad", "leg_phase_rad"});
  const std::vector<std::string> searched = config->ParameterNames();
  const BuehlerGait defaults;
  for (const GaitField& field : GaitFields()) {
    double& value = config->gait.*(field.member);
    const auto range = std::find_if(config->space.begin(), config->space.end(),
                                    [&](const ParameterRange& p) { return p.name == field.name; });
    if (range != config->space.end()) {
      if (gait.contains(field.name)) r.Fail(std::string("gait.") + field.name, "is searched in space; remove it from gait");
      value = range->lower;  // a placeholder; each point overwrites it
      continue;
    }
    std::optional<double> fallback;
    if (std::string_view(field.name) == "frequency_hz") fallback = defaults.frequency_hz;
    value = r.Number(gait, field.name, "gait", fallback);
  }
  if (gait.contains("leg_phase_rad")) {
    const json& phases = gait.at("leg_phase_rad");
    if (!phases.is_array() || phases.size() != kLegCount)
      return r.Fail("gait.leg_phase_rad", "must be an array of 4 phases (front-left, front-right, rear-left, rear-right)");
    for (int leg = 0; leg < kLegCount; ++leg) {
      if (!phases[leg].is_number()) return r.Fail("gait.leg_phase_rad[" + std::to_string(leg) + "]", "must be a number");
      config->gait.leg_phase_rad[leg] = phases[leg].get<double>();
    }
  }
}

void ReadTrialAndCost(Reader& r, const json& root, StudyConfig* config) {
  const json trial = root.value("trial", json::object());
  if (!r.RequireObject(trial, "trial")) return;
  r.RejectUnknown(trial, "trial", {"duration_s", "sample_rate_hz", "settle_s", "lease_grace_s",
                                   "max_late_feedback_fraction"});
  const TrialSettings defaults;
  config->trial.duration_s = r.Number(trial, "duration_s", "trial", defaults.duration_s);
  config->trial.sample_rate_hz = r.Number(trial, "sample_rate_hz", "trial", defaults.sample_rate_hz);
  config->trial.settle_s = r.Number(trial, "settle_s", "trial", defaults.settle_s);
  config->trial.lease_grace_s = r.Number(trial, "lease_grace_s", "trial", defaults.lease_grace_s);
  config->trial.max_late_feedback_fraction =
      r.Number(trial, "max_late_feedback_fraction", "trial", defaults.max_late_feedback_fraction);

  const json cost = root.value("cost", json::object());
  if (!r.RequireObject(cost, "cost")) return;
  r.RejectUnknown(cost, "cost", {"alpha", "harmonics", "window_hz", "taper", "height_source", "noise_sd"});
  const CostSettings cost_defaults;
  config->cost.alpha = r.Number(cost, "alpha", "cost", cost_defaults.alpha);
  config->cost.harmonics = r.Integer(cost, "harmonics", "cost", cost_defaults.harmonics);
  config->cost.settle_s = config->trial.settle_s;
  config->cost.window_hz = r.Number(cost, "window_hz", "cost", cost_defaults.window_hz);
  config->cost.height_source = r.String(cost, "height_source", "cost", cost_defaults.height_source);
  const std::string taper = r.String(cost, "taper", "cost", std::string(TaperName(cost_defaults.taper)));
  if (std::optional<Taper> known = TaperFromName(taper)) {
    config->cost.taper = *known;
  } else if (cost.contains("taper") && cost.at("taper").is_string()) {
    r.Fail("cost.taper", "must be one of none, hann; got '" + taper + "'");
  }
  config->noise_sd = r.Number(cost, "noise_sd", "cost", 0.0);
}

void ReadBudgetAndPrior(Reader& r, const json& root, StudyConfig* config) {
  std::optional<int> budget;  // a grid runs its whole sweep unless told otherwise
  if (config->algorithm == "grid")
    budget = static_cast<int>(std::min<std::int64_t>(config->GridSize() * std::max(config->repeats, 1),
                                                     std::numeric_limits<int>::max()));
  config->budget = r.Integer(root, "budget", "", budget);
  if (root.contains("prior")) {
    const json& prior = root.at("prior");
    if (!r.RequireObject(prior, "prior")) return;
    r.RejectUnknown(prior, "prior", {"study"});
    config->prior_study = r.String(prior, "study", "prior", std::nullopt);
  }
}

// Refuses the settings of `owner` in a study whose algorithm is another one.
void RefuseSettingsOf(Reader& r, const json& algorithm, const std::set<std::string>& keys, const std::string& owner) {
  for (const std::string& key : keys)
    if (algorithm.contains(key)) r.Fail("algorithm." + key, "is only meaningful for the " + owner + " algorithm");
}

// algorithm.initial_simplex: d+1 points, each of d numbers in space order.
void ReadInitialSimplex(Reader& r, const json& simplex, StudyConfig* config) {
  const std::string path = "algorithm.initial_simplex";
  const std::size_t d = config->space.size();
  if (!simplex.is_array() || simplex.size() != d + 1)
    return r.Fail(path, "must be an array of d+1 = " + std::to_string(d + 1) + " points, each an array of " +
                            std::to_string(d) + " numbers in space order");
  std::vector<Point> vertices;
  for (std::size_t k = 0; k <= d; ++k) {
    const std::string vertex_path = path + "[" + std::to_string(k) + "]";
    if (!simplex[k].is_array() || simplex[k].size() != d)
      return r.Fail(vertex_path, "must be an array of " + std::to_string(d) + " numbers in space order");
    Point vertex;
    for (std::size_t i = 0; i < d; ++i) {
      if (!simplex[k][i].is_number()) return r.Fail(vertex_path + "[" + std::to_string(i) + "]", "must be a number");
      vertex.push_back(simplex[k][i].get<double>());
    }
    vertices.push_back(std::move(vertex));
  }
  config->nelder_mead.initial_simplex = std::move(vertices);
}

void ReadNelderMead(Reader& r, const json& algorithm, StudyConfig* config) {
  if (config->algorithm != "nelder-mead") return RefuseSettingsOf(r, algorithm, NelderMeadKeys(), "nelder-mead");
  const NelderMeadSettings defaults;
  config->nelder_mead.xatol = r.Number(algorithm, "xatol", "algorithm", defaults.xatol);
  config->nelder_mead.fatol = r.Number(algorithm, "fatol", "algorithm", defaults.fatol);
  if (!r.failed() && algorithm.contains("initial_simplex"))
    ReadInitialSimplex(r, algorithm.at("initial_simplex"), config);
}

void ReadAnnealing(Reader& r, const json& algorithm, StudyConfig* config) {
  if (config->algorithm != "annealing") return RefuseSettingsOf(r, algorithm, AnnealingKeys(), "annealing");
  const AnnealingSettings defaults;
  AnnealingSettings& settings = config->annealing;
  settings.t0 = r.Number(algorithm, "t0", "algorithm", defaults.t0);
  settings.t_min = r.Number(algorithm, "t_min", "algorithm", defaults.t_min);
  settings.cooling = r.Number(algorithm, "cooling", "algorithm", defaults.cooling);
  settings.initial = r.String(algorithm, "initial", "algorithm", config->prior_study ? "prior" : "random");
}

void ReadUcl(Reader& r, const json& algorithm, StudyConfig* config) {
  if (config->algorithm != "ucl") return RefuseSettingsOf(r, algorithm, UclKeys(), "ucl");
  const UclSettings defaults;
  UclSettings& settings = config->ucl;
  settings.policy = r.String(algorithm, "policy", "algorithm", defaults.policy);
  if (settings.policy != "softmax" && algorithm.contains("temperature"))
    return r.Fail("algorithm.temperature", "is only meaningful with policy softmax");
  settings.temperature = r.Number(algorithm, "temperature", "algorithm", defaults.temperature);
  settings.exploration = r.Number(algorithm, "exploration", "algorithm", defaults.exploration);
  settings.refit_every = r.Integer(algorithm, "refit_every", "algorithm", defaults.refit_every);
  settings.fit_starts = r.Integer(algorithm, "fit_starts", "algorithm", defaults.fit_starts);
  settings.prior_model = r.String(algorithm, "prior_model", "algorithm", defaults.prior_model);
  settings.prior_trust = r.String(algorithm, "prior_trust", "algorithm", defaults.prior_trust);
  settings.failed_arms = r.String(algorithm, "failed_arms", "algorithm", defaults.failed_arms);
  settings.horizon = r.Integer(algorithm, "horizon", "algorithm", config->prior_study ? config->budget : 0);
  // Without a prior, 2 d space-filling arms (no more than the grid has) before the first model.
  const std::int64_t design = config->prior_study ? 0 : std::min<std::int64_t>(2 * config->space.size(), config->GridSize());
  settings.initial_design = r.Integer(algorithm, "initial_design", "algorithm", static_cast<int>(design));
}

}  // namespace

Result<StudyConfig> ReadStudy(const std::string& json_text) {
  Result<json> parsed = ParseJsonText(json_text);
  if (!parsed.ok()) return parsed.status().Prefixed("study file: ");
  const json root = std::move(parsed).value();
  Reader r;
  if (!r.RequireObject(root, "study file")) return Status::InvalidArgument(r.error());
  r.RejectUnknown(root, "", {"name", "algorithm", "budget", "space", "gait", "trial", "cost", "prior"});
  StudyConfig config;
  config.name = r.String(root, "name", "", std::nullopt);
  if (!r.failed()) ReadAlgorithm(r, root, &config);
  if (!r.failed()) ReadSpace(r, root, &config);
  if (!r.failed()) ReadGait(r, root, &config);
  if (!r.failed()) ReadTrialAndCost(r, root, &config);
  if (!r.failed()) ReadBudgetAndPrior(r, root, &config);
  if (!r.failed()) ReadNelderMead(r, root.at("algorithm"), &config);
  if (!r.failed()) ReadAnnealing(r, root.at("algorithm"), &config);
  if (!r.failed()) ReadUcl(r, root.at("algorithm"), &config);
  if (r.failed()) return Status::InvalidArgument("study file: " + r.error());
  return config;
}

}  // namespace gaitopt
