#include "storage/outbox.h"

#include <iterator>

#include "storage/detail/schema.h"
#include "storage/detail/sqlite.h"

namespace gaitopt::storage {

using detail::BlobView;
using detail::EncodeDoubles;
using detail::Database;
using detail::Statement;

namespace {

Result<OutcomeKind> ParseOutcome(const std::string& text, std::int64_t trial_id) {
  for (OutcomeKind kind : {OutcomeKind::kCompleted, OutcomeKind::kFailed, OutcomeKind::kAborted})
    if (text == OutcomeKindName(kind)) return kind;
  return Status::Corruption("outbox: trial " + std::to_string(trial_id) + ": stored outcome '" + text +
                            "' is not one gaitopt knows");
}

Result<OutboxEntry> ReadEntry(const Statement& r) {
  OutboxEntry entry;
  entry.trial_id = static_cast<std::uint64_t>(r.Int(0));
  entry.agent_id = r.Text(1);
  entry.study = r.Text(2);
  entry.lease_token = static_cast<std::uint64_t>(r.Int(3));
  Result<OutcomeKind> kind = ParseOutcome(r.Text(4), r.Int(0));
  if (!kind.ok()) return kind.status();
  entry.outcome.kind = *kind;
  entry.outcome.reason = r.Text(5);
  entry.outcome.trace = Trace{r.Double(6), r.Doubles(7), r.Doubles(8), r.Doubles(9), r.Doubles(10)};
  entry.outcome.energy_j = r.OptionalDouble(11);
  entry.outcome.mass_kg = r.Double(12);
  entry.timing_jitter_s = r.Double(13);
  entry.created_unix_ms = r.Int(14);
  entry.sent_count = static_cast<int>(r.Int(15));
  entry.outcome.energy_source = r.Text(16);
  entry.outcome.late_feedback_fraction = r.OptionalDouble(17);
  entry.outcome.height_source = r.Text(18);
  entry.outcome.imu = ImuTrace{r.Double(19), r.Doubles(20), r.Doubles(21)};
  entry.outcome.speed_source = r.Text(22);
  entry.outcome.operator_distance_m = r.OptionalDouble(23);
  return entry;
}

}  // namespace

Outbox::Outbox(std::unique_ptr<Database> db) : db_(std::move(db)) {}
Outbox::~Outbox() = default;

Result<std::unique_ptr<Outbox>> Outbox::Open(const std::string& path) {
  Result<std::unique_ptr<Database>> db = Database::Open(path, OpenMode::kReadWrite);
  if (!db.ok()) return db.status();
  std::unique_ptr<Outbox> outbox(new Outbox(std::move(db).value()));
  if (Status configured = detail::ConfigureConnection(outbox->db_.get(), false); !configured.ok()) return configured;
  Result<int> version = detail::ApplyMigrations(outbox->db_.get(), detail::kOutboxMigrations,
                                                static_cast<int>(std::size(detail::kOutboxMigrations)), false);
  if (!version.ok()) return version.status();
  return outbox;
}

Status Outbox::Put(const OutboxEntry& entry) {
  const Trace& trace = entry.outcome.trace;
  const std::string t = EncodeDoubles(trace.t_s), z = EncodeDoubles(trace.z_m);
  const std::string x = EncodeDoubles(trace.x_m), y = EncodeDoubles(trace.y_m);
  const ImuTrace& imu = entry.outcome.imu;
  const std::string imu_t = EncodeDoubles(imu.t_s), imu_a = EncodeDoubles(imu.accel_z_mps2);
  return db_->Run(
      "INSERT OR IGNORE INTO outbox (trial_id, agent_id, study, lease_token, outcome, reason, sample_rate_hz, t_s, "
      "z_m, x_m, y_m, energy_j, mass_kg, timing_jitter_s, created_unix_ms, energy_source, late_feedback_fraction, "
      "height_source, imu_rate_hz, imu_t_s, imu_accel_z, speed_source, operator_distance_m) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
      entry.trial_id, entry.agent_id, entry.study, entry.lease_token, OutcomeKindName(entry.outcome.kind),
      entry.outcome.reason, trace.sample_rate_hz, BlobView{t.data(), t.size()}, BlobView{z.data(), z.size()},
      BlobView{x.data(), x.size()}, BlobView{y.data(), y.size()}, entry.outcome.energy_j, entry.outcome.mass_kg,
      entry.timing_jitter_s, entry.created_unix_ms, entry.outcome.energy_source, entry.outcome.late_feedback_fraction,
      entry.outcome.height_source, imu.sample_rate_hz, BlobView{imu_t.data(), imu_t.size()},
      BlobView{imu_a.data(), imu_a.size()}, entry.outcome.speed_source, entry.outcome.operator_distance_m);
}

Result<std::vector<OutboxEntry>> Outbox::Pending() {
  Result<Statement*> query = db_->Bound(
      "SELECT trial_id, agent_id, study, lease_token, outcome, reason, sample_rate_hz, t_s, z_m, x_m, y_m, "
      "energy_j, mass_kg, timing_jitter_s, created_unix_ms, sent_count, energy_source, late_feedback_fraction, "
      "height_source, imu_rate_hz, imu_t_s, imu_accel_z, speed_source, operator_distance_m FROM outbox WHERE acked_unix_ms IS NULL "
      "ORDER BY created_unix_ms, trial_id");
  if (!query.ok()) return query.status();
  return detail::QueryAll(*query, ReadEntry);
}

Status Outbox::NoteSent(std::uint64_t trial_id) {
  return db_->Run("UPDATE outbox SET sent_count = sent_count + 1 WHERE trial_id = ?", trial_id);
}

Status Outbox::MarkAcked(std::uint64_t trial_id, bool accepted, const std::string& reason, std::int64_t now_unix_ms) {
  return db_->Run(
      "UPDATE outbox SET acked_unix_ms = ?, accepted = ?, ack_reason = ? WHERE trial_id = ? AND acked_unix_ms IS NULL",
      now_unix_ms, accepted, reason, trial_id);
}

Result<int> Outbox::CountAcked(bool accepted) {
  Result<Statement*> query =
      db_->Bound("SELECT COUNT(*) FROM outbox WHERE acked_unix_ms IS NOT NULL AND accepted = ?", accepted);
  if (!query.ok()) return query.status();
  Result<std::optional<int>> count =
      detail::QueryOne(*query, [](const Statement& row) -> Result<int> { return static_cast<int>(row.Int(0)); });
  if (!count.ok()) return count.status();
  return count->value_or(0);
}

}  // namespace gaitopt::storage
