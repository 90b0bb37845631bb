// The server's database: studies, trials, traces, agents, posteriors and the events audit
// log, behind typed calls. Schema versions are applied as PRAGMA user_version migrations on open; the
// journal is WAL with synchronous=FULL, so a trial state change that returned Ok survives a crash.
//
// One writer: the server process. The command line opens the same file read-only. Not thread-safe:
// one thread uses a ServerStore at a time. Errors are Status values naming the failed operation.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "gait/status.h"
#include "gait/trace.h"
#include "storage/open_mode.h"

namespace gaitopt::storage {

namespace detail {
class Database;
class Transaction;
}

inline constexpr int kSchemaVersion = 12;

enum class TrialState { kIssued, kCompleted, kFailed, kAbandoned };
const char* TrialStateName(TrialState state);  // "issued", "completed", "failed", "abandoned"

// Where a trial's gait came from: the study's optimiser, the queue a person filled (`study enqueue`), or
// a result a person measured and entered (`study tell`, a completed trial without agent or trace).
enum class TrialSource { kOptimizer, kEnqueued, kManual };
const char* TrialSourceName(TrialSource source);  // "optimizer", "enqueued", "manual"

enum class StudyState { kRunning, kCompleted };
const char* StudyStateName(StudyState state);  // "running", "completed"

struct StudyRow {
  std::int64_t id = 0;
  std::string name;
  std::string config_json;  // the validated study file, normalised
  std::string algorithm;
  StudyState state = StudyState::kRunning;
  std::int64_t seed = 0;
  int budget = 0;
  std::int64_t created_unix_ms = 0;
  std::optional<std::int64_t> completed_unix_ms;
  bool stopped = false;   // hands out no new trials (`study stop`); its running trials finish
  bool archived = false;  // hidden from `study list` unless --all (`study archive`)
  // Its optimiser's model is updated off the server's loop, installed at the steps model_updates records
  // (every study created since schema v6); false: inside each tell, as before.
  bool background_models = false;
};

// A model update installed into a study's optimiser: `version` is the number of observations it was
// computed from, `step` the study's ask/tell clock when it was installed (Optimizer::InstallModel).
struct ModelUpdateRow {
  std::int64_t study_id = 0;
  std::int64_t step = 0;
  int version = 0;
  std::int64_t installed_unix_ms = 0;
  std::string plan;  // what a replay needs besides the version (Optimizer's ModelUpdate::Plan), v8
};

struct TrialMetrics {
  double cost = 0.0;
  double speed_mps = 0.0;       // NaN (stored NULL) when not measured: a manual result without a speed
  double harmonic_score = 0.0;  // NaN (stored NULL) for a manual result
  double reward = 0.0;
  double distance_m = 0.0;
  std::optional<double> energy_j;
  std::optional<double> specific_resistance;
  double timing_jitter_s = 0.0;
  std::string energy_source;                    // v10: what energy_j measures (TrialOutcome), "" for none
  std::optional<double> late_feedback_fraction;  // v10: NULL when not measured
  std::string note;  // stored as the completed trial's reason: "" or why its data is suspect
  std::string height_source = "mocap";  // v11: kHeightSources; "imu": the trace has no heights
  std::string speed_source = "mocap";   // v12: kSpeedSources
  std::optional<double> operator_distance_m;  // v12: speed_source "operator": the distance between the marks
};

struct TrialRow {
  std::int64_t id = 0;  // the server-assigned trial id
  std::int64_t study_id = 0;
  int seq = 0;  // 1, 2, ... in issue order within the study
  std::vector<double> parameters;  // in the study's space order
  TrialState state = TrialState::kIssued;
  std::string agent_id;
  std::int64_t request_seq = 0;
  std::uint64_t lease_token = 0;
  std::int64_t deadline_unix_ms = 0;
  std::int64_t issued_unix_ms = 0;
  std::optional<std::int64_t> finished_unix_ms;
  std::optional<std::int64_t> retry_of;  // the abandoned trial whose point this one runs again
  std::int64_t ask_step = 0;             // position in the study's ask/tell history
  std::optional<std::int64_t> tell_step;
  std::string reason;  // why it failed or was abandoned
  std::optional<TrialMetrics> metrics;  // completed trials only
  TrialSource source = TrialSource::kOptimizer;
};

struct NewTrial {
  std::int64_t study_id = 0;
  std::vector<double> parameters;
  std::string agent_id;
  std::int64_t request_seq = 0;
  std::uint64_t lease_token = 0;
  std::int64_t deadline_unix_ms = 0;
  std::int64_t issued_unix_ms = 0;
  std::optional<std::int64_t> retry_of;
  std::vector<std::string> parameter_names;  // the space's, for the event's detail ("duty=0.5 ...")
  TrialSource source = TrialSource::kOptimizer;
  std::optional<std::int64_t> queued_id;  // the queued gait this trial runs, removed from the queue with it
};

// A gait waiting in a study's queue (`study enqueue`): the next trials run these, oldest first.
struct QueuedGait {
  std::int64_t id = 0;
  std::int64_t study_id = 0;
  std::vector<double> parameters;  // in the study's space order
  std::int64_t enqueued_unix_ms = 0;
  std::string requested_by;
};

// A result measured by hand (`study tell`).
struct ToldResult {
  std::int64_t study_id = 0;
  std::vector<double> parameters;
  TrialMetrics metrics;
  std::int64_t now_unix_ms = 0;
  std::vector<std::string> parameter_names;
  std::string who;
};

struct AgentRow {
  std::string id;
  std::string kind;
  std::string host;
  std::int64_t pid = 0;
  std::string version;
  std::string state;
  std::string study;
  std::int64_t current_trial = 0;
  bool connected = false;
  std::int64_t first_seen_unix_ms = 0;
  std::int64_t last_seen_unix_ms = 0;
  // The DDS Security certificate subject the agent runs as and its expiry ("" and 0 when unsecured), and
  // whether the server saw it through an authenticated, access-controlled participant.
  std::string identity;
  std::int64_t identity_expires_unix_ms = 0;
  bool authenticated = false;
};

struct EventRow {
  std::int64_t id = 0;
  std::int64_t unix_ms = 0;
  std::optional<std::int64_t> study_id;
  std::optional<std::int64_t> trial_id;
  std::string agent_id;
  std::string kind;
  std::string detail;
};

// A fit of the simulator's parameters gamma to a physical study's trials (eq. 1 of the paper).
struct CalibrationRow {
  std::int64_t id = 0;
  std::int64_t study_id = 0;
  std::int64_t created_unix_ms = 0;
  std::string gamma_json;  // {"leg_stiffness_n_per_m": ..., ...}
  double sse = 0.0;        // sum of squared cost differences at gamma*
  double rms = 0.0;
  int samples = 0;         // physical trials fitted
  std::string fit_json;    // per-trial simulated vs physical cost, and the grid searched
};

// A snapshot of a study's posterior after `trial_count` observations: its hyper-parameters (JSON) and a
// summary over the grid (optimiser-defined bytes). Only the newest snapshot of a study keeps its bytes;
// older rows keep the hyper-parameters as history.
struct PosteriorRow {
  std::int64_t study_id = 0;
  int trial_count = 0;
  std::string hyperparameters_json;
  std::string snapshot;
  std::int64_t created_unix_ms = 0;
};

class ServerStore {
 public:
  // Opens or creates the database and migrates it to kSchemaVersion. kReadOnly never migrates and
  // fails when the file is missing or its schema is older or newer than this build's.
  static Result<std::unique_ptr<ServerStore>> Open(const std::string& path, OpenMode mode);
  ~ServerStore();
  ServerStore(const ServerStore&) = delete;
  ServerStore& operator=(const ServerStore&) = delete;

  // Studies.
  Result<StudyRow> CreateStudy(const StudyRow& study);  // fails when the name exists
  Result<std::vector<StudyRow>> ListStudies();
  Result<std::optional<StudyRow>> FindStudy(const std::string& name);
  Result<std::optional<StudyRow>> FindStudyById(std::int64_t id);
  // "no study named 'x'", with the names near it ("; did you mean 'y'?"): NotFound for a name not found.
  Status NoStudyNamed(const std::string& name, const std::string& prefix = "");

  // Trials. InsertIssuedTrial records the trial and its lease (and the event) in one transaction,
  // before the assignment is sent.
  Result<TrialRow> InsertIssuedTrial(const NewTrial& trial);
  Result<std::vector<TrialRow>> TrialsOfStudy(std::int64_t study_id);
  // How many of the study's trials are issued (running) and completed: two columns of the study's row
  // that triggers keep (schema v7), so an issue decision reads neither the trials nor counts them.
  struct TrialCounts {
    int issued = 0;
    int completed = 0;
  };
  Result<TrialCounts> CountTrials(std::int64_t study_id);
  Result<std::optional<TrialRow>> FindTrial(std::int64_t trial_id);
  Result<std::optional<TrialRow>> FindTrialForRequest(const std::string& agent_id, std::int64_t request_seq);
  Result<std::vector<TrialRow>> IssuedTrials();  // every study

  // Completes an issued trial: metrics, trace (and, for metrics.height_source "imu", the IMU's
  // acceleration), state, event and (when the budget is reached) the study's state, in one transaction.
  // Returns true when this completion finished the study. Fails, changing nothing, when the trial is not
  // issued.
  Result<bool> CompleteTrial(std::int64_t trial_id, const TrialMetrics& metrics, const Trace& trace,
                             std::int64_t now_unix_ms, const ImuTrace& imu = {});
  // Moves an issued trial to failed or abandoned with the reason, recording the event.
  Status EndTrial(std::int64_t trial_id, TrialState state, const std::string& reason, std::int64_t now_unix_ms);
  // Moves deadlines of the study's issued trials that are earlier than min_deadline_unix_ms up to it
  // (a restarted server gives agents time to deliver what they finished while it was down), once per
  // trial: a trial whose deadline is already past its lease (issue time + lease_ms) was re-graced by an
  // earlier restart and keeps its deadline, so restarts cannot hold a dead agent's trial forever.
  Result<int> ExtendLeases(std::int64_t study_id, std::int64_t min_deadline_unix_ms, std::int64_t lease_ms,
                           std::int64_t now_unix_ms);
  // Marks a running study completed with the reason (e.g. its optimiser has no more points).
  Status FinishStudy(std::int64_t study_id, const std::string& reason, std::int64_t now_unix_ms);
  // The study's stopped or archived flag ("stopped", "archived"), with its event, in one transaction.
  Status SetStudyFlag(std::int64_t study_id, const std::string& flag, bool value, const EventRow& event);
  // A new budget (and the config that states it); a study completed by its budget runs again when the
  // new one is larger than its completed trials. With its event, in one transaction.
  Status ExtendStudy(std::int64_t study_id, int budget, const std::string& config_json, const EventRow& event);
  // Removes the study with its trials, traces, posteriors and calibrations; its events stay in the audit
  // log without the links to what is gone, and `event` records the deletion. One transaction.
  Status DeleteStudy(std::int64_t study_id, const EventRow& event);
  Result<std::optional<Trace>> LoadTrace(std::int64_t trial_id);  // z_m is empty for an IMU trial
  Result<std::optional<ImuTrace>> LoadImuTrace(std::int64_t trial_id);  // an IMU trial's only

  // The queue of gaits to run next, with its event; QueuedGaits lists a study's, oldest first.
  Result<QueuedGait> EnqueueGait(const QueuedGait& gait, const EventRow& event);
  Result<std::vector<QueuedGait>> QueuedGaits(std::int64_t study_id);
  // Records a hand-measured result as a completed manual trial (ask and tell steps taken now, no trace),
  // with its event, completing the study when it reaches the budget, in one transaction. Returns the
  // trial and whether it finished the study.
  Result<std::pair<TrialRow, bool>> InsertToldTrial(const ToldResult& told);

  // Calibrations: the newest one of a study is the one in force.
  Result<CalibrationRow> AddCalibration(const CalibrationRow& calibration);
  Result<std::optional<CalibrationRow>> LatestCalibration(std::int64_t study_id);

  // Posterior snapshots.
  Status StorePosterior(const PosteriorRow& posterior);
  // Records a model update as installed now, at the study's next step of its ask/tell clock; returns the row.
  Result<ModelUpdateRow> RecordModelUpdate(std::int64_t study_id, int version, const std::string& plan,
                                          std::int64_t now_unix_ms);
  // The study's model updates in step order.
  Result<std::vector<ModelUpdateRow>> ModelUpdatesOfStudy(std::int64_t study_id);
  Result<std::optional<PosteriorRow>> LatestPosterior(std::int64_t study_id);

  // Agents and events.
  Status UpsertAgent(const AgentRow& agent);
  Status MarkAgentDisconnected(const std::string& agent_id, std::int64_t now_unix_ms);
  Result<std::vector<AgentRow>> ListAgents();
  Status RecordEvent(const EventRow& event);
  Result<std::vector<EventRow>> Events(std::optional<std::int64_t> study_id);

  // PRAGMA integrity_check: "ok" or the problems it lists.
  Result<std::string> IntegrityCheck();
  // PRAGMA quick_check (the page structure, without the index cross-checks): "ok" or its problems. A
  // read-write Open runs integrity_check on a file up to 64 MiB and quick_check on a larger one, and
  // refuses a damaged file as Corruption.
  Result<std::string> QuickCheck();
  // Caps the file at `pages` pages (PRAGMA max_page_count) on this connection, 0 for SQLite's default:
  // past it every write fails as a full disk does. Returns the cap in force.
  Result<std::int64_t> CapPages(std::int64_t pages);
  // PRAGMA data_version: a number that changes when another connection (the server) commits to the file,
  // for a reader that watches it.
  Result<std::int64_t> DataVersion();
  int schema_version() const { return schema_version_; }

  // Group commit: every change made through the store while a Batch is open is one transaction,
  // committed with one sync by Commit. Each method's own transaction nests inside it as a savepoint, so
  // a method that fails still undoes only its own changes and says so; the others' wait for Commit.
  // Nothing is durable before Commit returns Ok, and a Batch destroyed without it rolls everything
  // back. One at a time. When it cannot begin (begun() fails: another writer holds the file), every
  // method commits on its own, as without a batch.
  class Batch {
   public:
    explicit Batch(ServerStore* store);
    ~Batch();
    Batch(const Batch&) = delete;
    Batch& operator=(const Batch&) = delete;
    const Status& begun() const;
    Status Commit();

   private:
    std::unique_ptr<detail::Transaction> transaction_;
  };

 private:
  explicit ServerStore(std::unique_ptr<detail::Database> db);
  Status InsertEvent(const EventRow& event);
  Result<std::int64_t> NextStep(std::int64_t study_id);
  // Inside a transaction: the trial, which must be issued, and the ask/tell step its ending takes.
  Result<std::pair<TrialRow, std::int64_t>> IssuedTrialForTell(std::int64_t trial_id);
  // Inside a transaction: completes a running study whose completed trials reach its budget, with the
  // event; true when it did.
  Result<bool> CompleteStudyAtBudget(std::int64_t study_id, std::int64_t now_unix_ms);

  // Each group of tables is implemented in its own file: studies.cc, trials.cc, posteriors.cc (posteriors and
  // calibrations), agents.cc (agents and events); server_store.cc opens the file.
  std::unique_ptr<detail::Database> db_;
  int schema_version_ = 0;
};

}  // namespace gaitopt::storage
