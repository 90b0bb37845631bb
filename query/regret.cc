// Regret over recorded trials, and the `regret` read verb.
#include "query/regret.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <utility>

namespace gaitopt::query {
namespace {

using nlohmann::json;

std::vector<RegretTrial> RegretTrialsOf(const std::vector<storage::TrialRow>& rows) {
  std::vector<RegretTrial> trials;
  for (const storage::TrialRow& row : rows) {
    RegretTrial trial{row.seq, row.parameters, std::nullopt};
    if (row.state == storage::TrialState::kCompleted && row.metrics) trial.cost = row.metrics->cost;
    trials.push_back(std::move(trial));
  }
  return trials;
}

std::vector<std::string> ParameterNamesOf(const storage::StudyRow& study) {
  std::vector<std::string> names;
  const json config = json::parse(study.config_json, nullptr, false);
  if (config.is_discarded() || !config.contains("space") || !config.at("space").is_array()) return names;
  for (const json& range : config.at("space")) names.push_back(range.value("name", ""));
  return names;
}

json ParametersJson(const Point& point, const std::vector<std::string>& names) {
  json parameters = json::object();
  for (std::size_t i = 0; i < point.size(); ++i) {
    std::string key = i < names.size() ? names[i] : std::string("p");
    if (i >= names.size()) key.append(std::to_string(i));  // a config without names: p0, p1, ... (as queries.cc)
    parameters[key] = point[i];
  }
  return parameters;
}

struct LoadedStudy {
  storage::StudyRow row;
  std::vector<storage::TrialRow> trials;
};

Result<LoadedStudy> LoadStudy(storage::ServerStore* store, const std::string& name) {
  Result<std::optional<storage::StudyRow>> study = store->FindStudy(name);
  if (!study.ok()) return study.status();
  if (!study->has_value()) return store->NoStudyNamed(name);
  Result<std::vector<storage::TrialRow>> trials = store->TrialsOfStudy((*study)->id);
  if (!trials.ok()) return trials.status();
  return LoadedStudy{**study, *trials};
}

// The body's optional fields, checked by name.
struct RegretRequest {
  std::string name;
  RegretOptions options;
  std::vector<std::string> against;
};

Result<RegretRequest> ParseRequest(const json& body) {
  const std::string where = "regret: ";
  if (!body.is_object()) return Status::InvalidArgument(where + "request body is not a JSON object");
  RegretRequest request;
  if (!body.contains("name") || !body.at("name").is_string() || body.at("name").get<std::string>().empty())
    return Status::InvalidArgument(where + "needs a study name");
  request.name = body.at("name").get<std::string>();
  if (body.contains("reference_cost") && !body.at("reference_cost").is_null()) {
    if (!body.at("reference_cost").is_number() || !std::isfinite(body.at("reference_cost").get<double>()))
      return Status::InvalidArgument(where + "reference_cost: must be a finite number");
    request.options.reference_cost = body.at("reference_cost").get<double>();
  }
  if (body.contains("min_trials")) {
    if (!body.at("min_trials").is_number_integer() || body.at("min_trials").get<long long>() < 1 ||
        body.at("min_trials").get<long long>() > 1'000'000)
      return Status::InvalidArgument(where + "min_trials: must be an integer in [1, 1000000]");
    request.options.min_trials = body.at("min_trials").get<int>();
  }
  if (body.contains("against")) {
    if (!body.at("against").is_array()) return Status::InvalidArgument(where + "against: must be an array of study names");
    for (const json& other : body.at("against")) {
      if (!other.is_string()) return Status::InvalidArgument(where + "against: must be an array of study names");
      request.against.push_back(other.get<std::string>());
    }
  }
  return request;
}

std::string Cell(double value, const char* format = "%.4g") {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

}  // namespace

std::vector<GaitMean> MeanCostByGait(const std::vector<RegretTrial>& trials) {
  std::vector<GaitMean> gaits;  // first-seen order
  std::vector<double> sums;
  std::map<Point, std::size_t> index;
  for (const RegretTrial& trial : trials) {
    if (!trial.cost || !std::isfinite(*trial.cost)) continue;
    auto [found, inserted] = index.emplace(trial.point, gaits.size());
    if (inserted) {
      gaits.push_back({trial.point, 0.0, 0});
      sums.push_back(0.0);
    }
    sums[found->second] += *trial.cost;
    ++gaits[found->second].trials;
  }
  for (std::size_t i = 0; i < gaits.size(); ++i) gaits[i].mean_cost = sums[i] / gaits[i].trials;
  std::stable_sort(gaits.begin(), gaits.end(), [](const GaitMean& a, const GaitMean& b) { return a.mean_cost < b.mean_cost; });
  return gaits;
}

Result<RegretReport> ComputeRegret(std::vector<RegretTrial> trials, const RegretOptions& options) {
  if (options.min_trials < 1) return Status::InvalidArgument("min_trials: must be >= 1, got " + std::to_string(options.min_trials));
  std::stable_sort(trials.begin(), trials.end(), [](const RegretTrial& a, const RegretTrial& b) { return a.seq < b.seq; });
  RegretReport report;
  if (options.reference_cost) {
    if (!std::isfinite(*options.reference_cost))
      return Status::InvalidArgument("reference_cost: must be finite, got " + FormatNumber(*options.reference_cost));
    report.reference = "given";
    report.reference_cost = *options.reference_cost;
  } else {
    std::vector<RegretTrial> pool = trials;
    pool.insert(pool.end(), options.reference_trials.begin(), options.reference_trials.end());
    const std::vector<GaitMean> gaits = MeanCostByGait(pool);
    auto best = std::find_if(gaits.begin(), gaits.end(),
                             [&](const GaitMean& gait) { return gait.trials >= options.min_trials; });
    if (best == gaits.end())
      return Status::InvalidArgument("no gait has " + std::to_string(options.min_trials) + " completed trial(s) (" +
                           std::to_string(gaits.size()) +
                           " distinct gaits with a cost); lower min_trials or give a reference cost");
    report.reference = "best-mean";
    report.reference_cost = best->mean_cost;
    report.best_gait = *best;
  }
  double cumulative = 0.0;
  for (const RegretTrial& trial : trials) {
    if (!trial.cost || !std::isfinite(*trial.cost)) {
      ++report.trials_without_cost;
      continue;
    }
    const double regret = *trial.cost - report.reference_cost;
    cumulative += regret;
    report.steps.push_back({static_cast<int>(report.steps.size()) + 1, trial.seq, trial.point, *trial.cost, regret,
                            cumulative});
  }
  return report;
}

Result<json> RegretJson(storage::ServerStore* store, const json& body) {
  Result<RegretRequest> request = ParseRequest(body);
  if (!request.ok()) return request.status();
  Result<LoadedStudy> study = LoadStudy(store, request->name);
  if (!study.ok()) return study.status();
  const std::vector<std::string> names = ParameterNamesOf(study->row);
  json studies = json::array({study->row.name});
  for (const std::string& other_name : request->against) {
    Result<LoadedStudy> other = LoadStudy(store, other_name);
    if (!other.ok()) return Status::InvalidArgument("regret: against: " + other.message());
    if (ParameterNamesOf(other->row) != names)
      return Status::FailedPrecondition("regret: against: study '" + other_name + "' searches other parameters than '" +
                           request->name + "'; gait means are only comparable over the same space");
    const std::vector<RegretTrial> trials = RegretTrialsOf(other->trials);
    request->options.reference_trials.insert(request->options.reference_trials.end(), trials.begin(), trials.end());
    studies.push_back(other_name);
  }
  Result<RegretReport> report = ComputeRegret(RegretTrialsOf(study->trials), request->options);
  if (!report.ok()) return Status::InvalidArgument("regret: study '" + request->name + "': " + report.message());
  std::map<std::int64_t, std::int64_t> trial_id_of_seq;
  for (const storage::TrialRow& row : study->trials) trial_id_of_seq[row.seq] = row.id;
  json steps = json::array();
  for (const RegretStep& step : report->steps)
    steps.push_back({{"t", step.t},
                     {"seq", step.seq},
                     {"trial_id", trial_id_of_seq[step.seq]},
                     {"parameters", ParametersJson(step.point, names)},
                     {"cost", step.cost},
                     {"regret", step.regret},
                     {"cumulative_regret", step.cumulative}});
  const bool best_mean = report->best_gait.has_value();
  json reference = {{"kind", report->reference},
                    {"cost", report->reference_cost},
                    {"min_trials", request->options.min_trials},
                    {"gait", best_mean ? ParametersJson(report->best_gait->point, names) : json(nullptr)},
                    {"gait_trials", best_mean ? json(report->best_gait->trials) : json(nullptr)},
                    {"studies", best_mean ? studies : json::array()}};
  return json{{"study", study->row.name},
              {"parameters", names},
              {"reference", reference},
              {"trials", steps},
              {"trials_without_cost", report->trials_without_cost},
              {"cumulative_regret", report->Cumulative()}};
}

std::string FormatRegret(const json& answer) {
  std::ostringstream out;
  const json& reference = answer.at("reference");
  out << "regret of study " << answer.at("study").get<std::string>() << " against C(theta*) = "
      << Cell(reference.at("cost").get<double>());
  if (reference.at("kind") == "given") {
    out << " (given)\n";
  } else {
    out << " (best mean cost known: " << reference.at("gait_trials").get<int>() << " trial(s) at";
    for (const std::string& name : answer.at("parameters").get<std::vector<std::string>>())
      if (reference.at("gait").contains(name)) out << " " << name << "=" << Cell(reference.at("gait").at(name).get<double>());
    out << "; gaits need >= " << reference.at("min_trials").get<int>() << " trial(s); pooled over";
    for (const json& name : reference.at("studies")) out << " " << name.get<std::string>();
    out << ")\n";
  }
  const std::vector<std::string> names = answer.at("parameters").get<std::vector<std::string>>();
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> header = {"t", "seq"};
  header.insert(header.end(), names.begin(), names.end());
  for (const char* column : {"cost", "regret", "cumulative"}) header.push_back(column);
  rows.push_back(header);
  for (const json& step : answer.at("trials")) {
    std::vector<std::string> row = {std::to_string(step.at("t").get<int>()), std::to_string(step.at("seq").get<long long>())};
    for (const std::string& name : names)
      row.push_back(step.at("parameters").contains(name) ? Cell(step.at("parameters").at(name).get<double>()) : "-");
    row.push_back(Cell(step.at("cost").get<double>()));
    row.push_back(Cell(step.at("regret").get<double>()));
    row.push_back(Cell(step.at("cumulative_regret").get<double>()));
    rows.push_back(std::move(row));
  }
  std::vector<std::size_t> widths(header.size(), 0);
  for (const auto& row : rows)
    for (std::size_t c = 0; c < row.size(); ++c) widths[c] = std::max(widths[c], row[c].size());
  for (const auto& row : rows) {
    for (std::size_t c = 0; c < row.size(); ++c)
      out << (c ? "  " : "") << std::string(widths[c] - row[c].size(), ' ') << row[c];
    out << "\n";
  }
  out << "cumulative regret after " << answer.at("trials").size()
      << " completed trial(s): " << Cell(answer.at("cumulative_regret").get<double>());
  if (answer.at("trials_without_cost").get<int>() > 0)
    out << " (" << answer.at("trials_without_cost").get<int>() << " trial(s) without a cost not counted)";
  out << "\n";
  return out.str();
}

}  // namespace gaitopt::query
