// ServerStore: the posteriors and calibrations tables.
#include "storage/detail/rows.h"
#include "storage/detail/sqlite.h"
#include "storage/server_store.h"

namespace gaitopt::storage {

using detail::BlobView;
using detail::Statement;
using detail::Transaction;

Result<CalibrationRow> ServerStore::AddCalibration(const CalibrationRow& calibration) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  if (Status ran = db_->Run(
          "INSERT INTO calibrations (study_id, created_unix_ms, gamma_json, sse, rms, samples, fit_json) "
          "VALUES (?, ?, ?, ?, ?, ?, ?)",
          calibration.study_id, calibration.created_unix_ms, calibration.gamma_json, calibration.sse, calibration.rms,
          calibration.samples, calibration.fit_json);
      !ran.ok())
    return ran;
  CalibrationRow stored = calibration;
  stored.id = db_->LastInsertRowId();
  EventRow event{0, calibration.created_unix_ms, calibration.study_id, std::nullopt, "", "calibration_stored",
                 "gamma* " + calibration.gamma_json + " from " + std::to_string(calibration.samples) + " trials"};
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  return stored;
}

Result<std::optional<CalibrationRow>> ServerStore::LatestCalibration(std::int64_t study_id) {
  Result<Statement*> query = db_->Bound(std::string("SELECT ") + detail::kCalibrationColumns +
                                            " FROM calibrations WHERE study_id = ? ORDER BY id DESC LIMIT 1",
                                        study_id);
  if (!query.ok()) return query.status();
  return detail::QueryOne(*query, detail::ReadCalibration);
}

Status ServerStore::StorePosterior(const PosteriorRow& posterior) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  // A grid summary can be megabytes: keep the bytes of the newest snapshot only.
  if (Status ran = db_->Run("UPDATE posteriors SET snapshot = NULL WHERE study_id = ?", posterior.study_id); !ran.ok())
    return ran;
  if (Status ran = db_->Run(
          "INSERT INTO posteriors (study_id, trial_count, hyperparameters_json, snapshot, created_unix_ms) "
          "VALUES (?, ?, ?, ?, ?)",
          posterior.study_id, posterior.trial_count, posterior.hyperparameters_json,
          BlobView{posterior.snapshot.data(), posterior.snapshot.size()}, posterior.created_unix_ms);
      !ran.ok())
    return ran;
  return transaction.Commit();
}

Result<std::optional<PosteriorRow>> ServerStore::LatestPosterior(std::int64_t study_id) {
  Result<Statement*> query = db_->Bound(std::string("SELECT ") + detail::kPosteriorColumns +
                                            " FROM posteriors WHERE study_id = ? AND snapshot IS NOT NULL "
                                            "ORDER BY id DESC LIMIT 1",
                                        study_id);
  if (!query.ok()) return query.status();
  return detail::QueryOne(*query, detail::ReadPosterior);
}

Result<ModelUpdateRow> ServerStore::RecordModelUpdate(std::int64_t study_id, int version, const std::string& plan,
                                                      std::int64_t now_unix_ms) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  Result<std::int64_t> step = NextStep(study_id);
  if (!step.ok()) return step.status();
  if (Status ran = db_->Run(
          "INSERT INTO model_updates (study_id, step, version, installed_unix_ms, plan) VALUES (?, ?, ?, ?, ?)",
          study_id, *step, version, now_unix_ms, plan);
      !ran.ok())
    return ran;
  if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  return ModelUpdateRow{study_id, *step, version, now_unix_ms, plan};
}

Result<std::vector<ModelUpdateRow>> ServerStore::ModelUpdatesOfStudy(std::int64_t study_id) {
  Result<Statement*> query = db_->Bound(
      "SELECT study_id, step, version, installed_unix_ms, plan FROM model_updates WHERE study_id = ? ORDER BY step",
      study_id);
  if (!query.ok()) return query.status();
  return detail::QueryAll(*query, [](const Statement& row) -> Result<ModelUpdateRow> {
    return ModelUpdateRow{row.Int(0), row.Int(1), static_cast<int>(row.Int(2)), row.Int(3), row.Text(4)};
  });
}

}  // namespace gaitopt::storage
