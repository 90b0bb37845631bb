// A gaitopt database file opened read-only, answering the read verbs with exactly the documents the server
// sends (query/control.h's AnswerQuery over the same store code). `gaitopt --db` and
// `gaitopt-sim calibrate --db` read files through it, so neither needs the storage layer's headers.
#pragma once

#include <nlohmann/json.hpp>

#include <memory>
#include <string>

#include "gait/status.h"

namespace gaitopt::storage {
class ServerStore;
}

namespace gaitopt::query {

class StudyFile {
 public:
  // Fails when the file is missing, is not a gaitopt database, or has an older or newer schema.
  static Result<std::unique_ptr<StudyFile>> Open(const std::string& path);
  ~StudyFile();
  StudyFile(const StudyFile&) = delete;
  StudyFile& operator=(const StudyFile&) = delete;

  // The answer to a read verb ("study.list", "study.show", "trials", "best", "posterior", "regret",
  // "agents", "events") with its request body.
  Result<nlohmann::json> Answer(const std::string& verb, const nlohmann::json& body);
  // Changes whenever the writer (the server) commits: poll it to watch the file.
  Result<std::int64_t> DataVersion();

 private:
  explicit StudyFile(std::unique_ptr<storage::ServerStore> store);
  std::unique_ptr<storage::ServerStore> store_;
};

}  // namespace gaitopt::query
