// Read-only views of the database as JSON, the one definition of what `gaitopt` prints with --json.
// The server answers control requests with them and the command line builds the same documents from
// the file with --db, so both paths print identical output. The shapes are documented in README.md
// ("JSON output") and are stable: keys may be added, never renamed or removed.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>

#include "gait/status.h"
#include "storage/server_store.h"

namespace gaitopt::query {

// {"studies": [ {name, algorithm, state, budget, completed, issued, failed, abandoned, best_cost, stopped,
// archived}, ... ]}, archived studies only when include_archived.
Result<nlohmann::json> StudyListJson(storage::ServerStore* store, bool include_archived = false);
// {"study": {..., "progress": {...}, "best": trial|null, "config": {...}}}
Result<nlohmann::json> StudyShowJson(storage::ServerStore* store, const std::string& name);
// Which trials `trials` gives: all by default, in issue order.
struct TrialFilter {
  std::string state;     // only trials in this state (issued, completed, failed, abandoned)
  std::string agent_id;  // only this agent's
  std::optional<std::int64_t> since_unix_ms;  // only those issued at or after
  std::string sort = "seq";  // "seq" (issue order) or "cost" (lowest first, trials without a cost last)
  int limit = 0;             // at most this many (the first after sorting); 0 for all
};
// {"study": name, "parameters": [names], "trials": [trial, ...]}
Result<nlohmann::json> TrialsJson(storage::ServerStore* store, const std::string& name,
                                  const TrialFilter& filter = {});
// {"study": name, "best": trial|null}: the completed trial with the lowest cost. A ucl study adds
// "basis": "posterior_mean" and "posterior_best": of the arms with observations, the one with the highest
// posterior mean reward (any arm before the first; UclOptimizer::Recommendation), as in PosteriorJson, with "observed": {"trials", "mean_cost", "mean_specific_resistance"} of its completed
// trials; other studies add "basis": "lowest_cost".
Result<nlohmann::json> BestJson(storage::ServerStore* store, const std::string& name);
// The newest posterior snapshot of a ucl study: {"study", "trial_count", "created_unix_ms", "next_t",
// "quantile", "exploration", "horizon", "arms_total", "pending": [arm], "hyperparameters": {...}, "order": "ucl_reward descending",
// "arms": [arm, ...], "best_mean": arm}, `top` arms (all when top < 0) by UCL index, each {"arm",
// "parameters": {name: value}, "mean_reward", "sd_reward", "ucl_reward", "mean_cost", "observations"}
// in reward units R = -C. Fails for studies of other algorithms and before the first snapshot.
Result<nlohmann::json> PosteriorJson(storage::ServerStore* store, const std::string& name, int top);
// {"agents": [ {id, kind, host, pid, version, state, study, current_trial, connected, first_seen_unix_ms,
// last_seen_unix_ms}, ... ]}
// Only connected agents unless include_gone.
Result<nlohmann::json> AgentsJson(storage::ServerStore* store, bool include_gone = false);
// One trial's stored samples and what its plots need: {"study": name, "parameter_names": [space order],
// "trial": trial, "gait": {frequency_hz, duty, sweep_rad, offset_rad, leg_phase_rad}, "cost_settings":
// {alpha, harmonics, window_hz, settle_s, taper}, "trace": {sample_rate_hz, samples, t_s, z_m, x_m, y_m}}.
// NotFound for an unknown trial or one without a trace (not completed).
Result<nlohmann::json> TraceJson(storage::ServerStore* store, std::int64_t trial_id);
// One trial without its samples (any state): {"study", "parameter_names", "trial", "has_trace"}.
Result<nlohmann::json> TrialOnlyJson(storage::ServerStore* store, std::int64_t trial_id);
// {"study": name|null, "events": [ {id, unix_ms, study_id, trial_id, agent_id, kind, detail}, ... ]}
Result<nlohmann::json> EventsJson(storage::ServerStore* store, const std::string& name);

}  // namespace gaitopt::query
