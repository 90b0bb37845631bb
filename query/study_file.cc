#include "query/study_file.h"

#include "query/control.h"
#include "storage/server_store.h"

namespace gaitopt::query {

StudyFile::StudyFile(std::unique_ptr<storage::ServerStore> store) : store_(std::move(store)) {}
StudyFile::~StudyFile() = default;

Result<std::unique_ptr<StudyFile>> StudyFile::Open(const std::string& path) {
  Result<std::unique_ptr<storage::ServerStore>> store = storage::ServerStore::Open(path, storage::OpenMode::kReadOnly);
  if (!store.ok()) return store.status();
  return std::unique_ptr<StudyFile>(new StudyFile(std::move(store).value()));
}

Result<nlohmann::json> StudyFile::Answer(const std::string& verb, const nlohmann::json& body) {
  return AnswerQuery(store_.get(), verb, body.dump());
}

Result<std::int64_t> StudyFile::DataVersion() { return store_->DataVersion(); }

}  // namespace gaitopt::query
