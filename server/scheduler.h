// The trial scheduler: studies in memory, each with its optimiser and the queue of points to run again,
// over the ServerStore that records every decision before it is announced. It hands out trials with
// leases (deadline = issue time + duration + grace), abandons trials whose lease runs out and hands
// their points out again, and validates and stores results.
//
// Model updates. A study created since schema v6 updates its optimiser's model in the background
// (Optimizer::SetBackgroundModel): after a result the scheduler takes the ModelJob due and submits it to
// the ModelWorker given to UseModelWorker, and PollModelWork installs what it finished, recording the step
// of the study's ask/tell clock at which it did (ServerStore::RecordModelUpdate) so that a replay installs
// it at the same place. Without a worker the job runs at once, inside the call that made it due.
// With a worker, a new study with a prior is also built there (the prior fit): until it is, agents are
// told to wait and gaits cannot be queued or told (Unavailable). Its prior is read and summarised first,
// so a prior that cannot serve is refused by CreateStudy as before. A restart builds studies at once.
//
// A ucl study's posterior is stored as a snapshot (ServerStore::StorePosterior) when the study is created
// and after every result told to its optimiser and every model update installed (at most once per
// snapshot interval, SetSnapshotInterval), for `gaitopt posterior`; the snapshots are a view, never
// an input: a restart rebuilds the optimiser by replay.
//
// It knows nothing of DDS: the service turns wire messages into these calls, which makes the rules
// testable on their own. Single-threaded; times are unix milliseconds passed in by the caller.
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "gait/status.h"
#include "gait/trace.h"
#include "server/model_worker.h"
#include "server/optimizer.h"
#include "study/study.h"
#include "storage/server_store.h"

namespace gaitopt::server {

enum class WorkStatus { kRun, kWait, kStudyComplete, kRefused };

struct WorkDecision {
  WorkStatus status = WorkStatus::kRefused;
  std::string reason;
  std::optional<storage::TrialRow> trial;  // kRun: the trial to run
  const StudyConfig* config = nullptr;     // kRun: its study
};

// A trial result as an agent reported it.

struct ResultDecision {
  bool accepted = false;  // what the agent is told: stop re-sending when true
  bool duplicate = false;
  std::string reason;     // why it was rejected, or a note
  bool study_completed = false;
  // Neither accepted nor rejected: storing it failed for a reason that passes (a full disk, a busy or
  // failing file). The agent keeps the result and sends it again; the trial's lease does not run out
  // meanwhile.
  bool retry_later = false;
  std::optional<double> cost;  // the stored cost of a completed trial (also told again for a duplicate)
};

class Scheduler {
 public:
  // The store must outlive the scheduler.
  explicit Scheduler(storage::ServerStore* store) : store_(store) {}

  // Rebuilds every running study from the database by replaying its trials, and gives issued trials
  // at least their study's grace period from now to deliver.
  Status Load(std::int64_t now_unix_ms);
  // Validates a study file and records the new study.
  Result<storage::StudyRow> CreateStudy(const std::string& study_json, std::int64_t now_unix_ms);
  // An agent's request for trial `request_seq` on `study`. A repeated request gets the same trial.
  // A proposal whose Buehler clock is faster than `limit` allows is not issued: it is stored as a failed
  // trial ("not run: ...", a gait_infeasible event), the optimiser is told it failed (ucl excludes the
  // arm), and the next proposal is taken, up to kMaxInfeasiblePerRequest per request.
  WorkDecision RequestWork(const std::string& agent_id, const std::string& study, std::int64_t request_seq,
                           std::int64_t now_unix_ms, const LegSpeedLimit& limit = {});
  static constexpr int kMaxInfeasiblePerRequest = 256;
  // Validates, scores and stores a result; the optimiser hears of it only after it is stored.
  ResultDecision SubmitResult(const TrialResult& result, std::int64_t now_unix_ms);
  // Abandons every issued trial whose lease has run out; their points go back to the queue.
  // Returns the ids abandoned.
  std::vector<std::int64_t> ExpireLeases(std::int64_t now_unix_ms);

  // Study management, each recorded as an event naming `who` asked. Stop: no new trials are handed out
  // (agents are told to wait), running ones finish; resume undoes it. Archive hides a study from
  // `study list`. Extend raises the budget, and a study completed by its budget runs again. Delete
  // removes a study with its data when no other study uses it as a prior and none of its trials is
  // running. Clone creates `new_name` from a study's config with the dotted keys of `set` replaced.
  Result<storage::StudyRow> StopStudy(const std::string& name, bool stop, const std::string& who,
                                      std::int64_t now_unix_ms);
  Result<storage::StudyRow> ArchiveStudy(const std::string& name, bool archive, const std::string& who,
                                         std::int64_t now_unix_ms);
  Result<storage::StudyRow> ExtendStudy(const std::string& name, int budget, const std::string& who,
                                        std::int64_t now_unix_ms);
  Status DeleteStudy(const std::string& name, const std::string& who, std::int64_t now_unix_ms);
  Result<storage::StudyRow> CloneStudy(const std::string& name, const std::string& new_name,
                                       const nlohmann::json& set, const std::string& who, std::int64_t now_unix_ms);
  // Queues a gait ({"duty": 0.5, ...}, every searched parameter, inside the space, on the grid for ucl
  // and grid studies): the study's next trials run the queued gaits, oldest first, before the optimiser
  // is asked (after points waiting to run again). Their results are told to the optimiser as gaits it
  // did not propose (Optimizer::Observe). Refused for a completed study and when the queue would outrun
  // the budget.
  Result<storage::QueuedGait> EnqueueGait(const std::string& name, const nlohmann::json& gait, const std::string& who,
                                          std::int64_t now_unix_ms);
  // Records a result measured by hand as a completed manual trial (no agent, no trace) and tells the
  // optimiser (Observe). The gait as for EnqueueGait; the cost finite, the speed finite when given.
  Result<storage::TrialRow> TellResult(const std::string& name, const nlohmann::json& gait, double cost,
                                       std::optional<double> speed_mps, const std::string& who,
                                       std::int64_t now_unix_ms);

  // Group commit (storage::ServerStore::Batch): what every RequestWork and SubmitResult between
  // BeginGroup and EndGroup stores is committed together, with one sync, by EndGroup; their decisions
  // may be announced only after it returned Ok. When the commit fails the database holds none of the
  // group's changes: every study the group touched is rebuilt from it (optimiser, retry queue, queued
  // gaits, row) and EndGroup returns the failure, for the caller to tell the agents to try again. Other
  // calls must not be made inside a group.
  void BeginGroup();
  Status EndGroup(std::int64_t now_unix_ms);

  // Runs model jobs on `worker` from now on (null: at once, on the caller's thread). The worker must
  // outlive the scheduler's use of it.
  void UseModelWorker(ModelWorker* worker) { worker_ = worker; }
  // Installs every model update the worker has finished (and stores the study's snapshot after it), then
  // submits the next update due. Returns how many it installed.
  int PollModelWork(std::int64_t now_unix_ms);
  // Snapshots of a running study are stored at most once per `interval_ms` (0, the default: after every
  // change); a change within the interval is stored by FlushSnapshots once it has passed, and a study that
  // completes is stored at once. The service uses kServiceSnapshotIntervalMs: at M = 100 000 arms a
  // snapshot is 3.2 MB written on the loop.
  void SetSnapshotInterval(std::int64_t interval_ms) { snapshot_interval_ms_ = interval_ms; }
  static constexpr std::int64_t kServiceSnapshotIntervalMs = 1000;
  void FlushSnapshots(std::int64_t now_unix_ms);

  // The config of a study loaded or created by this scheduler, or nullptr.
  const StudyConfig* FindConfig(const std::string& study) const;
  // How many points are waiting to be handed out again.
  std::size_t RetryQueueLength(const std::string& study) const;

 private:
  struct StudyRuntime {
    storage::StudyRow row;
    StudyConfig config;
    std::unique_ptr<Optimizer> optimizer;  // null for a completed study until EnsureOptimizer
    std::deque<storage::TrialRow> retry_queue;  // abandoned trials whose point has not been reissued
    std::deque<storage::QueuedGait> queued;     // gaits a person queued, not yet issued
    std::uint64_t generation = 0;  // counts optimiser instances: a model job of an older one is dropped
    bool building = false;         // its optimiser is being built on the model worker
    std::string build_error;       // why that build failed: the study cannot run
    std::int64_t snapshot_at_ms = std::numeric_limits<std::int64_t>::min() / 2;  // its last snapshot's time
    bool snapshot_due = false;     // a newer state waits for the snapshot interval (FlushSnapshots)
  };

  Status Replay(StudyRuntime* runtime, const std::vector<storage::TrialRow>& trials);
  // Installs an optimiser built on the worker (or records why it could not be built).
  void InstallBuilt(StudyRuntime* runtime, ModelWorker::Finished& finished, std::int64_t now_unix_ms);
  // Submits the study's model job now due, if any (or, without a worker, runs and installs it).
  void ScheduleModelWork(StudyRuntime* runtime, std::int64_t now_unix_ms);
  // Records the update's step and installs it; a failure to record drops it (the job is taken again).
  bool InstallModelUpdate(StudyRuntime* runtime, int version, std::unique_ptr<ModelUpdate> update,
                          std::int64_t now_unix_ms);
  // A fresh optimiser and retry queue for the study, replayed from the database (after a point was
  // asked but could not be recorded, so that the optimiser's state stays a function of the database).
  Status Rebuild(StudyRuntime* runtime);
  // Builds and replays the optimiser of a study loaded without one (a completed study); Ok when it has one.
  Status EnsureOptimizer(StudyRuntime* runtime);
  std::unique_ptr<StudyRuntime> NewRuntime(const storage::StudyRow& row, const StudyConfig& config,
                                           std::unique_ptr<Optimizer> optimizer);
  // Stores the optimiser's model snapshot (nothing for optimisers without a model). A failure is logged
  // as an event: the snapshot is a view and the trial is already stored.
  void SnapshotPosterior(StudyRuntime& runtime, std::int64_t now_unix_ms);
  // The prior study's completed trials in `config`'s space order. The prior must be a completed study
  // over the same parameters, so the optimiser built from it is the same on every replay.
  Result<PriorData> LoadPrior(const StudyConfig& config);
  Result<std::unique_ptr<Optimizer>> BuildOptimizer(const StudyConfig& config);
  Result<int> CountOutstanding(const StudyRuntime& runtime, int* completed);
  // Records a proposal beyond the agent's limit as a failed trial and tells its source (RequestWork).
  Status SkipInfeasible(StudyRuntime* runtime, const std::string& agent_id, std::int64_t request_seq,
                        const LegSpeedLimit& limit, const Point& point, storage::TrialSource source,
                        std::optional<std::int64_t> retry_of, std::optional<std::int64_t> queued_id,
                        std::int64_t now_unix_ms);
  WorkDecision Issue(StudyRuntime* runtime, const std::string& agent_id, std::int64_t request_seq, const LegSpeedLimit& limit,
                     std::int64_t now_unix_ms);
  void AbandonEarlierTrials(const StudyRuntime& runtime, const std::string& agent_id, std::int64_t request_seq,
                            std::int64_t now_unix_ms);
  void Abandon(const storage::TrialRow& trial, const std::string& reason, std::int64_t now_unix_ms);
  Status ValidateTrace(const TrialResult& result, const StudyConfig& config) const;
  Status ValidateImu(const ImuTrace& imu, bool expected, const StudyConfig& config) const;
  // A result that could not be stored for a passing reason: told to retry, its lease held.
  ResultDecision Defer(const TrialResult& result, std::int64_t study_id, const std::string& reason,
                       std::int64_t now_unix_ms);
  ResultDecision Reject(const TrialResult& result, std::optional<std::int64_t> study_id, const std::string& reason,
                        std::int64_t now_unix_ms);
  StudyRuntime* Find(const std::string& study);
  // The study by name, or NotFound naming it.
  Result<StudyRuntime*> Require(const std::string& study);
  // The studies whose prior is `study`.
  std::vector<std::string> DependentsOf(const std::string& study) const;
  // Sets the study's "stopped" or "archived" flag with its event; refused, as "already <state_word>" or
  // "not <state_word>", when it has that value.
  Result<storage::StudyRow> SetFlag(const std::string& name, const std::string& flag, bool value,
                                    const std::string& event_kind, const std::string& state_word,
                                    const std::string& who, std::int64_t now_unix_ms);
  // Re-reads the study's row after a change the store made.
  Status Refresh(StudyRuntime* runtime);
  // Reads the study's queued gaits from the store.
  Status LoadQueue(StudyRuntime* runtime);
  // The running study a person adds a gait or result to, with the gait as a point; `verb` prefixes errors.
  Result<std::pair<StudyRuntime*, Point>> GaitOfRunningStudy(const std::string& name, const nlohmann::json& gait,
                                                             const std::string& verb);

  storage::ServerStore* store_;
  ModelWorker* worker_ = nullptr;
  std::int64_t snapshot_interval_ms_ = 0;
  std::uint64_t generations_ = 0;
  std::map<std::string, std::unique_ptr<StudyRuntime>> studies_;
  // Trials whose result arrived but could not be stored yet (retry_later), with when it last arrived:
  // their leases are held while the agent keeps sending it (kDeferredHoldMs after the last copy), so a
  // dead agent's deferred trial still runs out and is handed out again.
  static constexpr std::int64_t kDeferredHoldMs = 120'000;  // twice the agents' longest backoff
  std::map<std::int64_t, std::int64_t> results_waiting_;
  std::unique_ptr<storage::ServerStore::Batch> group_;  // open between BeginGroup and EndGroup
  std::set<std::string> group_studies_;                  // the studies the open group touched
};

}  // namespace gaitopt::server
