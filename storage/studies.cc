// ServerStore: the studies table.
#include "storage/detail/rows.h"
#include "storage/detail/sqlite.h"
#include "storage/server_store.h"
#include "gait/did_you_mean.h"

namespace gaitopt::storage {

using detail::kStudyColumns;
using detail::Statement;
using detail::Transaction;

Result<StudyRow> ServerStore::CreateStudy(const StudyRow& study) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  Result<std::optional<StudyRow>> existing = FindStudy(study.name);
  if (!existing.ok()) return existing.status();
  if (existing->has_value()) return Status::AlreadyExists("a study named '" + study.name + "' already exists");
  if (Status ran = db_->Run("INSERT INTO studies (name, config_json, algorithm, state, seed, budget, created_unix_ms, "
                            "background_models) VALUES (?, ?, ?, 'running', ?, ?, ?, 1)",
                            study.name, study.config_json, study.algorithm, study.seed, study.budget,
                            study.created_unix_ms);
      !ran.ok())
    return ran;
  StudyRow created = study;
  created.id = db_->LastInsertRowId();
  created.state = StudyState::kRunning;
  created.background_models = true;
  EventRow event;
  event.unix_ms = study.created_unix_ms;
  event.study_id = created.id;
  event.kind = "study_created";
  event.detail = "algorithm " + study.algorithm + ", budget " + std::to_string(study.budget);
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  return created;
}

Result<std::vector<StudyRow>> ServerStore::ListStudies() {
  Result<Statement*> query = db_->Bound(std::string("SELECT ") + kStudyColumns + " FROM studies ORDER BY id");
  if (!query.ok()) return query.status();
  return detail::QueryAll(*query, detail::ReadStudy);
}

Result<std::optional<StudyRow>> ServerStore::FindStudy(const std::string& name) {
  Result<Statement*> query = db_->Bound(std::string("SELECT ") + kStudyColumns + " FROM studies WHERE name = ?", name);
  if (!query.ok()) return query.status();
  return detail::QueryOne(*query, detail::ReadStudy);
}

Result<std::optional<StudyRow>> ServerStore::FindStudyById(std::int64_t id) {
  Result<Statement*> query = db_->Bound(std::string("SELECT ") + kStudyColumns + " FROM studies WHERE id = ?", id);
  if (!query.ok()) return query.status();
  return detail::QueryOne(*query, detail::ReadStudy);
}

Status ServerStore::NoStudyNamed(const std::string& name, const std::string& prefix) {
  std::vector<std::string> names;
  if (Result<std::vector<StudyRow>> studies = ListStudies(); studies.ok())
    for (const StudyRow& study : *studies) names.push_back(study.name);
  return Status::NotFound(prefix + "no study named '" + name + "'" + DidYouMean(name, names));
}

Status ServerStore::FinishStudy(std::int64_t study_id, const std::string& reason, std::int64_t now_unix_ms) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  if (Status ran = db_->Run("UPDATE studies SET state = 'completed', completed_unix_ms = ? WHERE id = ? AND state = 'running'",
                            now_unix_ms, study_id);
      !ran.ok())
    return ran;
  EventRow event{0, now_unix_ms, study_id, std::nullopt, "", "study_completed", reason};
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  return transaction.Commit();
}

Status ServerStore::SetStudyFlag(std::int64_t study_id, const std::string& flag, bool value, const EventRow& event) {
  if (flag != "stopped" && flag != "archived") return Status::Internal("no study flag '" + flag + "'");
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  if (Status ran = db_->Run("UPDATE studies SET " + flag + " = ? WHERE id = ?", value ? 1 : 0, study_id); !ran.ok())
    return ran;
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  return transaction.Commit();
}

Status ServerStore::ExtendStudy(std::int64_t study_id, int budget, const std::string& config_json,
                                const EventRow& event) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  if (Status ran = db_->Run("UPDATE studies SET budget = ?, config_json = ? WHERE id = ?", budget, config_json, study_id);
      !ran.ok())
    return ran;
  // Completed by its budget (not by an optimiser out of points): it runs again while the budget lasts.
  if (Status ran = db_->Run("UPDATE studies SET state = 'running', completed_unix_ms = NULL WHERE id = ?1 AND "
                            "state = 'completed' AND ?2 > (SELECT COUNT(*) FROM trials WHERE study_id = ?1 AND "
                            "state = 'completed')",
                            study_id, budget);
      !ran.ok())
    return ran;
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  return transaction.Commit();
}

Status ServerStore::DeleteStudy(std::int64_t study_id, const EventRow& event) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  const char* const kStatements[] = {
      "UPDATE events SET trial_id = NULL WHERE trial_id IN (SELECT id FROM trials WHERE study_id = ?1)",
      "UPDATE events SET study_id = NULL WHERE study_id = ?1",
      "DELETE FROM traces WHERE trial_id IN (SELECT id FROM trials WHERE study_id = ?1)",
      "DELETE FROM imu_traces WHERE trial_id IN (SELECT id FROM trials WHERE study_id = ?1)",
      "UPDATE trials SET retry_of = NULL WHERE retry_of IN (SELECT id FROM trials WHERE study_id = ?1)",
      "DELETE FROM trials WHERE study_id = ?1",
      "DELETE FROM posteriors WHERE study_id = ?1",
      "DELETE FROM calibrations WHERE study_id = ?1",
      "DELETE FROM queued_gaits WHERE study_id = ?1",
      "DELETE FROM model_updates WHERE study_id = ?1",
      "DELETE FROM studies WHERE id = ?1",
  };
  for (const char* statement : kStatements)
    if (Status ran = db_->Run(statement, study_id); !ran.ok()) return ran;
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  return transaction.Commit();
}

}  // namespace gaitopt::storage
