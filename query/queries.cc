#include "query/queries.h"

#include "query/posterior_snapshot.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "study/study.h"
#include "study/arm_grid.h"

namespace gaitopt::query {
namespace {

using nlohmann::json;
using storage::TrialRow;
using storage::TrialState;

json Optional(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }
json Optional(const std::optional<std::int64_t>& value) { return value ? json(*value) : json(nullptr); }

std::vector<std::string> ParameterNames(const storage::StudyRow& study) {
  std::vector<std::string> names;
  const json config = json::parse(study.config_json, nullptr, false);
  if (config.is_discarded() || !config.contains("space")) return names;
  for (const json& range : config.at("space")) names.push_back(range.value("name", ""));
  return names;
}

json TrialJson(const TrialRow& trial, const std::vector<std::string>& names) {
  json parameters = json::object();
  for (std::size_t i = 0; i < trial.parameters.size(); ++i) {
    std::string key = i < names.size() ? names[i] : std::string("p");
    if (i >= names.size()) key.append(std::to_string(i));  // a config without names: p0, p1, ...
    parameters[key] = trial.parameters[i];
  }
  json row = {{"id", trial.id},
              {"seq", trial.seq},
              {"state", storage::TrialStateName(trial.state)},
              {"agent_id", trial.agent_id},
              {"parameters", parameters},
              {"issued_unix_ms", trial.issued_unix_ms},
              {"deadline_unix_ms", trial.deadline_unix_ms},
              {"finished_unix_ms", Optional(trial.finished_unix_ms)},
              {"retry_of", Optional(trial.retry_of)},
              {"reason", trial.reason}};
  const storage::TrialMetrics none;
  const bool has = trial.metrics.has_value();
  const storage::TrialMetrics& m = has ? *trial.metrics : none;
  // A metric not measured (a result entered by hand has no harmonic score or distance) is NaN: null.
  const auto measured = [has](double value) { return has && std::isfinite(value) ? json(value) : json(nullptr); };
  row["cost"] = measured(m.cost);
  row["speed_mps"] = measured(m.speed_mps);
  row["harmonic_score"] = measured(m.harmonic_score);
  row["reward"] = measured(m.reward);
  row["distance_m"] = measured(m.distance_m);
  row["source"] = storage::TrialSourceName(trial.source);
  row["energy_j"] = Optional(m.energy_j);
  row["specific_resistance"] = Optional(m.specific_resistance);
  row["timing_jitter_s"] = has ? json(m.timing_jitter_s) : json(nullptr);
  row["energy_source"] = has && !m.energy_source.empty() ? json(m.energy_source) : json(nullptr);
  row["late_feedback_fraction"] = Optional(m.late_feedback_fraction);
  row["height_source"] = has ? json(m.height_source) : json(nullptr);
  row["speed_source"] = has ? json(m.speed_source) : json(nullptr);
  row["operator_distance_m"] = Optional(m.operator_distance_m);
  return row;
}

struct Progress {
  int completed = 0, issued = 0, failed = 0, abandoned = 0;
  const TrialRow* best = nullptr;
};

Progress Summarise(const std::vector<TrialRow>& trials) {
  Progress progress;
  for (const TrialRow& trial : trials) {
    switch (trial.state) {
      case TrialState::kCompleted:
        ++progress.completed;
        if (progress.best == nullptr || trial.metrics->cost < progress.best->metrics->cost) progress.best = &trial;
        break;
      case TrialState::kIssued: ++progress.issued; break;
      case TrialState::kFailed: ++progress.failed; break;
      case TrialState::kAbandoned: ++progress.abandoned; break;
    }
  }
  return progress;
}

Result<storage::StudyRow> RequireStudy(storage::ServerStore* store, const std::string& name) {
  Result<std::optional<storage::StudyRow>> study = store->FindStudy(name);
  if (!study.ok()) return study.status();
  if (!study->has_value()) return store->NoStudyNamed(name);
  return **study;
}

// A ucl study's config and newest snapshot, parsed.
struct Posterior {
  StudyConfig config;
  storage::PosteriorRow row;
  json snapshot;
  json hyperparameters;
};

Result<std::optional<Posterior>> LoadPosterior(storage::ServerStore* store, const storage::StudyRow& study) {
  Result<StudyConfig> config = ParseStudy(study.config_json);
  if (!config.ok()) return Status::Corruption("study '" + study.name + "': stored config: " + config.message());
  if (config->algorithm != "ucl") return std::optional<Posterior>();
  Result<std::optional<storage::PosteriorRow>> row = store->LatestPosterior(study.id);
  if (!row.ok()) return row.status();
  if (!row->has_value()) return std::optional<Posterior>();
  Result<json> snapshot = DecodeSnapshot((*row)->snapshot);
  if (!snapshot.ok()) return snapshot.status().Prefixed("study '" + study.name + "': ");
  Posterior posterior{*config, **row, std::move(snapshot).value(),
                      json::parse((*row)->hyperparameters_json, nullptr, false)};
  const int arms = static_cast<int>(config->GridSize());
  for (const char* key : {"mean_reward", "sd_reward", "ucl_reward"})
    if (posterior.snapshot.is_discarded() || !posterior.snapshot.contains(key) ||
        !posterior.snapshot.at(key).is_array() || static_cast<int>(posterior.snapshot.at(key).size()) != arms)
      return Status::Corruption("study '" + study.name + "': the stored posterior snapshot is not readable");
  return std::optional<Posterior>(std::move(posterior));
}

json ArmJson(const Posterior& posterior, const ArmGrid& grid, int arm, const std::map<int, int>& counts) {
  json parameters = json::object();
  const Point point = grid.PointOf(arm);
  for (std::size_t d = 0; d < point.size(); ++d) parameters[posterior.config.space[d].name] = point[d];
  const double mean = posterior.snapshot.at("mean_reward").at(arm).get<double>();
  auto count = counts.find(arm);
  json entry = {{"arm", arm},
                {"parameters", parameters},
                {"mean_reward", mean},
                {"sd_reward", posterior.snapshot.at("sd_reward").at(arm)},
                {"ucl_reward", posterior.snapshot.at("ucl_reward").at(arm)},
                {"mean_cost", -mean},
                {"observations", count == counts.end() ? 0 : count->second}};
  // Snapshots before format 2 have no prior mean per arm.
  const json& prior_mean = posterior.snapshot.value("prior_mean_reward", json::array());
  if (prior_mean.is_array() && static_cast<int>(prior_mean.size()) > arm) entry["prior_mean_reward"] = prior_mean.at(arm);
  return entry;
}

std::map<int, int> ObservationCounts(const Posterior& posterior) {
  std::map<int, int> counts;
  for (const json& entry : posterior.snapshot.value("observations", json::array()))
    counts[entry.at(0).get<int>()] = entry.at(1).get<int>();
  return counts;
}

// The arm with the highest posterior mean reward (ties: lowest index).
int BestMeanArm(const Posterior& posterior) {
  const json& mean = posterior.snapshot.at("mean_reward");
  int best = 0;
  for (int arm = 1; arm < static_cast<int>(mean.size()); ++arm)
    if (mean.at(arm).get<double>() > mean.at(best).get<double>()) best = arm;
  return best;
}

// The arm a ucl study recommends (UclOptimizer::Recommendation): of the arms with observations, the one with
// the highest posterior mean reward (ties: lowest index); the overall best before any observation.
int RecommendedArm(const Posterior& posterior) {
  const std::map<int, int> counts = ObservationCounts(posterior);
  if (counts.empty()) return BestMeanArm(posterior);
  const json& mean = posterior.snapshot.at("mean_reward");
  int best = counts.begin()->first;
  for (const auto& [arm, count] : counts)
    if (count > 0 && mean.at(arm).get<double>() > mean.at(best).get<double>()) best = arm;
  return best;
}

}  // namespace

Result<json> PosteriorJson(storage::ServerStore* store, const std::string& name, int top) {
  Result<storage::StudyRow> study = RequireStudy(store, name);
  if (!study.ok()) return study.status();
  Result<std::optional<Posterior>> loaded = LoadPosterior(store, *study);
  if (!loaded.ok()) return loaded.status();
  if (!loaded->has_value()) {
    if (study->algorithm != "ucl")
      return Status::FailedPrecondition("study '" + name + "' uses algorithm '" + study->algorithm +
                           "'; only ucl studies keep a posterior");
    return Status::NotFound("study '" + name + "' has no posterior snapshot yet");
  }
  const Posterior& posterior = **loaded;
  const ArmGrid grid(posterior.config.space);
  const json& ucl = posterior.snapshot.at("ucl_reward");
  std::vector<int> order(static_cast<std::size_t>(grid.arms()));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return ucl.at(a).get<double>() > ucl.at(b).get<double>(); });
  if (top >= 0 && static_cast<std::size_t>(top) < order.size()) order.resize(static_cast<std::size_t>(top));
  const std::map<int, int> counts = ObservationCounts(posterior);
  json arms = json::array();
  for (int arm : order) arms.push_back(ArmJson(posterior, grid, arm, counts));
  return json{{"study", study->name},
              {"parameters", ParameterNames(*study)},
              {"trial_count", posterior.row.trial_count},
              {"created_unix_ms", posterior.row.created_unix_ms},
              {"next_t", posterior.snapshot.value("next_t", 1)},
              {"quantile", posterior.snapshot.value("quantile", 0.0)},
              {"exploration", posterior.snapshot.value("exploration", 1.0)},  // 1 and 0 before the settings existed
              {"horizon", posterior.snapshot.value("horizon", 0)},
              {"arms_total", grid.arms()},
              {"pending", posterior.snapshot.value("pending", json::array())},
              {"hyperparameters", posterior.hyperparameters},
              {"steps", posterior.snapshot.value("steps", json::array())},
              {"order", "ucl_reward descending"},
              {"arms", arms},
              {"best_mean", ArmJson(posterior, grid, BestMeanArm(posterior), counts)}};
}

Result<json> StudyListJson(storage::ServerStore* store, bool include_archived) {
  Result<std::vector<storage::StudyRow>> studies = store->ListStudies();
  if (!studies.ok()) return studies.status();
  json list = json::array();
  for (const storage::StudyRow& study : *studies) {
    if (study.archived && !include_archived) continue;
    Result<std::vector<TrialRow>> trials = store->TrialsOfStudy(study.id);
    if (!trials.ok()) return trials.status();
    const Progress progress = Summarise(*trials);
    list.push_back({{"name", study.name},
                    {"algorithm", study.algorithm},
                    {"state", storage::StudyStateName(study.state)},
                    {"budget", study.budget},
                    {"completed", progress.completed},
                    {"issued", progress.issued},
                    {"failed", progress.failed},
                    {"abandoned", progress.abandoned},
                    {"best_cost", progress.best ? json(progress.best->metrics->cost) : json(nullptr)},
                    {"stopped", study.stopped},
                    {"archived", study.archived}});
  }
  return json{{"studies", list}};
}

Result<json> StudyShowJson(storage::ServerStore* store, const std::string& name) {
  Result<storage::StudyRow> study = RequireStudy(store, name);
  if (!study.ok()) return study.status();
  Result<std::vector<TrialRow>> trials = store->TrialsOfStudy(study->id);
  if (!trials.ok()) return trials.status();
  const Progress progress = Summarise(*trials);
  const std::vector<std::string> names = ParameterNames(*study);
  json show = {{"name", study->name},
               {"algorithm", study->algorithm},
               {"state", storage::StudyStateName(study->state)},
               {"seed", study->seed},
               {"budget", study->budget},
               {"created_unix_ms", study->created_unix_ms},
               {"completed_unix_ms", Optional(study->completed_unix_ms)},
               {"stopped", study->stopped},
               {"archived", study->archived},
               {"progress",
                {{"completed", progress.completed},
                 {"budget", study->budget},
                 {"issued", progress.issued},
                 {"failed", progress.failed},
                 {"abandoned", progress.abandoned}}},
               {"best", progress.best ? TrialJson(*progress.best, names) : json(nullptr)},
               {"config", json::parse(study->config_json, nullptr, false)},
               {"calibration", nullptr}};
  Result<std::vector<storage::QueuedGait>> queued = store->QueuedGaits(study->id);
  if (!queued.ok()) return queued.status();
  show["queued"] = json::array();
  for (const storage::QueuedGait& gait : *queued) {
    json parameters = json::object();
    for (std::size_t i = 0; i < gait.parameters.size() && i < names.size(); ++i) parameters[names[i]] = gait.parameters[i];
    show["queued"].push_back({{"id", gait.id},
                              {"parameters", parameters},
                              {"enqueued_unix_ms", gait.enqueued_unix_ms},
                              {"requested_by", gait.requested_by}});
  }
  Result<std::optional<storage::CalibrationRow>> calibration = store->LatestCalibration(study->id);
  if (!calibration.ok()) return calibration.status();
  if (calibration->has_value()) {
    const storage::CalibrationRow& c = **calibration;
    show["calibration"] = {{"gamma", json::parse(c.gamma_json, nullptr, false)},
                           {"sse", c.sse},
                           {"rms", c.rms},
                           {"samples", c.samples},
                           {"created_unix_ms", c.created_unix_ms},
                           {"fit", json::parse(c.fit_json, nullptr, false)}};
  }
  return json{{"study", show}};
}

Result<json> TrialsJson(storage::ServerStore* store, const std::string& name, const TrialFilter& filter) {
  Result<storage::StudyRow> study = RequireStudy(store, name);
  if (!study.ok()) return study.status();
  Result<std::vector<TrialRow>> trials = store->TrialsOfStudy(study->id);
  if (!trials.ok()) return trials.status();
  std::vector<const TrialRow*> chosen;
  for (const TrialRow& trial : *trials) {
    if (!filter.state.empty() && storage::TrialStateName(trial.state) != filter.state) continue;
    if (!filter.agent_id.empty() && trial.agent_id != filter.agent_id) continue;
    if (filter.since_unix_ms && trial.issued_unix_ms < *filter.since_unix_ms) continue;
    chosen.push_back(&trial);
  }
  if (filter.sort == "cost") {
    // Lowest cost first; trials without one after them, in issue order.
    std::stable_sort(chosen.begin(), chosen.end(), [](const TrialRow* a, const TrialRow* b) {
      if (a->metrics.has_value() != b->metrics.has_value()) return a->metrics.has_value();
      return a->metrics && a->metrics->cost < b->metrics->cost;
    });
  }
  if (filter.limit > 0 && chosen.size() > static_cast<std::size_t>(filter.limit))
    chosen.resize(static_cast<std::size_t>(filter.limit));
  const std::vector<std::string> names = ParameterNames(*study);
  json list = json::array();
  for (const TrialRow* trial : chosen) list.push_back(TrialJson(*trial, names));
  return json{{"study", study->name}, {"parameters", names}, {"trials", list}};
}

Result<json> BestJson(storage::ServerStore* store, const std::string& name) {
  Result<storage::StudyRow> study = RequireStudy(store, name);
  if (!study.ok()) return study.status();
  Result<std::vector<TrialRow>> trials = store->TrialsOfStudy(study->id);
  if (!trials.ok()) return trials.status();
  const Progress progress = Summarise(*trials);
  json best = {{"study", study->name},
                {"parameters", ParameterNames(*study)},
               {"best", progress.best ? TrialJson(*progress.best, ParameterNames(*study)) : json(nullptr)},
               {"basis", "lowest_cost"}};
  if (study->algorithm != "ucl") return best;
  Result<std::optional<Posterior>> loaded = LoadPosterior(store, *study);
  if (!loaded.ok()) return loaded.status();
  best["basis"] = "posterior_mean";
  best["posterior_best"] = nullptr;
  if (!loaded->has_value()) return best;
  const Posterior& posterior = **loaded;
  const ArmGrid grid(posterior.config.space);
  const int arm = RecommendedArm(posterior);
  json chosen = ArmJson(posterior, grid, arm, ObservationCounts(posterior));
  int runs = 0, measured = 0;
  double cost = 0.0, resistance = 0.0;
  for (const TrialRow& trial : *trials) {
    if (trial.state != TrialState::kCompleted || grid.NearestArm(trial.parameters) != arm) continue;
    ++runs;
    cost += trial.metrics->cost;
    if (trial.metrics->specific_resistance) {
      ++measured;
      resistance += *trial.metrics->specific_resistance;
    }
  }
  chosen["observed"] = {{"trials", runs},
                        {"mean_cost", runs ? json(cost / runs) : json(nullptr)},
                        {"mean_specific_resistance", measured ? json(resistance / measured) : json(nullptr)}};
  best["posterior_best"] = chosen;
  return best;
}

Result<json> AgentsJson(storage::ServerStore* store, bool include_gone) {
  Result<std::vector<storage::AgentRow>> agents = store->ListAgents();
  if (!agents.ok()) return agents.status();
  json list = json::array();
  for (const storage::AgentRow& agent : *agents)
    if (agent.connected || include_gone)
      list.push_back({{"id", agent.id},
                    {"kind", agent.kind},
                    {"host", agent.host},
                    {"pid", agent.pid},
                    {"version", agent.version},
                    {"state", agent.state},
                    {"study", agent.study},
                    {"current_trial", agent.current_trial},
                    {"connected", agent.connected},
                    {"first_seen_unix_ms", agent.first_seen_unix_ms},
                    {"last_seen_unix_ms", agent.last_seen_unix_ms},
                    {"identity", agent.identity},
                    {"identity_expires_unix_ms", agent.identity_expires_unix_ms},
                    {"authenticated", agent.authenticated}});
  return json{{"agents", list}};
}

// A trial with the study it belongs to; NotFound when there is no such trial.
Result<std::pair<TrialRow, storage::StudyRow>> TrialAndStudy(storage::ServerStore* store, std::int64_t trial_id) {
  Result<std::optional<TrialRow>> trial = store->FindTrial(trial_id);
  if (!trial.ok()) return trial.status();
  if (!trial->has_value()) return Status::NotFound("no trial " + std::to_string(trial_id));
  Result<std::optional<storage::StudyRow>> study = store->FindStudyById((*trial)->study_id);
  if (!study.ok()) return study.status();
  if (!study->has_value()) return Status::Corruption("trial " + std::to_string(trial_id) + " belongs to no study");
  return std::pair<TrialRow, storage::StudyRow>(std::move(**trial), std::move(**study));
}

Result<json> TraceJson(storage::ServerStore* store, std::int64_t trial_id) {
  Result<std::pair<TrialRow, storage::StudyRow>> found = TrialAndStudy(store, trial_id);
  if (!found.ok()) return found.status();
  const auto& [trial, study] = *found;
  Result<std::optional<Trace>> trace = store->LoadTrace(trial_id);
  if (!trace.ok()) return trace.status();
  if (!trace->has_value() && trial.source == storage::TrialSource::kManual)
    return Status::NotFound("trial " + std::to_string(trial_id) +
                            " has no trace: it is a result measured by hand (study tell)");
  if (!trace->has_value())
    return Status::NotFound("trial " + std::to_string(trial_id) + " has no stored trace (it is " +
                            storage::TrialStateName(trial.state) + ")");
  Result<StudyConfig> config = ParseStudy(study.config_json);
  if (!config.ok()) return Status::Corruption("study '" + study.name + "': stored config: " + config.message());
  const BuehlerGait gait = config->GaitAt(trial.parameters);
  const Trace& samples = **trace;
  Result<std::optional<ImuTrace>> imu = store->LoadImuTrace(trial_id);
  if (!imu.ok()) return imu.status();
  json out{{"study", study.name},
              {"parameter_names", config->ParameterNames()},
              {"trial", TrialJson(trial, ParameterNames(study))},
              {"gait", {{"frequency_hz", gait.frequency_hz},
                        {"duty", gait.duty},
                        {"sweep_rad", gait.sweep_rad},
                        {"offset_rad", gait.offset_rad},
                        {"leg_phase_rad", gait.leg_phase_rad}}},
              {"cost_settings", {{"alpha", config->cost.alpha},
                                 {"harmonics", config->cost.harmonics},
                                 {"window_hz", config->cost.window_hz},
                                 {"settle_s", config->cost.settle_s},
                                 {"taper", TaperName(config->cost.taper)}}},
              {"trace", {{"sample_rate_hz", samples.sample_rate_hz},
                         {"samples", samples.t_s.size()},
                         {"t_s", samples.t_s},
                         {"z_m", samples.z_m},
                         {"x_m", samples.x_m},
                         {"y_m", samples.y_m}}}};
  if (imu->has_value())
    out["imu"] = {{"sample_rate_hz", (*imu)->sample_rate_hz}, {"samples", (*imu)->t_s.size()}, {"t_s", (*imu)->t_s},
                  {"accel_z_mps2", (*imu)->accel_z_mps2}};
  return out;
}

Result<json> TrialOnlyJson(storage::ServerStore* store, std::int64_t trial_id) {
  Result<std::pair<TrialRow, storage::StudyRow>> found = TrialAndStudy(store, trial_id);
  if (!found.ok()) return found.status();
  const auto& [trial, study] = *found;
  const std::vector<std::string> names = ParameterNames(study);
  return json{{"study", study.name},
              {"parameter_names", names},
              {"trial", TrialJson(trial, names)},
              {"has_trace", trial.state == storage::TrialState::kCompleted &&
                                trial.source != storage::TrialSource::kManual}};
}

Result<json> EventsJson(storage::ServerStore* store, const std::string& name) {
  std::optional<std::int64_t> study_id;
  if (!name.empty()) {
    Result<storage::StudyRow> study = RequireStudy(store, name);
    if (!study.ok()) return study.status();
    study_id = study->id;
  }
  Result<std::vector<storage::EventRow>> events = store->Events(study_id);
  if (!events.ok()) return events.status();
  json list = json::array();
  for (const storage::EventRow& event : *events)
    list.push_back({{"id", event.id},
                    {"unix_ms", event.unix_ms},
                    {"study_id", Optional(event.study_id)},
                    {"trial_id", Optional(event.trial_id)},
                    {"agent_id", event.agent_id},
                    {"kind", event.kind},
                    {"detail", event.detail}});
  return json{{"study", name.empty() ? json(nullptr) : json(name)}, {"events", list}};
}

}  // namespace gaitopt::query
