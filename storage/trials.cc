// ServerStore: the trials and traces tables, and the study's ask/tell step counter.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "storage/detail/rows.h"
#include "storage/detail/sqlite.h"
#include "storage/server_store.h"

namespace gaitopt::storage {

using detail::BlobView;
using detail::EncodeDoubles;
using detail::kTrialColumns;
using detail::Statement;
using detail::Transaction;

namespace {

const std::string kSelectTrials = std::string("SELECT ") + kTrialColumns + " FROM trials ";

// "duty=0.5 sweep_rad=1.2": for people, six significant digits (the rows keep them exact).
std::string NamedParameters(const std::vector<double>& parameters, const std::vector<std::string>& names) {
  std::ostringstream text;
  text.precision(6);
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    if (i > 0) text << " ";
    if (i < names.size()) text << names[i];
    else text << "p" << i;
    text << "=" << parameters[i];
  }
  return text.str();
}

}  // namespace

Result<std::int64_t> ServerStore::NextStep(std::int64_t study_id) {
  Result<Statement*> bump =
      db_->Bound("UPDATE studies SET next_step = next_step + 1 WHERE id = ? RETURNING next_step - 1", study_id);
  if (!bump.ok()) return bump.status();
  Result<std::optional<std::int64_t>> step =
      detail::QueryOne(*bump, [](const Statement& row) -> Result<std::int64_t> { return row.Int(0); });
  if (!step.ok()) return step.status();
  if (!step->has_value()) return Status::NotFound("study id " + std::to_string(study_id) + " does not exist");
  return **step;
}

Result<std::pair<TrialRow, std::int64_t>> ServerStore::IssuedTrialForTell(std::int64_t trial_id) {
  Result<std::optional<TrialRow>> trial = FindTrial(trial_id);
  if (!trial.ok()) return trial.status();
  if (!trial->has_value() || (*trial)->state != TrialState::kIssued)
    return Status::FailedPrecondition("trial " + std::to_string(trial_id) + " is not issued");
  Result<std::int64_t> step = NextStep((*trial)->study_id);
  if (!step.ok()) return step.status();
  return std::pair<TrialRow, std::int64_t>(std::move(**trial), *step);
}

Result<TrialRow> ServerStore::InsertIssuedTrial(const NewTrial& trial) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  Result<std::int64_t> step = NextStep(trial.study_id);
  if (!step.ok()) return step.status();
  Result<Statement*> insert = db_->Bound(
      "INSERT INTO trials (study_id, seq, parameters_json, state, agent_id, request_seq, lease_token, "
      "deadline_unix_ms, issued_unix_ms, retry_of, ask_step, source) "
      "VALUES (?1, (SELECT COALESCE(MAX(seq), 0) + 1 FROM trials WHERE study_id = ?1), ?2, 'issued', ?3, ?4, ?5, "
      "?6, ?7, ?8, ?9, ?10) RETURNING id, seq",
      trial.study_id, detail::EncodeParameters(trial.parameters), trial.agent_id, trial.request_seq, trial.lease_token,
      trial.deadline_unix_ms, trial.issued_unix_ms, trial.retry_of, *step, std::string(TrialSourceName(trial.source)));
  if (!insert.ok()) return insert.status();
  Result<std::optional<std::pair<std::int64_t, int>>> inserted =
      detail::QueryOne(*insert, [](const Statement& row) -> Result<std::pair<std::int64_t, int>> {
        return std::pair<std::int64_t, int>(row.Int(0), static_cast<int>(row.Int(1)));
      });
  if (!inserted.ok()) return inserted.status();
  if (!inserted->has_value()) return Status::Internal("inserting a trial returned no id");
  TrialRow issued;
  issued.id = (*inserted)->first;
  issued.seq = (*inserted)->second;
  issued.study_id = trial.study_id;
  issued.parameters = trial.parameters;
  issued.agent_id = trial.agent_id;
  issued.request_seq = trial.request_seq;
  issued.lease_token = trial.lease_token;
  issued.deadline_unix_ms = trial.deadline_unix_ms;
  issued.issued_unix_ms = trial.issued_unix_ms;
  issued.retry_of = trial.retry_of;
  issued.ask_step = *step;
  issued.source = trial.source;
  if (trial.queued_id) {
    if (Status ran = db_->Run("DELETE FROM queued_gaits WHERE id = ? AND study_id = ?", *trial.queued_id, trial.study_id);
        !ran.ok())
      return ran;
    if (db_->Changes() != 1)
      return Status::FailedPrecondition("queued gait " + std::to_string(*trial.queued_id) + " is no longer queued");
  }
  std::string detail = "seq " + std::to_string(issued.seq) + ": " + NamedParameters(trial.parameters, trial.parameter_names);
  if (trial.retry_of) detail += " (retry of trial " + std::to_string(*trial.retry_of) + ")";
  if (trial.source == TrialSource::kEnqueued) detail += " (enqueued)";
  EventRow event{0, trial.issued_unix_ms, trial.study_id, issued.id, trial.agent_id, "trial_issued", detail};
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  return issued;
}

Result<std::vector<TrialRow>> ServerStore::TrialsOfStudy(std::int64_t study_id) {
  Result<Statement*> query = db_->Bound(kSelectTrials + "WHERE study_id = ? ORDER BY seq", study_id);
  if (!query.ok()) return query.status();
  return detail::QueryAll(*query, detail::ReadTrial);
}

Result<ServerStore::TrialCounts> ServerStore::CountTrials(std::int64_t study_id) {
  Result<Statement*> query = db_->Bound(
      "SELECT issued_trials, completed_trials FROM studies WHERE id = ?",
      study_id);
  if (!query.ok()) return query.status();
  Result<std::optional<TrialCounts>> counts = detail::QueryOne(*query, [](const Statement& row) -> Result<TrialCounts> {
    return TrialCounts{static_cast<int>(row.Int(0)), static_cast<int>(row.Int(1))};
  });
  if (!counts.ok()) return counts.status();
  return counts->value_or(TrialCounts{});
}

Result<std::optional<TrialRow>> ServerStore::FindTrial(std::int64_t trial_id) {
  Result<Statement*> query = db_->Bound(kSelectTrials + "WHERE id = ?", trial_id);
  if (!query.ok()) return query.status();
  return detail::QueryOne(*query, detail::ReadTrial);
}

Result<std::optional<TrialRow>> ServerStore::FindTrialForRequest(const std::string& agent_id,
                                                                 std::int64_t request_seq) {
  Result<Statement*> query = db_->Bound(
      kSelectTrials + "WHERE agent_id = ? AND request_seq = ? ORDER BY id DESC LIMIT 1", agent_id, request_seq);
  if (!query.ok()) return query.status();
  return detail::QueryOne(*query, detail::ReadTrial);
}

Result<std::vector<TrialRow>> ServerStore::IssuedTrials() {
  Result<Statement*> query = db_->Bound(kSelectTrials + "WHERE state = 'issued' ORDER BY id");
  if (!query.ok()) return query.status();
  return detail::QueryAll(*query, detail::ReadTrial);
}

Result<bool> ServerStore::CompleteTrial(std::int64_t trial_id, const TrialMetrics& metrics, const Trace& trace,
                                        std::int64_t now_unix_ms, const ImuTrace& imu) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  Result<std::pair<TrialRow, std::int64_t>> told = IssuedTrialForTell(trial_id);
  if (!told.ok()) return told.status();
  const TrialRow& trial = told->first;
  const std::int64_t step = told->second;
  if (Status ran = db_->Run(
          "UPDATE trials SET state = 'completed', finished_unix_ms = ?, tell_step = ?, cost = ?, speed_mps = ?, "
          "harmonic_score = ?, reward = ?, distance_m = ?, energy_j = ?, specific_resistance = ?, timing_jitter_s = ?, "
          "energy_source = ?, late_feedback_fraction = ?, height_source = ?, speed_source = ?, operator_distance_m = ?, "
          "reason = ? WHERE id = ? AND state = 'issued'",
          now_unix_ms, step, metrics.cost, metrics.speed_mps, metrics.harmonic_score, metrics.reward,
          metrics.distance_m, metrics.energy_j, metrics.specific_resistance, metrics.timing_jitter_s,
          metrics.energy_source, metrics.late_feedback_fraction, metrics.height_source, metrics.speed_source,
          metrics.operator_distance_m, metrics.note, trial_id);
      !ran.ok())
    return ran;

  const std::string t_blob = EncodeDoubles(trace.t_s), z_blob = EncodeDoubles(trace.z_m);
  const std::string x_blob = EncodeDoubles(trace.x_m), y_blob = EncodeDoubles(trace.y_m);
  if (Status ran = db_->Run(
          "INSERT INTO traces (trial_id, sample_rate_hz, samples, t_s, z_m, x_m, y_m) VALUES (?, ?, ?, ?, ?, ?, ?)",
          trial_id, trace.sample_rate_hz, static_cast<std::int64_t>(trace.t_s.size()),
          BlobView{t_blob.data(), t_blob.size()}, BlobView{z_blob.data(), z_blob.size()},
          BlobView{x_blob.data(), x_blob.size()}, BlobView{y_blob.data(), y_blob.size()});
      !ran.ok())
    return ran;
  if (metrics.height_source == "imu") {
    const std::string it_blob = EncodeDoubles(imu.t_s), ia_blob = EncodeDoubles(imu.accel_z_mps2);
    if (Status ran = db_->Run(
            "INSERT INTO imu_traces (trial_id, sample_rate_hz, samples, t_s, accel_z_mps2) VALUES (?, ?, ?, ?, ?)",
            trial_id, imu.sample_rate_hz, static_cast<std::int64_t>(imu.t_s.size()),
            BlobView{it_blob.data(), it_blob.size()}, BlobView{ia_blob.data(), ia_blob.size()});
        !ran.ok())
      return ran;
  }

  char detail[160];
  std::snprintf(detail, sizeof(detail), "cost %.6g, speed %.4g m/s, harmonic score %.5g", metrics.cost,
                metrics.speed_mps, metrics.harmonic_score);
  EventRow event{0, now_unix_ms, trial.study_id, trial_id, trial.agent_id, "trial_completed", detail};
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;

  Result<bool> study_completed = CompleteStudyAtBudget(trial.study_id, now_unix_ms);
  if (!study_completed.ok()) return study_completed.status();
  if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  return *study_completed;
}

// Inside a transaction: the study completes with the trial that reaches its budget.
Result<bool> ServerStore::CompleteStudyAtBudget(std::int64_t study_id, std::int64_t now_unix_ms) {
  if (Status ran = db_->Run(
          "UPDATE studies SET state = 'completed', completed_unix_ms = ?1 WHERE id = ?2 AND state = 'running' AND "
          "budget <= completed_trials",
          now_unix_ms, study_id);
      !ran.ok())
    return ran;
  const bool study_completed = db_->Changes() > 0;
  if (study_completed) {
    EventRow done{0, now_unix_ms, study_id, std::nullopt, "", "study_completed", "budget reached"};
    if (Status recorded = InsertEvent(done); !recorded.ok()) return recorded;
  }
  return study_completed;
}

Result<QueuedGait> ServerStore::EnqueueGait(const QueuedGait& gait, const EventRow& event) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  Result<Statement*> insert = db_->Bound(
      "INSERT INTO queued_gaits (study_id, parameters_json, enqueued_unix_ms, requested_by) VALUES (?, ?, ?, ?) "
      "RETURNING id",
      gait.study_id, detail::EncodeParameters(gait.parameters), gait.enqueued_unix_ms, gait.requested_by);
  if (!insert.ok()) return insert.status();
  Result<std::optional<std::int64_t>> id =
      detail::QueryOne(*insert, [](const Statement& row) -> Result<std::int64_t> { return row.Int(0); });
  if (!id.ok()) return id.status();
  if (!id->has_value()) return Status::Internal("queueing a gait returned no id");
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  QueuedGait queued = gait;
  queued.id = **id;
  return queued;
}

Result<std::vector<QueuedGait>> ServerStore::QueuedGaits(std::int64_t study_id) {
  Result<Statement*> query = db_->Bound(
      "SELECT id, study_id, parameters_json, enqueued_unix_ms, requested_by FROM queued_gaits WHERE study_id = ? "
      "ORDER BY id",
      study_id);
  if (!query.ok()) return query.status();
  return detail::QueryAll(*query, [](const Statement& row) -> Result<QueuedGait> {
    Result<std::vector<double>> parameters = detail::DecodeParameters(row.Text(2));
    if (!parameters.ok()) return parameters.status().Prefixed("queued gait " + std::to_string(row.Int(0)) + ": ");
    return QueuedGait{row.Int(0), row.Int(1), std::move(parameters).value(), row.Int(3), row.Text(4)};
  });
}

Result<std::pair<TrialRow, bool>> ServerStore::InsertToldTrial(const ToldResult& told) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  Result<std::int64_t> ask_step = NextStep(told.study_id);
  if (!ask_step.ok()) return ask_step.status();
  Result<std::int64_t> tell_step = NextStep(told.study_id);
  if (!tell_step.ok()) return tell_step.status();
  const TrialMetrics& m = told.metrics;
  Result<Statement*> insert = db_->Bound(
      "INSERT INTO trials (study_id, seq, parameters_json, state, agent_id, request_seq, lease_token, "
      "deadline_unix_ms, issued_unix_ms, finished_unix_ms, ask_step, tell_step, reason, cost, speed_mps, "
      "harmonic_score, reward, distance_m, timing_jitter_s, source) "
      "VALUES (?1, (SELECT COALESCE(MAX(seq), 0) + 1 FROM trials WHERE study_id = ?1), ?2, 'completed', '', 0, 0, "
      "?3, ?3, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, 0, 'manual') RETURNING id",
      told.study_id, detail::EncodeParameters(told.parameters), told.now_unix_ms, *ask_step, *tell_step,
      "measured by hand; entered by " + told.who, m.cost,
      std::isfinite(m.speed_mps) ? std::optional<double>(m.speed_mps) : std::nullopt,
      std::isfinite(m.harmonic_score) ? std::optional<double>(m.harmonic_score) : std::nullopt, m.reward,
      std::isfinite(m.distance_m) ? std::optional<double>(m.distance_m) : std::nullopt);
  if (!insert.ok()) return insert.status();
  Result<std::optional<std::int64_t>> id =
      detail::QueryOne(*insert, [](const Statement& row) -> Result<std::int64_t> { return row.Int(0); });
  if (!id.ok()) return id.status();
  if (!id->has_value()) return Status::Internal("inserting a told result returned no id");
  char cost[64];
  std::snprintf(cost, sizeof(cost), "cost %.6g", m.cost);
  std::string detail = NamedParameters(told.parameters, told.parameter_names) + ": " + cost;
  if (std::isfinite(m.speed_mps)) {
    char speed[64];
    std::snprintf(speed, sizeof(speed), ", speed %.4g m/s", m.speed_mps);
    detail += speed;
  }
  EventRow event{0, told.now_unix_ms, told.study_id, **id, "", "result_told", detail + "; by " + told.who};
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  Result<bool> study_completed = CompleteStudyAtBudget(told.study_id, told.now_unix_ms);
  if (!study_completed.ok()) return study_completed.status();
  Result<std::optional<TrialRow>> trial = FindTrial(**id);
  if (!trial.ok()) return trial.status();
  if (!trial->has_value()) return Status::Internal("the told trial vanished");
  if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  return std::pair<TrialRow, bool>(std::move(**trial), *study_completed);
}

Status ServerStore::EndTrial(std::int64_t trial_id, TrialState state, const std::string& reason,
                             std::int64_t now_unix_ms) {
  if (state != TrialState::kFailed && state != TrialState::kAbandoned)
    return Status::Internal("EndTrial takes failed or abandoned");
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  Result<std::pair<TrialRow, std::int64_t>> told = IssuedTrialForTell(trial_id);
  if (!told.ok()) return told.status();
  const TrialRow& trial = told->first;
  const std::int64_t step = told->second;
  if (Status ran = db_->Run(
          "UPDATE trials SET state = ?, reason = ?, finished_unix_ms = ?, tell_step = ? WHERE id = ? AND state = 'issued'",
          TrialStateName(state), reason, now_unix_ms, step, trial_id);
      !ran.ok())
    return ran;
  EventRow event{0, now_unix_ms, trial.study_id, trial_id, trial.agent_id,
                 std::string("trial_") + TrialStateName(state), reason};
  if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  return transaction.Commit();
}

Result<int> ServerStore::ExtendLeases(std::int64_t study_id, std::int64_t min_deadline_unix_ms,
                                      std::int64_t lease_ms, std::int64_t now_unix_ms) {
  Transaction transaction(db_.get());
  if (!transaction.begun().ok()) return transaction.begun();
  if (Status ran = db_->Run(
          "UPDATE trials SET deadline_unix_ms = ?1 WHERE study_id = ?2 AND state = 'issued' AND deadline_unix_ms < ?1 "
          "AND deadline_unix_ms <= issued_unix_ms + ?3",
          min_deadline_unix_ms, study_id, lease_ms);
      !ran.ok())
    return ran;
  const int extended = db_->Changes();
  if (extended > 0) {
    EventRow event{0, now_unix_ms, study_id, std::nullopt, "", "leases_extended",
                   std::to_string(extended) + " issued trial leases moved to the restart grace deadline"};
    if (Status recorded = InsertEvent(event); !recorded.ok()) return recorded;
  }
  if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  return extended;
}

Result<std::optional<Trace>> ServerStore::LoadTrace(std::int64_t trial_id) {
  Result<Statement*> query =
      db_->Bound("SELECT sample_rate_hz, t_s, z_m, x_m, y_m FROM traces WHERE trial_id = ?", trial_id);
  if (!query.ok()) return query.status();
  return detail::QueryOne(*query, [trial_id](const Statement& row) -> Result<Trace> {
    Trace trace{row.Double(0), row.Doubles(1), row.Doubles(2), row.Doubles(3), row.Doubles(4)};
    // An IMU trial's trace has no heights, and one without motion capture no track either.
    const bool tracked = !trace.x_m.empty() || !trace.y_m.empty();
    if ((!trace.z_m.empty() && trace.z_m.size() != trace.t_s.size()) ||
        (tracked && (trace.x_m.size() != trace.t_s.size() || trace.y_m.size() != trace.t_s.size())))
      return Status::Corruption("trial " + std::to_string(trial_id) + ": its stored trace vectors differ in length");
    return trace;
  });
}

Result<std::optional<ImuTrace>> ServerStore::LoadImuTrace(std::int64_t trial_id) {
  Result<Statement*> query =
      db_->Bound("SELECT sample_rate_hz, t_s, accel_z_mps2 FROM imu_traces WHERE trial_id = ?", trial_id);
  if (!query.ok()) return query.status();
  return detail::QueryOne(*query, [trial_id](const Statement& row) -> Result<ImuTrace> {
    ImuTrace imu{row.Double(0), row.Doubles(1), row.Doubles(2)};
    if (imu.t_s.size() != imu.accel_z_mps2.size())
      return Status::Corruption("trial " + std::to_string(trial_id) + ": its stored IMU vectors differ in length");
    return imu;
  });
}

}  // namespace gaitopt::storage
