#include "server/control_verbs.h"

#include "gait/json_text.h"
#include "query/control.h"
#include "query/queries.h"

namespace gaitopt::server {

Result<nlohmann::json> AnswerControl(Scheduler* scheduler, storage::ServerStore* store, const std::string& verb,
                                     const std::string& body_json, std::int64_t now_unix_ms) {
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
