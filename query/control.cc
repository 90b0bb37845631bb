#include "query/control.h"
#include "gait/json_text.h"

#include "query/queries.h"
#include "query/regret.h"

#include <algorithm>
#include <cmath>

namespace gaitopt::query {

Result<nlohmann::json> AnswerQuery(storage::ServerStore* store, const std::string& verb, const std::string& body_json) {
  Result<nlohmann::json> parsed = body_json.empty() ? Result<nlohmann::json>(nlohmann::json::object()) : ParseJsonText(body_json);
  if (!parsed.ok()) return Status::InvalidArgument(verb + ": request body is not a JSON object (" + parsed.message() + ")");
  const nlohmann::json body = std::move(parsed).value();
  if (!body.is_object()) return Status::InvalidArgument(verb + ": request body is not a JSON object");
  const std::string name = body.contains("name") && body.at("name").is_string() ? body.at("name").get<std::string>() : "";
  const bool needs_name = verb == "study.show" || verb == "trials" || verb == "best" || verb == "posterior";
  if (needs_name && name.empty()) return Status::InvalidArgument(verb + ": needs a study name");
  if (verb == "study.list") {
    if (body.contains("all") && !body.at("all").is_boolean()) return Status::InvalidArgument("study.list: all must be true or false");
    return StudyListJson(store, body.value("all", false));
  }
  if (verb == "study.show") return StudyShowJson(store, name);
  if (verb == "trials") {
    TrialFilter filter;
    for (auto [key, out] : {std::pair{"state", &filter.state}, std::pair{"agent", &filter.agent_id},
                            std::pair{"sort", &filter.sort}}) {
      if (!body.contains(key)) continue;
      if (!body.at(key).is_string()) return Status::InvalidArgument(std::string("trials: ") + key + " must be a string");
      *out = body.at(key).get<std::string>();
    }
    if (!filter.state.empty() && filter.state != "issued" && filter.state != "completed" && filter.state != "failed" &&
        filter.state != "abandoned")
      return Status::InvalidArgument("trials: state must be issued, completed, failed or abandoned, not '" +
                                     filter.state + "'");
    if (filter.sort != "seq" && filter.sort != "cost")
      return Status::InvalidArgument("trials: sort must be seq or cost, not '" + filter.sort + "'");
    if (body.contains("since_unix_ms")) {
      if (!body.at("since_unix_ms").is_number_integer()) return Status::InvalidArgument("trials: since_unix_ms must be an integer");
      filter.since_unix_ms = body.at("since_unix_ms").get<std::int64_t>();
    }
    if (body.contains("limit")) {
      if (!body.at("limit").is_number_integer() || body.at("limit").get<long long>() < 1)
        return Status::InvalidArgument("trials: limit must be an integer >= 1");
      filter.limit = static_cast<int>(std::min<long long>(body.at("limit").get<long long>(), 1 << 30));
    }
    return TrialsJson(store, name, filter);
  }
  if (verb == "best") return BestJson(store, name);
  if (verb == "agents") {
    if (body.contains("all") && !body.at("all").is_boolean()) return Status::InvalidArgument("agents: all must be true or false");
    return AgentsJson(store, body.value("all", false));
  }
  if (verb == "posterior") {
    int top = 10;
    if (body.contains("top") && (!body.at("top").is_number_integer() || body.at("top").get<long long>() < 1))
      return Status::InvalidArgument("posterior: top must be an integer >= 1");
    if (body.contains("top")) top = static_cast<int>(std::min<long long>(body.at("top").get<long long>(), 1 << 30));
    if (body.contains("all") && !body.at("all").is_boolean()) return Status::InvalidArgument("posterior: all must be true or false");
    if (body.contains("all") && body.at("all").get<bool>()) top = -1;
    return PosteriorJson(store, name, top);
  }
  if (verb == "regret") return RegretJson(store, body);
  if (verb == "events") return EventsJson(store, name);
  if (verb == "trace" || verb == "trial") {
    if (!body.contains("trial_id") || !body.at("trial_id").is_number_integer() ||
        body.at("trial_id").get<long long>() < 1)
      return Status::InvalidArgument(verb + ": trial_id must be an integer >= 1");
    const std::int64_t trial_id = body.at("trial_id").get<std::int64_t>();
    return verb == "trace" ? TraceJson(store, trial_id) : TrialOnlyJson(store, trial_id);
  }
  return Status::InvalidArgument("unknown verb '" + verb + "'");
}

// The four parameters gamma of eq. 1, as the model file names them.
constexpr const char* kGammaNames[] = {"leg_stiffness_n_per_m", "joint_damping_nms_per_rad", "max_joint_torque_nm",
                                       "leg_mass_kg"};

Result<nlohmann::json> RecordCalibration(storage::ServerStore* store, const std::string& body_json,
                                         std::int64_t now_unix_ms) {
  const std::string where = "study.calibration.add: ";
  Result<nlohmann::json> parsed = ParseJsonText(body_json);
  if (!parsed.ok()) return Status::InvalidArgument(where + "body is not a JSON object (" + parsed.message() + ")");
  const nlohmann::json body = std::move(parsed).value();
  if (!body.is_object()) return Status::InvalidArgument(where + "body is not a JSON object");
  if (!body.contains("name") || !body.at("name").is_string()) return Status::InvalidArgument(where + "name: a study name is required");
  Result<std::optional<storage::StudyRow>> study = store->FindStudy(body.at("name").get<std::string>());
  if (!study.ok()) return study.status();
  if (!study->has_value()) return store->NoStudyNamed(body.at("name").get<std::string>(), where);
  if (!body.contains("gamma") || !body.at("gamma").is_object()) return Status::InvalidArgument(where + "gamma: must be an object");
  for (const char* name : kGammaNames) {
    const nlohmann::json& gamma = body.at("gamma");
    if (!gamma.contains(name) || !gamma.at(name).is_number() || !std::isfinite(gamma.at(name).get<double>()) ||
        gamma.at(name).get<double>() < 0.0)
      return Status::InvalidArgument(where + "gamma." + name + ": must be a finite number >= 0");
  }
  for (const char* name : {"sse", "rms"})
    if (!body.contains(name) || !body.at(name).is_number() || !std::isfinite(body.at(name).get<double>()) ||
        body.at(name).get<double>() < 0.0)
      return Status::InvalidArgument(where + name + ": must be a finite number >= 0");
  if (!body.contains("samples") || !body.at("samples").is_number_integer() || body.at("samples").get<int>() < 1)
    return Status::InvalidArgument(where + "samples: must be an integer >= 1");
  storage::CalibrationRow row;
  row.study_id = (*study)->id;
  row.created_unix_ms = now_unix_ms;
  row.gamma_json = body.at("gamma").dump();
  row.sse = body.at("sse").get<double>();
  row.rms = body.at("rms").get<double>();
  row.samples = body.at("samples").get<int>();
  row.fit_json = body.value("fit", nlohmann::json::object()).dump();
  Result<storage::CalibrationRow> stored = store->AddCalibration(row);
  if (!stored.ok()) return stored.status();
  return AnswerQuery(store, "study.show", nlohmann::json{{"name", (*study)->name}}.dump());
}

}  // namespace gaitopt::query
