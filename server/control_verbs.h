// The control verbs gaitopt-server answers, from one request's verb and JSON body to its reply document:
// study.create through the scheduler, study.calibration.add and every read verb through the query
// library, and ping. The DDS service calls this for each control request; the fuzz target calls it
// directly. Bad input of any kind is an error Result, never an exception or a crash.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

#include "gait/status.h"
#include "server/scheduler.h"
#include "storage/server_store.h"

namespace gaitopt::server {

// who: the client that asked (its client id), recorded in the events of the management verbs.
Result<nlohmann::json> AnswerControl(Scheduler* scheduler, storage::ServerStore* store, const std::string& verb,
                                     const std::string& body_json, std::int64_t now_unix_ms,
                                     const std::string& who = "");
// study.stop, .resume, .archive, .unarchive, .extend, .delete, .clone.
bool IsManagementVerb(const std::string& verb);

}  // namespace gaitopt::server
