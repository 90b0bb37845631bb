#include "storage/detail/rows.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace gaitopt::storage::detail {
namespace {

Result<TrialState> ParseTrialState(const std::string& text, std::int64_t trial_id) {
  for (TrialState state : {TrialState::kIssued, TrialState::kCompleted, TrialState::kFailed, TrialState::kAbandoned})
    if (text == TrialStateName(state)) return state;
  return Status::Corruption("trial " + std::to_string(trial_id) + ": stored state '" + text + "' is not one gaitopt knows");
}

Result<TrialSource> ParseTrialSource(const std::string& text, std::int64_t trial_id) {
  for (TrialSource source : {TrialSource::kOptimizer, TrialSource::kEnqueued, TrialSource::kManual})
    if (text == TrialSourceName(source)) return source;
  return Status::Corruption("trial " + std::to_string(trial_id) + ": stored source '" + text + "' is not one gaitopt knows");
}

}  // namespace

std::string EncodeParameters(const std::vector<double>& values) {
  std::string text = "[";
  char buffer[40];
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::snprintf(buffer, sizeof(buffer), "%.17g", values[i]);
    if (i > 0) text += ",";
    text += buffer;
  }
  return text + "]";
}

Result<std::vector<double>> DecodeParameters(const std::string& text) {
  const auto refuse = [&text] { return Status::Corruption("stored parameters '" + text + "' are not an array of numbers"); };
  std::vector<double> values;
  const char* cursor = text.c_str();
  while (*cursor == ' ') ++cursor;
  if (*cursor++ != '[') return refuse();
  while (*cursor == ' ') ++cursor;
  if (*cursor == ']') return values;
  for (;;) {
    char* end = nullptr;
    const double value = std::strtod(cursor, &end);
    if (end == cursor || !std::isfinite(value)) return refuse();
    values.push_back(value);
    cursor = end;
    while (*cursor == ' ') ++cursor;
    if (*cursor == ']') break;
    if (*cursor++ != ',') return refuse();
  }
  ++cursor;
  while (*cursor == ' ') ++cursor;
  if (*cursor != '\0') return refuse();
  return values;
}

Result<TrialRow> ReadTrial(const Statement& row) {
  TrialRow trial;
  trial.id = row.Int(0);
  trial.study_id = row.Int(1);
  trial.seq = static_cast<int>(row.Int(2));
  Result<std::vector<double>> parameters = DecodeParameters(row.Text(3));
  if (!parameters.ok()) return parameters.status().Prefixed("trial " + std::to_string(trial.id) + ": ");
  trial.parameters = std::move(parameters).value();
  Result<TrialState> state = ParseTrialState(row.Text(4), trial.id);
  if (!state.ok()) return state.status();
  trial.state = *state;
  trial.agent_id = row.Text(5);
  trial.request_seq = row.Int(6);
  trial.lease_token = static_cast<std::uint64_t>(row.Int(7));
  trial.deadline_unix_ms = row.Int(8);
  trial.issued_unix_ms = row.Int(9);
  trial.finished_unix_ms = row.OptionalInt(10);
  trial.retry_of = row.OptionalInt(11);
  trial.ask_step = row.Int(12);
  trial.tell_step = row.OptionalInt(13);
  trial.reason = row.Text(14);
  if (trial.state == TrialState::kCompleted) {
    if (row.IsNull(15) || row.IsNull(18))
      return Status::Corruption("trial " + std::to_string(trial.id) + " is completed but has no stored cost");
    TrialMetrics metrics;
    metrics.cost = row.Double(15);
    // NULL for a result entered by hand without them (`study tell`).
    metrics.speed_mps = row.OptionalDouble(16).value_or(std::numeric_limits<double>::quiet_NaN());
    metrics.harmonic_score = row.OptionalDouble(17).value_or(std::numeric_limits<double>::quiet_NaN());
    metrics.reward = row.Double(18);
    metrics.distance_m = row.OptionalDouble(19).value_or(std::numeric_limits<double>::quiet_NaN());
    metrics.energy_j = row.OptionalDouble(20);
    metrics.specific_resistance = row.OptionalDouble(21);
    metrics.timing_jitter_s = row.OptionalDouble(22).value_or(0.0);
    metrics.energy_source = row.Text(24);
    metrics.late_feedback_fraction = row.OptionalDouble(25);
    metrics.height_source = row.Text(26);
    metrics.speed_source = row.Text(27);
    metrics.operator_distance_m = row.OptionalDouble(28);
    metrics.note = trial.reason;
    trial.metrics = metrics;
  }
  Result<TrialSource> source = ParseTrialSource(row.Text(23), trial.id);
  if (!source.ok()) return source.status();
  trial.source = *source;
  return trial;
}

Result<StudyRow> ReadStudy(const Statement& row) {
  StudyRow study;
  study.id = row.Int(0);
  study.name = row.Text(1);
  study.config_json = row.Text(2);
  study.algorithm = row.Text(3);
  const std::string state = row.Text(4);
  if (state == StudyStateName(StudyState::kCompleted)) {
    study.state = StudyState::kCompleted;
  } else if (state == StudyStateName(StudyState::kRunning)) {
    study.state = StudyState::kRunning;
  } else {
    return Status::Corruption("study '" + study.name + "': stored state '" + state + "' is not one gaitopt knows");
  }
  study.seed = row.Int(5);
  study.budget = static_cast<int>(row.Int(6));
  study.created_unix_ms = row.Int(7);
  study.completed_unix_ms = row.OptionalInt(8);
  study.stopped = row.Int(9) != 0;
  study.archived = row.Int(10) != 0;
  study.background_models = row.Int(11) != 0;
  return study;
}

Result<CalibrationRow> ReadCalibration(const Statement& r) {
  return CalibrationRow{r.Int(0), r.Int(1), r.Int(2), r.Text(3), r.Double(4), r.Double(5), static_cast<int>(r.Int(6)),
                        r.Text(7)};
}

Result<PosteriorRow> ReadPosterior(const Statement& r) {
  return PosteriorRow{r.Int(0), static_cast<int>(r.Int(1)), r.Text(2), r.Blob(3), r.Int(4)};
}

Result<AgentRow> ReadAgent(const Statement& r) {
  return AgentRow{r.Text(0),  r.Text(1), r.Text(2), r.Int(3),  r.Text(4),  r.Text(5),      r.Text(6),
                  r.Int(7),   r.Int(8) != 0, r.Int(9), r.Int(10), r.Text(11), r.Int(12), r.Int(13) != 0};
}

Result<EventRow> ReadEvent(const Statement& r) {
  return EventRow{r.Int(0), r.Int(1), r.OptionalInt(2), r.OptionalInt(3), r.Text(4), r.Text(5), r.Text(6)};
}

}  // namespace gaitopt::storage::detail
