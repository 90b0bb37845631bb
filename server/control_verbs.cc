#include "server/control_verbs.h"

#include "gait/json_text.h"
#include "query/control.h"
#include "query/queries.h"

namespace gaitopt::server {

namespace {

using nlohmann::json;

// The management verbs (study.stop, .resume, .archive, .unarchive, .extend, .delete, .clone, .enqueue,
// .tell): their body is an object naming the study; the answer is the study as study.show gives it
// ({"deleted": name} for a deletion; with "queued_id" for enqueue and "trial_id" for tell).
Result<json> Manage(Scheduler* scheduler, storage::ServerStore* store, const std::string& verb, const json& body,
                    const std::string& who, std::int64_t now_unix_ms) {
  if (!body.is_object() || !body.contains("name") || !body.at("name").is_string() ||
      body.at("name").get<std::string>().empty())
    return Status::InvalidArgument(verb + ": needs a study name");
  const std::string name = body.at("name").get<std::string>();
  Result<storage::StudyRow> changed = Status::Internal(verb);
  if (verb == "study.stop" || verb == "study.resume") {
    changed = scheduler->StopStudy(name, verb == "study.stop", who, now_unix_ms);
  } else if (verb == "study.archive" || verb == "study.unarchive") {
    changed = scheduler->ArchiveStudy(name, verb == "study.archive", who, now_unix_ms);
  } else if (verb == "study.extend") {
    if (!body.contains("budget") || !body.at("budget").is_number_integer() || body.at("budget").get<long long>() < 1 ||
        body.at("budget").get<long long>() > 1'000'000)
      return Status::InvalidArgument("study.extend: budget must be an integer in [1, 1000000]");
    changed = scheduler->ExtendStudy(name, body.at("budget").get<int>(), who, now_unix_ms);
  } else if (verb == "study.delete") {
    if (!body.contains("yes") || body.at("yes") != true)
      return Status::InvalidArgument("study.delete: removes the study and all its data; confirm with \"yes\": true");
    if (Status deleted = scheduler->DeleteStudy(name, who, now_unix_ms); !deleted.ok()) return deleted;
    return json{{"deleted", name}};
  } else if (verb == "study.enqueue") {
    Result<storage::QueuedGait> queued = scheduler->EnqueueGait(name, body.value("gait", json()), who, now_unix_ms);
    if (!queued.ok()) return queued.status();
    Result<json> show = query::AnswerQuery(store, "study.show", json{{"name", name}}.dump());
    if (show.ok()) (*show)["queued_id"] = queued->id;
    return show;
  } else if (verb == "study.tell") {
    if (!body.contains("cost") || !body.at("cost").is_number())
      return Status::InvalidArgument("study.tell: needs cost, the measured cost (a number; lower is better)");
    std::optional<double> speed;
    if (body.contains("speed_mps") && !body.at("speed_mps").is_null()) {
      if (!body.at("speed_mps").is_number()) return Status::InvalidArgument("study.tell: speed_mps must be a number");
      speed = body.at("speed_mps").get<double>();
    }
    Result<storage::TrialRow> told = scheduler->TellResult(name, body.value("gait", json()),
                                                           body.at("cost").get<double>(), speed, who, now_unix_ms);
    if (!told.ok()) return told.status();
    Result<json> show = query::AnswerQuery(store, "study.show", json{{"name", name}}.dump());
    if (show.ok()) (*show)["trial_id"] = told->id;
    return show;
  } else {
    if (!body.contains("new_name") || !body.at("new_name").is_string())
      return Status::InvalidArgument("study.clone: needs new_name, the clone's name");
    const json set = body.value("set", json::object());
    if (!set.is_object()) return Status::InvalidArgument("study.clone: set must be an object of dotted keys and values");
    changed = scheduler->CloneStudy(name, body.at("new_name").get<std::string>(), set, who, now_unix_ms);
  }
  if (!changed.ok()) return changed.status();
  return query::AnswerQuery(store, "study.show", json{{"name", changed->name}}.dump());
}

}  // namespace

bool IsManagementVerb(const std::string& verb) {
  for (const char* managed : {"study.stop", "study.resume", "study.archive", "study.unarchive", "study.extend",
                              "study.delete", "study.clone", "study.enqueue", "study.tell"})
    if (verb == managed) return true;
  return false;
}

Result<nlohmann::json> AnswerControl(Scheduler* scheduler, storage::ServerStore* store, const std::string& verb,
                                     const std::string& body_json, std::int64_t now_unix_ms, const std::string& who) {
  if (IsManagementVerb(verb)) {
    Result<json> body = ParseJsonText(body_json);
    if (!body.ok()) return body.status().Prefixed(verb + ": body: ");
    return Manage(scheduler, store, verb, *body, who.empty() ? "an unnamed client" : who, now_unix_ms);
  }
  if (verb == "study.create") {
    Result<nlohmann::json> parsed = ParseJsonText(body_json);
    if (!parsed.ok()) return parsed.status().Prefixed("study.create: body: ");
    const nlohmann::json& body = *parsed;
    if (!body.is_object() || !body.contains("study"))
      return Status::InvalidArgument("study.create: body must be {\"study\": <study file>}");
    Result<storage::StudyRow> created = scheduler->CreateStudy(body.at("study").dump(), now_unix_ms);
    if (!created.ok()) return created.status();
    return query::AnswerQuery(store, "study.show", nlohmann::json{{"name", created->name}}.dump());
  }
  if (verb == "study.calibration.add") return query::RecordCalibration(store, body_json, now_unix_ms);
  if (verb == "ping") return nlohmann::json{{"server", "gaitopt-server"}, {"version", GAITOPT_VERSION}};
  return query::AnswerQuery(store, verb, body_json);
}

}  // namespace gaitopt::server
