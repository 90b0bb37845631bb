// How the server's rows are read from and written to SQL: the column lists, the parameter encoding, and
// decoders that refuse a row they cannot read (an unknown state, parameters that do not parse) as
// Corruption instead of guessing. Internal to storage/.
#pragma once

#include <string>
#include <vector>

#include "storage/detail/sqlite.h"
#include "storage/server_store.h"

namespace gaitopt::storage::detail {

inline constexpr const char* kTrialColumns =
    "id, study_id, seq, parameters_json, state, agent_id, request_seq, lease_token, deadline_unix_ms, "
    "issued_unix_ms, finished_unix_ms, retry_of, ask_step, tell_step, reason, cost, speed_mps, harmonic_score, "
    "reward, distance_m, energy_j, specific_resistance, timing_jitter_s, source, energy_source, "
    "late_feedback_fraction, height_source, speed_source, operator_distance_m";

inline constexpr const char* kStudyColumns =
    "id, name, config_json, algorithm, state, seed, budget, created_unix_ms, completed_unix_ms, stopped, archived, "
    "background_models";

inline constexpr const char* kCalibrationColumns =
    "id, study_id, created_unix_ms, gamma_json, sse, rms, samples, fit_json";

inline constexpr const char* kPosteriorColumns = "study_id, trial_count, hyperparameters_json, snapshot, created_unix_ms";

inline constexpr const char* kAgentColumns =
    "id, kind, host, pid, version, state, study, current_trial, connected, first_seen_unix_ms, last_seen_unix_ms, "
    "identity, identity_expires_unix_ms, authenticated";

inline constexpr const char* kEventColumns = "id, unix_ms, study_id, trial_id, agent_id, kind, detail";

// A point as stored: a JSON array of numbers printed with 17 significant digits (exact round trip).
std::string EncodeParameters(const std::vector<double>& values);
// The inverse of EncodeParameters; Corruption for anything but an array of finite numbers.
Result<std::vector<double>> DecodeParameters(const std::string& text);

Result<TrialRow> ReadTrial(const Statement& row);        // kTrialColumns
Result<StudyRow> ReadStudy(const Statement& row);        // kStudyColumns
Result<CalibrationRow> ReadCalibration(const Statement& row);  // kCalibrationColumns
Result<PosteriorRow> ReadPosterior(const Statement& row);      // kPosteriorColumns
Result<AgentRow> ReadAgent(const Statement& row);        // kAgentColumns
Result<EventRow> ReadEvent(const Statement& row);        // kEventColumns

}  // namespace gaitopt::storage::detail
