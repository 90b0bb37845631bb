#include "server/scheduler.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "gait/cost.h"
#include "gait/did_you_mean.h"
#include "server/ucl_model.h"

namespace gaitopt::server {
namespace {

// The version of the "job" that builds a study's optimiser on the worker (a prior fit), and its result.
constexpr int kBuildVersion = -1;
struct BuiltOptimizer : ModelUpdate {
  Result<std::unique_ptr<Optimizer>> optimizer = Status::Internal("not built");
};

// A storage failure that passes (full disk, I/O error, busy file), as against one that will not.
bool IsPassing(StatusCode code) { return code == StatusCode::kIOError || code == StatusCode::kUnavailable; }

// What a study file given for a taken name changes in the stored study, by the paths of the normalised
// config (nlohmann's RFC 6902 diff): "budget: 5 stored, 7 given; trial.duration_s: ...", at most four.
std::string Differences(const std::string& stored_json, const std::string& given_json) {
  const nlohmann::json stored = nlohmann::json::parse(stored_json, nullptr, false);
  const nlohmann::json given = nlohmann::json::parse(given_json, nullptr, false);
  if (stored.is_discarded() || given.is_discarded()) return "the stored configuration does not parse";
  std::string text;
  int listed = 0;
  for (const nlohmann::json& op : nlohmann::json::diff(stored, given)) {
    if (++listed > 4) return text + "; and more";
    std::string path = op.at("path").get<std::string>().substr(1);
    std::replace(path.begin(), path.end(), '/', '.');
    const nlohmann::json::json_pointer pointer(op.at("path").get<std::string>());
    const std::string was = stored.contains(pointer) ? stored.at(pointer).dump() : "absent";
    const std::string now = given.contains(pointer) ? given.at(pointer).dump() : "absent";
    text += (text.empty() ? "" : "; ") + path + ": " + was + " stored, " + now + " given";
  }
  return text;
}


using storage::TrialRow;
using storage::TrialState;

std::uint64_t NewLeaseToken() {
  static std::random_device device;
  static std::mt19937_64 generator((static_cast<std::uint64_t>(device()) << 32) ^ device());
  std::uint64_t token = 0;
  while (token == 0) token = generator();
  return token;
}

Status CheckFinite(const std::vector<double>& values, const char* name) {
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      return Status::InvalidArgument(std::string("trace ") + name + "[" + std::to_string(i) + "] is not finite");
  return Status::Ok();
}

}  // namespace

Scheduler::StudyRuntime* Scheduler::Find(const std::string& study) {
  auto found = studies_.find(study);
  return found == studies_.end() ? nullptr : found->second.get();
}

const StudyConfig* Scheduler::FindConfig(const std::string& study) const {
  auto found = studies_.find(study);
  return found == studies_.end() ? nullptr : &found->second->config;
}

std::size_t Scheduler::RetryQueueLength(const std::string& study) const {
  auto found = studies_.find(study);
  return found == studies_.end() ? 0 : found->second->retry_queue.size();
}

Status Scheduler::Load(std::int64_t now_unix_ms) {
  Result<std::vector<storage::StudyRow>> rows = store_->ListStudies();
  if (!rows.ok()) return rows.status();
  for (const storage::StudyRow& row : *rows) {
    Result<StudyConfig> config = ParseStudy(row.config_json);
    if (!config.ok()) return Status::Corruption("stored study '" + row.name + "' no longer parses: " + config.message());
    if (row.state == storage::StudyState::kCompleted) {
      // A completed study needs its optimiser only if a late result still arrives: it is built then
      // (EnsureOptimizer), so a database of many finished ucl studies does not refit their priors at start.
      studies_[row.name] = NewRuntime(row, *config, nullptr);
      continue;
    }
    Result<std::unique_ptr<Optimizer>> optimizer = BuildOptimizer(*config);
    if (!optimizer.ok()) return Status::InvalidArgument("study '" + row.name + "': " + optimizer.message());
    std::unique_ptr<StudyRuntime> runtime = NewRuntime(row, *config, std::move(optimizer).value());
    Result<std::vector<TrialRow>> trials = store_->TrialsOfStudy(row.id);
    if (!trials.ok()) return trials.status();
    if (Status replayed = Replay(runtime.get(), *trials); !replayed.ok()) return replayed;
    if (Status queued = LoadQueue(runtime.get()); !queued.ok()) return queued;
    // An update due when the server stopped (computed, or not yet, but never installed) is made again.
    ScheduleModelWork(runtime.get(), now_unix_ms);
    const auto grace_ms = static_cast<std::int64_t>(config->trial.lease_grace_s * 1000.0);
    const auto lease_ms =
        static_cast<std::int64_t>((config->trial.duration_s + config->trial.lease_grace_s) * 1000.0);
    if (row.state == storage::StudyState::kRunning) {
      Result<int> extended = store_->ExtendLeases(row.id, now_unix_ms + grace_ms, lease_ms, now_unix_ms);
      if (!extended.ok()) return extended.status();
    }
    studies_[row.name] = std::move(runtime);
  }
  return Status::Ok();
}

// Replays asks and tells in the order they happened (ask_step / tell_step share one study clock), so
// an adaptive optimiser ends in the state it had before the restart.
Status Scheduler::Replay(StudyRuntime* runtime, const std::vector<TrialRow>& trials) {
  struct Step {
    std::int64_t at;
    bool is_ask;
    const TrialRow* trial;  // null for a model update
    int model_version;
    const std::string* plan;  // a model update's
  };
  std::vector<Step> steps;
  std::vector<std::int64_t> retried;
  for (const TrialRow& trial : trials) {
    if (!trial.retry_of) steps.push_back({trial.ask_step, true, &trial, 0, nullptr});
    if (trial.retry_of) retried.push_back(*trial.retry_of);
    if (trial.tell_step) steps.push_back({*trial.tell_step, false, &trial, 0, nullptr});
  }
  std::vector<storage::ModelUpdateRow> updates;  // the steps point into it
  if (runtime->row.background_models) {
    Result<std::vector<storage::ModelUpdateRow>> stored = store_->ModelUpdatesOfStudy(runtime->row.id);
    if (!stored.ok()) return stored.status();
    updates = std::move(stored).value();
    for (const storage::ModelUpdateRow& update : updates)
      steps.push_back({update.step, false, nullptr, update.version, &update.plan});
  }
  std::sort(steps.begin(), steps.end(), [](const Step& a, const Step& b) { return a.at < b.at; });
  for (const Step& step : steps) {
    if (step.trial == nullptr) {
      runtime->optimizer->ReplayModelUpdate(step.model_version, *step.plan);
      continue;
    }
    const TrialRow& trial = *step.trial;
    const bool proposed = trial.source == storage::TrialSource::kOptimizer;
    if (step.is_ask && !proposed) continue;  // a queued or hand-entered gait was never asked
    if (step.is_ask) {
      std::optional<Point> point = runtime->optimizer->Ask();
      if (!point || *point != trial.parameters) {
        storage::EventRow event{0, trial.issued_unix_ms, runtime->row.id, trial.id, "", "replay_mismatch",
                                "the optimiser proposed a different point on replay; the stored one is kept"};
        (void)store_->RecordEvent(event);
      }
    } else if (trial.state == TrialState::kCompleted) {
      if (proposed) runtime->optimizer->Tell(trial.parameters, trial.metrics->cost);
      else runtime->optimizer->Observe(trial.parameters, trial.metrics->cost);
    } else if (trial.state == TrialState::kFailed) {
      if (proposed) runtime->optimizer->TellFailed(trial.parameters);
    } else if (trial.state == TrialState::kAbandoned &&
               std::find(retried.begin(), retried.end(), trial.id) == retried.end()) {
      runtime->retry_queue.push_back(trial);
    }
  }
  return Status::Ok();
}

std::unique_ptr<Scheduler::StudyRuntime> Scheduler::NewRuntime(const storage::StudyRow& row, const StudyConfig& config,
                                                               std::unique_ptr<Optimizer> optimizer) {
  if (optimizer) optimizer->SetBackgroundModel(row.background_models);
  auto runtime = std::make_unique<StudyRuntime>(StudyRuntime{row, config, std::move(optimizer), {}, {}, ++generations_, false, "",
                                                                std::numeric_limits<std::int64_t>::min() / 2, false});
  return runtime;
}

Status Scheduler::Rebuild(StudyRuntime* runtime) {
  Result<std::unique_ptr<Optimizer>> optimizer = BuildOptimizer(runtime->config);
  if (!optimizer.ok()) return optimizer.status();
  Result<std::vector<TrialRow>> trials = store_->TrialsOfStudy(runtime->row.id);
  if (!trials.ok()) return trials.status();
  std::unique_ptr<StudyRuntime> fresh = NewRuntime(runtime->row, runtime->config, std::move(optimizer).value());
  if (Status replayed = Replay(fresh.get(), *trials); !replayed.ok()) return replayed;
  runtime->optimizer = std::move(fresh->optimizer);
  runtime->retry_queue = std::move(fresh->retry_queue);
  runtime->generation = fresh->generation;
  return LoadQueue(runtime);
}

Status Scheduler::LoadQueue(StudyRuntime* runtime) {
  Result<std::vector<storage::QueuedGait>> queued = store_->QueuedGaits(runtime->row.id);
  if (!queued.ok()) return queued.status();
  runtime->queued.assign(queued->begin(), queued->end());
  return Status::Ok();
}

Status Scheduler::EnsureOptimizer(StudyRuntime* runtime) {
  if (runtime->building)
    return Status::Unavailable("study '" + runtime->row.name + "' is still fitting its prior; try again in a moment");
  if (!runtime->build_error.empty())
    return Status::FailedPrecondition("study '" + runtime->row.name + "' has no model: " + runtime->build_error);
  return runtime->optimizer ? Status::Ok() : Rebuild(runtime);
}

void Scheduler::ScheduleModelWork(StudyRuntime* runtime, std::int64_t now_unix_ms) {
  if (!runtime->optimizer) return;
  std::optional<ModelJob> job = runtime->optimizer->TakeModelJob();
  if (!job) return;
  if (worker_ != nullptr) return worker_->Submit(runtime->row.id, runtime->generation, std::move(*job));
  (void)InstallModelUpdate(runtime, job->version, job->work(), now_unix_ms);
}

bool Scheduler::InstallModelUpdate(StudyRuntime* runtime, int version, std::unique_ptr<ModelUpdate> update,
                                   std::int64_t now_unix_ms) {
  Result<storage::ModelUpdateRow> recorded =
      store_->RecordModelUpdate(runtime->row.id, version, update ? update->Plan() : std::string(), now_unix_ms);
  if (!recorded.ok()) {
    runtime->optimizer->DropModelJob();
    storage::EventRow event{0, now_unix_ms, runtime->row.id, std::nullopt, "", "model_update_not_recorded",
                            "the model update after " + std::to_string(version) +
                                " observations was not installed: " + recorded.message()};
    (void)store_->RecordEvent(event);
    return false;
  }
  runtime->optimizer->InstallModel(version, std::move(update));
  return true;
}

int Scheduler::PollModelWork(std::int64_t now_unix_ms) {
  if (worker_ == nullptr) return 0;
  int installed = 0;
  for (ModelWorker::Finished& finished : worker_->TakeFinished()) {
    StudyRuntime* runtime = nullptr;
    for (auto& [name, study] : studies_)
      if (study->row.id == finished.study_id) runtime = study.get();
    // A study deleted, or an optimiser rebuilt since (its own jobs are its own), drops the result.
    if (runtime == nullptr || runtime->generation != finished.generation) continue;
    if (finished.version == kBuildVersion) {
      InstallBuilt(runtime, finished, now_unix_ms);
      ++installed;
      continue;
    }
    if (!runtime->optimizer) continue;
    if (!finished.update) {
      runtime->optimizer->DropModelJob();
      storage::EventRow event{0, now_unix_ms, runtime->row.id, std::nullopt, "", "model_update_failed",
                              "the model update after " + std::to_string(finished.version) +
                                  " observations failed: " + finished.error};
      (void)store_->RecordEvent(event);
      continue;
    }
    if (InstallModelUpdate(runtime, finished.version, std::move(finished.update), now_unix_ms)) {
      ++installed;
      SnapshotPosterior(*runtime, now_unix_ms);
    }
    ScheduleModelWork(runtime, now_unix_ms);
  }
  return installed;
}

void Scheduler::InstallBuilt(StudyRuntime* runtime, ModelWorker::Finished& finished, std::int64_t now_unix_ms) {
  runtime->building = false;
  auto* built = dynamic_cast<BuiltOptimizer*>(finished.update.get());
  std::string error = finished.error;
  if (built != nullptr && built->optimizer.ok()) {
    runtime->optimizer = std::move(built->optimizer).value();
    runtime->optimizer->SetBackgroundModel(runtime->row.background_models);
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%.2f", finished.seconds);
    (void)store_->RecordEvent({0, now_unix_ms, runtime->row.id, std::nullopt, "", "model_built",
                               std::string("the prior was fitted in ") + seconds + " s; trials can start"});
    SnapshotPosterior(*runtime, now_unix_ms);
    return;
  }
  if (built != nullptr) error = built->optimizer.message();
  runtime->build_error = error.empty() ? "the build failed" : error;
  (void)store_->RecordEvent({0, now_unix_ms, runtime->row.id, std::nullopt, "", "model_build_failed", runtime->build_error});
}

void Scheduler::FlushSnapshots(std::int64_t now_unix_ms) {
  for (auto& [name, runtime] : studies_)
    if (runtime->snapshot_due && now_unix_ms - runtime->snapshot_at_ms >= snapshot_interval_ms_)
      SnapshotPosterior(*runtime, now_unix_ms);
}

void Scheduler::SnapshotPosterior(StudyRuntime& runtime, std::int64_t now_unix_ms) {
  if (!runtime.optimizer) return;
  if (runtime.row.state != storage::StudyState::kCompleted && snapshot_interval_ms_ > 0 &&
      now_unix_ms - runtime.snapshot_at_ms < snapshot_interval_ms_) {
    runtime.snapshot_due = true;  // FlushSnapshots stores it once the interval has passed
    return;
  }
  runtime.snapshot_at_ms = now_unix_ms;
  runtime.snapshot_due = false;
  std::optional<ModelSnapshot> snapshot = runtime.optimizer->Snapshot();
  if (!snapshot) return;
  storage::PosteriorRow row{runtime.row.id, snapshot->observation_count, std::move(snapshot->hyperparameters_json),
                            std::move(snapshot->data), now_unix_ms};
  if (Status stored = store_->StorePosterior(row); !stored.ok()) {
    storage::EventRow event{0, now_unix_ms, runtime.row.id, std::nullopt, "", "posterior_not_stored", stored.message()};
    (void)store_->RecordEvent(event);
  }
}

Result<PriorData> Scheduler::LoadPrior(const StudyConfig& config) {
  PriorData prior;
  if (!config.prior_study) return prior;
  const std::string where = "study file: prior.study: ";
  Result<std::optional<storage::StudyRow>> row = store_->FindStudy(*config.prior_study);
  if (!row.ok()) return row.status();
  if (!row->has_value()) return store_->NoStudyNamed(*config.prior_study, where);
  if ((*row)->state != storage::StudyState::kCompleted)
    return Status::FailedPrecondition(where + "study '" + *config.prior_study + "' is still running; a prior must be complete");
  Result<StudyConfig> prior_config = ParseStudy((*row)->config_json);
  if (!prior_config.ok()) return prior_config.status();
  // Map the prior's parameters onto this study's space by name.
  std::vector<std::size_t> index;
  const std::vector<std::string> names = prior_config->ParameterNames();
  for (const std::string& name : config.ParameterNames()) {
    auto found = std::find(names.begin(), names.end(), name);
    if (found == names.end() || names.size() != config.space.size())
      return Status::FailedPrecondition(where + "study '" + *config.prior_study + "' searches other parameters than this one");
    index.push_back(static_cast<std::size_t>(found - names.begin()));
  }
  Result<std::vector<TrialRow>> trials = store_->TrialsOfStudy((*row)->id);
  if (!trials.ok()) return trials.status();
  for (const TrialRow& trial : *trials) {
    if (trial.state != TrialState::kCompleted) continue;
    PriorObservation observation;
    for (std::size_t i : index) observation.point.push_back(trial.parameters[i]);
    observation.cost = trial.metrics->cost;
    prior.push_back(std::move(observation));
  }
  return prior;
}

Result<std::unique_ptr<Optimizer>> Scheduler::BuildOptimizer(const StudyConfig& config) {
  Result<PriorData> prior = LoadPrior(config);
  if (!prior.ok()) return prior.status();
  return MakeOptimizer(config, *prior);
}

Result<storage::StudyRow> Scheduler::CreateStudy(const std::string& study_json, std::int64_t now_unix_ms) {
  Result<StudyConfig> config = ParseStudy(study_json);
  if (!config.ok()) return config.status();
  // The same file created again (a retry after a reply that was lost, e.g. to a server restart) finds the
  // study it made and gets the same answer; another study under a taken name is refused.
  Result<std::optional<storage::StudyRow>> existing = store_->FindStudy(config->name);
  if (!existing.ok()) return existing.status();
  if (existing->has_value()) {
    if ((*existing)->config_json == StudyToJson(*config)) return **existing;
    return Status::AlreadyExists("a study named '" + config->name + "' already exists with another configuration (" +
                                 Differences((*existing)->config_json, StudyToJson(*config)) + ")");
  }
  Result<PriorData> prior = LoadPrior(*config);
  if (!prior.ok()) return prior.status();
  // A prior means a fit: on the worker, once the prior is known to be usable.
  const bool build_later = worker_ != nullptr && !prior->empty() && config->algorithm == "ucl";
  std::unique_ptr<Optimizer> built;
  if (build_later) {
    if (Result<PriorSummary> usable = SummarisePrior(*prior, ArmGrid(config->space)); !usable.ok())
      return usable.status();
  } else {
    Result<std::unique_ptr<Optimizer>> optimizer = MakeOptimizer(*config, *prior);
    if (!optimizer.ok()) return optimizer.status();
    built = std::move(optimizer).value();
  }
  storage::StudyRow row;
  row.name = config->name;
  row.config_json = StudyToJson(*config);
  row.algorithm = config->algorithm;
  row.seed = static_cast<std::int64_t>(config->seed);
  row.budget = config->budget;
  row.created_unix_ms = now_unix_ms;
  Result<storage::StudyRow> created = store_->CreateStudy(row);
  if (!created.ok()) return created.status();
  StudyRuntime* runtime = (studies_[row.name] = NewRuntime(*created, *config, std::move(built))).get();
  if (!build_later) {
    SnapshotPosterior(*runtime, now_unix_ms);
    return created;
  }
  runtime->building = true;
  auto inputs = std::make_shared<const std::pair<StudyConfig, PriorData>>(*config, std::move(prior).value());
  worker_->Submit(created->id, runtime->generation,
                  {kBuildVersion, [inputs]() -> std::unique_ptr<ModelUpdate> {
                     auto result = std::make_unique<BuiltOptimizer>();
                     result->optimizer = MakeOptimizer(inputs->first, inputs->second);
                     return result;
                   }});
  return created;
}

Result<int> Scheduler::CountOutstanding(const StudyRuntime& runtime, int* completed) {
  Result<storage::ServerStore::TrialCounts> counts = store_->CountTrials(runtime.row.id);
  if (!counts.ok()) return counts.status();
  *completed = counts->completed;
  return counts->issued;
}

void Scheduler::BeginGroup() {
  group_studies_.clear();
  group_ = std::make_unique<storage::ServerStore::Batch>(store_);
  // Without the batch (another writer holds the file) every call commits its own changes, as outside one.
  if (!group_->begun().ok()) group_.reset();
}

Status Scheduler::EndGroup(std::int64_t now_unix_ms) {
  if (!group_) return Status::Ok();
  Status committed = group_->Commit();
  group_.reset();  // rolls back what a failed commit left
  if (committed.ok()) return committed;
  for (const std::string& name : group_studies_) {
    StudyRuntime* runtime = Find(name);
    if (runtime == nullptr || runtime->building) continue;
    Status rebuilt = Refresh(runtime);
    if (rebuilt.ok()) rebuilt = Rebuild(runtime);
    // A study that cannot be read back now is rebuilt by the next call that needs its optimiser.
    if (!rebuilt.ok()) runtime->optimizer.reset();
    else ScheduleModelWork(runtime, now_unix_ms);
  }
  storage::EventRow event{0, now_unix_ms, std::nullopt, std::nullopt, "", "group_commit_failed",
                          "nothing of " + std::to_string(group_studies_.size()) +
                              " studies' last changes was stored; agents were told to try again: " + committed.message()};
  (void)store_->RecordEvent(event);
  return committed;
}

WorkDecision Scheduler::RequestWork(const std::string& agent_id, const std::string& study, std::int64_t request_seq,
                                    std::int64_t now_unix_ms, const LegSpeedLimit& limit) {
  WorkDecision decision;
  StudyRuntime* runtime = Find(study);
  if (runtime == nullptr) {
    decision.reason = store_->NoStudyNamed(study).message();
    return decision;
  }
  if (group_) group_studies_.insert(runtime->row.name);
  Result<std::optional<TrialRow>> earlier = store_->FindTrialForRequest(agent_id, request_seq);
  if (!earlier.ok()) {
    decision.reason = earlier.message();
    return decision;
  }
  if (earlier->has_value() && (*earlier)->study_id == runtime->row.id && (*earlier)->state == TrialState::kIssued) {
    // The agent did not hear the first answer: send the same trial again (while it is still its to run).
    decision.status = WorkStatus::kRun;
    decision.trial = **earlier;
    decision.config = &runtime->config;
    return decision;
  }
  AbandonEarlierTrials(*runtime, agent_id, request_seq, now_unix_ms);
  return Issue(runtime, agent_id, request_seq, limit, now_unix_ms);
}

// An agent asking for new work has given up on any trial it still holds (it was restarted, or its
// operator skipped the trial): that trial is abandoned now rather than when its lease runs out.
void Scheduler::AbandonEarlierTrials(const StudyRuntime& runtime, const std::string& agent_id,
                                     std::int64_t request_seq, std::int64_t now_unix_ms) {
  Result<std::vector<TrialRow>> issued = store_->IssuedTrials();
  if (!issued.ok()) return;
  for (const TrialRow& trial : *issued)
    if (trial.study_id == runtime.row.id && trial.agent_id == agent_id && trial.request_seq < request_seq)
      Abandon(trial, "agent " + agent_id + " asked for new work without returning this trial", now_unix_ms);
}

WorkDecision Scheduler::Issue(StudyRuntime* runtime, const std::string& agent_id, std::int64_t request_seq,
                              const LegSpeedLimit& limit, std::int64_t now_unix_ms) {
  WorkDecision decision;
  if (runtime->row.state == storage::StudyState::kCompleted) {
    decision.status = WorkStatus::kStudyComplete;
    decision.reason = "study '" + runtime->row.name + "' is complete";
    return decision;
  }
  if (runtime->building) {
    decision.status = WorkStatus::kWait;
    decision.reason = "study '" + runtime->row.name + "' is fitting its prior; trials start when it is done";
    return decision;
  }
  if (!runtime->build_error.empty()) {
    decision.reason = "study '" + runtime->row.name + "' has no model: " + runtime->build_error;
    return decision;
  }
  if (runtime->row.stopped) {
    decision.status = WorkStatus::kWait;
    decision.reason = "study '" + runtime->row.name + "' is stopped (gaitopt study resume " + runtime->row.name + ")";
    return decision;
  }
  int completed = 0;
  Result<int> outstanding = CountOutstanding(*runtime, &completed);
  if (!outstanding.ok()) {
    decision.reason = outstanding.message();
    return decision;
  }
  if (completed + *outstanding >= runtime->config.budget) {
    decision.status = WorkStatus::kWait;
    decision.reason = "the rest of the budget is running on other agents";
    return decision;
  }
  std::optional<Point> point;
  std::optional<std::int64_t> retry_of, queued_id;
  storage::TrialSource source = storage::TrialSource::kOptimizer;
  for (int infeasible = 0;; ++infeasible) {
    point.reset();
    retry_of.reset();
    queued_id.reset();
    source = storage::TrialSource::kOptimizer;
    if (!runtime->retry_queue.empty()) {
      point = runtime->retry_queue.front().parameters;
      retry_of = runtime->retry_queue.front().id;
      source = runtime->retry_queue.front().source;
    } else if (!runtime->queued.empty()) {
      point = runtime->queued.front().parameters;
      queued_id = runtime->queued.front().id;
      source = storage::TrialSource::kEnqueued;
    } else {
      point = runtime->optimizer->Ask();
    }
    if (!point || limit.Allows(runtime->config.GaitAt(*point))) break;
    if (Status skipped = SkipInfeasible(runtime, agent_id, request_seq, limit, *point, source, retry_of, queued_id,
                                        now_unix_ms);
        !skipped.ok()) {
      decision.reason = "could not record a gait beyond the agent's limits: " + skipped.message();
      if (IsPassing(skipped.code())) decision.status = WorkStatus::kWait;
      return decision;
    }
    if (infeasible + 1 >= kMaxInfeasiblePerRequest) {
      decision.status = WorkStatus::kWait;
      decision.reason = std::to_string(kMaxInfeasiblePerRequest) + " proposals in a row needed legs faster than " +
                        FormatNumber(limit.usable_rad_s()) + " rad/s (agent " + agent_id + "'s limit); asking again";
      return decision;
    }
  }
  if (!point) {
    if (*outstanding > 0) {
      decision.status = WorkStatus::kWait;
      decision.reason = "the optimiser has no new point until running trials finish";
      return decision;
    }
    (void)store_->FinishStudy(runtime->row.id, "the optimiser has no more points", now_unix_ms);
    runtime->row.state = storage::StudyState::kCompleted;
    decision.status = WorkStatus::kStudyComplete;
    decision.reason = "study '" + runtime->row.name + "' is complete: its optimiser has no more points";
    return decision;
  }
  const auto lease_ms =
      static_cast<std::int64_t>((runtime->config.trial.duration_s + runtime->config.trial.lease_grace_s) * 1000.0);
  storage::NewTrial trial{runtime->row.id, *point,   agent_id, request_seq, NewLeaseToken(), now_unix_ms + lease_ms,
                          now_unix_ms,     retry_of, runtime->config.ParameterNames(), source, queued_id};
  Result<TrialRow> issued = store_->InsertIssuedTrial(trial);
  if (!issued.ok()) {
    // Nothing was recorded: the optimiser has asked for a point the database does not know, so it is
    // rebuilt from the database (when that fails too, the point is lost to this request; random and
    // grid do not depend on it). A retried point stays queued.
    decision.reason = "could not record the trial: " + issued.message();
    // A passing storage failure (a full disk): the agent waits and asks again rather than giving up.
    if (IsPassing(issued.code())) decision.status = WorkStatus::kWait;
    if (!retry_of) (void)Rebuild(runtime);  // also re-reads the queue
    return decision;
  }
  if (retry_of) runtime->retry_queue.pop_front();
  if (queued_id) runtime->queued.pop_front();
  decision.status = WorkStatus::kRun;
  decision.trial = *issued;
  decision.config = &runtime->config;
  return decision;
}

Status Scheduler::SkipInfeasible(StudyRuntime* runtime, const std::string& agent_id, std::int64_t request_seq,
                                 const LegSpeedLimit& limit, const Point& point, storage::TrialSource source,
                                 std::optional<std::int64_t> retry_of, std::optional<std::int64_t> queued_id,
                                 std::int64_t now_unix_ms) {
  char why[200];
  std::snprintf(why, sizeof why,
                "not run: the gait's clock needs %.4g rad/s, above agent %s's %.4g rad/s (max_joint_velocity_rad_s "
                "%.4g less torque_margin %.3g)",
                PeakLegVelocity(runtime->config.GaitAt(point)), agent_id.c_str(), limit.usable_rad_s(),
                limit.max_velocity_rad_s, limit.torque_margin);
  storage::NewTrial trial{runtime->row.id, point,    agent_id, request_seq, NewLeaseToken(), now_unix_ms,
                          now_unix_ms,     retry_of, runtime->config.ParameterNames(), source, queued_id};
  Result<TrialRow> issued = store_->InsertIssuedTrial(trial);
  if (!issued.ok()) {
    if (!retry_of && !queued_id) (void)Rebuild(runtime);  // the optimiser asked for a point nothing recorded
    return issued.status();
  }
  if (Status ended = store_->EndTrial(issued->id, TrialState::kFailed, why, now_unix_ms); !ended.ok()) {
    (void)Rebuild(runtime);
    return ended;
  }
  if (retry_of) runtime->retry_queue.pop_front();
  if (queued_id) runtime->queued.pop_front();
  if (source == storage::TrialSource::kOptimizer) runtime->optimizer->TellFailed(point);
  (void)store_->RecordEvent({0, now_unix_ms, runtime->row.id, issued->id, agent_id, "gait_infeasible", why});
  return Status::Ok();
}

void Scheduler::Abandon(const TrialRow& trial, const std::string& reason, std::int64_t now_unix_ms) {
  if (!store_->EndTrial(trial.id, TrialState::kAbandoned, reason, now_unix_ms).ok()) return;
  Result<std::optional<storage::StudyRow>> study = store_->FindStudyById(trial.study_id);
  if (!study.ok() || !study->has_value()) return;
  if (StudyRuntime* runtime = Find((*study)->name)) {
    TrialRow abandoned = trial;
    abandoned.state = TrialState::kAbandoned;
    abandoned.reason = reason;
    runtime->retry_queue.push_back(abandoned);
  }
}

std::vector<std::int64_t> Scheduler::ExpireLeases(std::int64_t now_unix_ms) {
  std::vector<std::int64_t> abandoned;
  Result<std::vector<TrialRow>> issued = store_->IssuedTrials();
  if (!issued.ok()) return abandoned;
  for (const TrialRow& trial : *issued) {
    if (trial.deadline_unix_ms > now_unix_ms) continue;
    if (const auto waiting = results_waiting_.find(trial.id);
        waiting != results_waiting_.end() && now_unix_ms - waiting->second < kDeferredHoldMs)
      continue;
    results_waiting_.erase(trial.id);
    Abandon(trial, "lease expired: agent " + trial.agent_id + " returned no result by its deadline", now_unix_ms);
    abandoned.push_back(trial.id);
  }
  return abandoned;
}

ResultDecision Scheduler::Defer(const TrialResult& result, std::int64_t study_id, const std::string& reason,
                                std::int64_t now_unix_ms) {
  results_waiting_[static_cast<std::int64_t>(result.trial_id)] = now_unix_ms;
  // Recording the event may fail for the same reason; the agent's retries are the record that counts.
  (void)store_->RecordEvent({0, now_unix_ms, study_id, static_cast<std::int64_t>(result.trial_id), result.agent_id,
                             "result_deferred", reason});
  ResultDecision decision;
  decision.reason = reason + "; keep it and send it again";
  decision.retry_later = true;
  return decision;
}

ResultDecision Scheduler::Reject(const TrialResult& result, std::optional<std::int64_t> study_id,
                                 const std::string& reason, std::int64_t now_unix_ms) {
  storage::EventRow event{0,
                          now_unix_ms,
                          study_id,
                          std::nullopt,
                          result.agent_id,
                          "result_rejected",
                          "trial " + std::to_string(result.trial_id) + ": " + reason};
  (void)store_->RecordEvent(event);
  ResultDecision decision;
  decision.reason = reason;
  return decision;
}

// An IMU trial's acceleration: at a rate of 50 Hz to 4 kHz, finite, on the trial's clock (from within a
// sample of 0, increasing, spanning the duration within two samples). Anything else carries none.
Status Scheduler::ValidateImu(const ImuTrace& imu, bool expected, const StudyConfig& config) const {
  if (!expected) {
    if (!imu.t_s.empty() || !imu.accel_z_mps2.empty())
      return Status::InvalidArgument("a motion-capture trial carries IMU samples");
    return Status::Ok();
  }
  constexpr double kMinImuRateHz = 50.0, kMaxImuRateHz = 4000.0;
  if (!(imu.sample_rate_hz >= kMinImuRateHz && imu.sample_rate_hz <= kMaxImuRateHz))
    return Status::InvalidArgument("IMU rate " + FormatNumber(imu.sample_rate_hz) + " Hz is outside [50, 4000] Hz");
  if (imu.t_s.size() != imu.accel_z_mps2.size())
    return Status::InvalidArgument("IMU t_s has " + std::to_string(imu.t_s.size()) + " samples, accel_z " +
                                   std::to_string(imu.accel_z_mps2.size()));
  const auto expected_samples = static_cast<std::size_t>(std::llround(config.trial.duration_s * imu.sample_rate_hz));
  const double period = 1.0 / imu.sample_rate_hz;
  if (imu.t_s.size() + 2 < expected_samples || imu.t_s.size() > expected_samples + 2)
    return Status::InvalidArgument("IMU has " + std::to_string(imu.t_s.size()) + " samples, expected " +
                                   std::to_string(expected_samples) + " (duration x IMU rate)");
  for (const auto& [values, name] : {std::pair{&imu.t_s, "IMU t_s"}, std::pair{&imu.accel_z_mps2, "IMU accel_z"}})
    if (Status finite = CheckFinite(*values, name); !finite.ok()) return finite;
  for (std::size_t i = 1; i < imu.t_s.size(); ++i)
    if (!(imu.t_s[i] > imu.t_s[i - 1])) return Status::InvalidArgument("IMU t_s is not increasing at " + std::to_string(i));
  if (std::abs(imu.t_s.front()) > period)
    return Status::InvalidArgument("IMU t_s starts at " + FormatNumber(imu.t_s.front()) +
                                   " s; a trial's clock starts at 0 (within one sample, " + FormatNumber(period) + " s)");
  const double span = imu.t_s.back() - imu.t_s.front(), expected_span = (static_cast<double>(imu.t_s.size()) - 1.0) * period;
  if (std::abs(span - expected_span) > 2.0 * period)
    return Status::InvalidArgument("IMU t_s spans " + FormatNumber(span) + " s, its " + std::to_string(imu.t_s.size()) +
                                   " samples at " + FormatNumber(imu.sample_rate_hz) + " Hz span " +
                                   FormatNumber(expected_span) + " s");
  return Status::Ok();
}

Status Scheduler::ValidateTrace(const TrialResult& result, const StudyConfig& config) const {
  const Trace& trace = result.outcome.trace;
  const double rate = config.trial.sample_rate_hz;
  if (!(std::abs(trace.sample_rate_hz - rate) <= 1e-9 * rate))
    return Status::InvalidArgument("sample rate " + FormatNumber(trace.sample_rate_hz) + " Hz, the study asks for " + FormatNumber(rate) +
                         " Hz");
  // The study says where S comes from; a trial from another source would mix two costs in one model.
  const std::string& height_source = result.outcome.height_source;
  if (!IsHeightSource(height_source))
    return Status::InvalidArgument("height_source '" + height_source.substr(0, 64) + "' is not mocap or imu");
  if (height_source != config.cost.height_source)
    return Status::InvalidArgument("the trial's height source is " + height_source + ", the study's cost.height_source is " +
                                   config.cost.height_source);
  const bool imu = height_source == "imu";
  const std::string& speed_source = result.outcome.speed_source;
  if (!IsSpeedSource(speed_source))
    return Status::InvalidArgument("speed_source '" + speed_source.substr(0, 64) + "' is not mocap, odometry or operator");
  const std::optional<double>& distance = result.outcome.operator_distance_m;
  constexpr double kMaxOperatorDistanceM = 1000.0;
  if (speed_source == "operator" && !distance)
    return Status::InvalidArgument("speed_source is operator, but the result carries no operator distance");
  if (speed_source != "operator" && distance)
    return Status::InvalidArgument("a trial whose speed source is " + speed_source + " carries an operator distance");
  if (distance && !(*distance >= 0.0 && *distance <= kMaxOperatorDistanceM))
    return Status::InvalidArgument("operator distance " + FormatNumber(*distance) + " m is outside [0, 1000] m");
  const auto expected = static_cast<std::size_t>(std::llround(config.trial.duration_s * rate));
  if (trace.t_s.size() != expected)
    return Status::InvalidArgument("trace has " + std::to_string(trace.t_s.size()) + " samples, expected " +
                         std::to_string(expected) + " (duration x sample rate)");
  if (imu && !trace.z_m.empty())
    return Status::InvalidArgument("an IMU trial's trace has no heights, but z_m has " + std::to_string(trace.z_m.size()));
  // A robot without motion capture whose operator measured the distance sends no track at all.
  const bool tracked = !(speed_source == "operator" && trace.x_m.empty() && trace.y_m.empty());
  if ((!imu && trace.z_m.size() != expected) || (tracked && (trace.x_m.size() != expected || trace.y_m.size() != expected)))
    return Status::InvalidArgument(imu ? "trace vectors t_s, x_m, y_m differ in length"
                                       : "trace vectors t_s, z_m, x_m, y_m differ in length");
  for (const auto& [values, name] : {std::pair{&trace.t_s, "t_s"}, std::pair{&trace.z_m, "z_m"},
                                     std::pair{&trace.x_m, "x_m"}, std::pair{&trace.y_m, "y_m"}})
    if (Status finite = CheckFinite(*values, name); !finite.ok()) return finite;
  if (Status valid = ValidateImu(result.outcome.imu, imu, config); !valid.ok()) return valid;
  for (std::size_t i = 1; i < trace.t_s.size(); ++i)
    if (!(trace.t_s[i] > trace.t_s[i - 1])) return Status::InvalidArgument("trace t_s is not increasing at " + std::to_string(i));
  // The clock of a trace is the trial's: it starts at 0 and spans the duration. A wall-clock t_s would
  // silently skip the settle time, which is counted from t = 0.
  const double period = 1.0 / rate;
  if (!trace.t_s.empty() && std::abs(trace.t_s.front()) > period)
    return Status::InvalidArgument("trace t_s starts at " + FormatNumber(trace.t_s.front()) +
                                   " s; a trial's clock starts at 0 (within one sample, " + FormatNumber(period) + " s)");
  if (!trace.t_s.empty()) {
    const double span = trace.t_s.back() - trace.t_s.front(), expected_span = (static_cast<double>(expected) - 1.0) * period;
    if (std::abs(span - expected_span) > 2.0 * period)
      return Status::InvalidArgument("trace t_s spans " + FormatNumber(span) + " s, the trial's " +
                                     FormatNumber(expected) + " samples at " + FormatNumber(rate) + " Hz span " +
                                     FormatNumber(expected_span) + " s");
  }
  if (result.outcome.energy_j && (!std::isfinite(*result.outcome.energy_j) || *result.outcome.energy_j < 0.0))
    return Status::InvalidArgument("energy_j must be finite and non-negative");
  if (!std::isfinite(result.outcome.mass_kg) || result.outcome.mass_kg < 0.0) return Status::InvalidArgument("mass_kg must be finite and >= 0");
  const std::string& source = result.outcome.energy_source;
  if (!source.empty() && !IsEnergySource(source))
    return Status::InvalidArgument("energy_source '" + source.substr(0, 64) +
                                   "' is not battery, joint-mechanical or model-electrical");
  if (!source.empty() && !result.outcome.energy_j) return Status::InvalidArgument("energy_source without energy_j");
  if (const std::optional<double>& late = result.outcome.late_feedback_fraction;
      late && (!std::isfinite(*late) || *late < 0.0 || *late > 1.0))
    return Status::InvalidArgument("late_feedback_fraction must be in [0, 1], got " + FormatNumber(*late));
  return Status::Ok();
}

ResultDecision Scheduler::SubmitResult(const TrialResult& result, std::int64_t now_unix_ms) {
  Result<std::optional<TrialRow>> found = store_->FindTrial(static_cast<std::int64_t>(result.trial_id));
  if (!found.ok()) return Reject(result, std::nullopt, found.message(), now_unix_ms);
  if (!found->has_value()) return Reject(result, std::nullopt, "unknown trial", now_unix_ms);
  const TrialRow& trial = **found;
  if (trial.agent_id != result.agent_id)
    return Reject(result, trial.study_id, "trial belongs to agent " + trial.agent_id, now_unix_ms);
  if (trial.lease_token != result.lease_token) return Reject(result, trial.study_id, "wrong lease token", now_unix_ms);
  StudyRuntime* runtime = Find(result.study);
  if (runtime == nullptr || runtime->row.id != trial.study_id)
    return Reject(result, trial.study_id, "trial is not part of study '" + result.study + "'", now_unix_ms);
  if (group_) group_studies_.insert(runtime->row.name);
  // Before anything is stored: the optimiser is replayed from the database, which must not yet hold this result.
  if (Status ready = EnsureOptimizer(runtime); !ready.ok())
    return Reject(result, trial.study_id, "cannot rebuild the study's optimiser: " + ready.message(), now_unix_ms);
  if (trial.state == TrialState::kCompleted) {
    storage::EventRow event{0, now_unix_ms, trial.study_id, trial.id, result.agent_id, "result_duplicate",
                            "already completed; acknowledged again, nothing changed"};
    (void)store_->RecordEvent(event);
    ResultDecision duplicate{true, true, "duplicate: trial already completed", false, false, std::nullopt};
    if (trial.metrics) duplicate.cost = trial.metrics->cost;
    return duplicate;
  }
  if (trial.state != TrialState::kIssued)
    return Reject(result, trial.study_id,
                  std::string("trial is ") + storage::TrialStateName(trial.state) + " (" + trial.reason + ")",
                  now_unix_ms);
  if (result.outcome.kind == OutcomeKind::kAborted) {
    // A safety stop or the operator ended the trial: its point says nothing about the gait, run it again.
    Abandon(trial, "aborted by agent: " + result.outcome.reason, now_unix_ms);
    return ResultDecision{true, false, "aborted: the point will run again", false, false, std::nullopt};
  }
  if (result.outcome.kind == OutcomeKind::kFailed) {
    if (Status ended = store_->EndTrial(trial.id, TrialState::kFailed, "failed on agent: " + result.outcome.reason, now_unix_ms);
        !ended.ok())
      return IsPassing(ended.code()) ? Defer(result, trial.study_id, "could not store the failure yet: " + ended.message(), now_unix_ms)
                                     : Reject(result, trial.study_id, "could not store the failure: " + ended.message(), now_unix_ms);
    results_waiting_.erase(trial.id);
    if (trial.source == storage::TrialSource::kOptimizer) runtime->optimizer->TellFailed(trial.parameters);
    ScheduleModelWork(runtime, now_unix_ms);
    SnapshotPosterior(*runtime, now_unix_ms);
    return ResultDecision{true, false, "failure recorded", false, false, std::nullopt};
  }
  const StudyConfig& config = runtime->config;
  if (Status valid = ValidateTrace(result, config); !valid.ok())
    return Reject(result, trial.study_id, valid.message(), now_unix_ms);
  const double frequency_hz = config.GaitAt(trial.parameters).frequency_hz;
  const bool from_imu = config.cost.height_source == "imu";
  const Trace& trace = result.outcome.trace;
  // No track (the operator measured the speed): S is scored with a still track, whose speed the operator's
  // distance replaces below; the stored trace keeps no track.
  const bool tracked = !trace.x_m.empty() || !trace.y_m.empty();
  Trace still;
  if (!tracked) {
    still = trace;
    still.x_m.assign(trace.t_s.size(), 0.0);
    still.y_m.assign(trace.t_s.size(), 0.0);
  }
  const Trace& scoring = tracked ? trace : still;
  Result<GaitMetrics> scored = from_imu ? ScoreImuTrial(scoring, result.outcome.imu, frequency_hz, config.cost)
                                        : ScoreTrace(scoring, frequency_hz, config.cost);
  if (!scored.ok()) return Reject(result, trial.study_id, "cannot score the trace: " + scored.message(), now_unix_ms);
  // Finite samples can still overflow the spectrum, the speed or the distance (values near the largest
  // double): such a cost would poison the model, so the trial is refused rather than stored. Checked on the
  // trace's own speed, before an operator's distance replaces it.
  const double distance_m = DistanceTravelled(trace);
  if (!std::isfinite(scored->cost) || !std::isfinite(scored->harmonic_score) || !std::isfinite(scored->speed_mps) ||
      !std::isfinite(distance_m))
    return Reject(result, trial.study_id,
                  "the trace's values overflow the cost (S " + FormatNumber(scored->harmonic_score) + ", speed " +
                      FormatNumber(scored->speed_mps) + " m/s, distance " + FormatNumber(distance_m) +
                      " m): they are not a body's motion",
                  now_unix_ms);
  if (result.outcome.operator_distance_m)
    scored = WithOperatorSpeed(*scored, *result.outcome.operator_distance_m, config.trial.duration_s, config.cost);
  if (!scored.ok()) return Reject(result, trial.study_id, "cannot score the trace: " + scored.message(), now_unix_ms);
  storage::TrialMetrics metrics;
  metrics.cost = scored->cost;
  metrics.speed_mps = scored->speed_mps;
  metrics.harmonic_score = scored->harmonic_score;
  metrics.reward = scored->reward;
  // Specific resistance divides the gait's energy by the distance over the whole gait: without a track, the
  // operator's speed over the scored part times the duration.
  metrics.distance_m = tracked ? distance_m : scored->speed_mps * config.trial.duration_s;
  metrics.energy_j = result.outcome.energy_j;
  if (result.outcome.energy_j) metrics.specific_resistance = SpecificResistance(*result.outcome.energy_j, result.outcome.mass_kg, metrics.distance_m);
  metrics.timing_jitter_s = result.outcome.timing_jitter_s;
  metrics.energy_source = result.outcome.energy_source;
  metrics.late_feedback_fraction = result.outcome.late_feedback_fraction;
  metrics.height_source = config.cost.height_source;
  metrics.speed_source = result.outcome.speed_source;
  metrics.operator_distance_m = result.outcome.operator_distance_m;
  if (metrics.late_feedback_fraction && *metrics.late_feedback_fraction > config.trial.max_late_feedback_fraction) {
    char note[200];
    std::snprintf(note, sizeof note,
                  "timing degraded: %.1f%% of the feedback arrived late (above trial.max_late_feedback_fraction "
                  "%.1f%%): the drivers, or an emulator standing in for them, fell behind real time",
                  100.0 * *metrics.late_feedback_fraction, 100.0 * config.trial.max_late_feedback_fraction);
    metrics.note = note;
  }
  Result<bool> completed = store_->CompleteTrial(trial.id, metrics, result.outcome.trace, now_unix_ms, result.outcome.imu);
  if (!completed.ok())
    return IsPassing(completed.code())
               ? Defer(result, trial.study_id, "could not store the result yet: " + completed.message(), now_unix_ms)
               : Reject(result, trial.study_id, "could not store the result: " + completed.message(), now_unix_ms);
  results_waiting_.erase(trial.id);
  if (!metrics.note.empty())
    (void)store_->RecordEvent({0, now_unix_ms, trial.study_id, trial.id, result.agent_id, "timing_degraded", metrics.note});
  if (trial.source == storage::TrialSource::kOptimizer) runtime->optimizer->Tell(trial.parameters, metrics.cost);
  else runtime->optimizer->Observe(trial.parameters, metrics.cost);
  ScheduleModelWork(runtime, now_unix_ms);
  if (*completed) runtime->row.state = storage::StudyState::kCompleted;
  SnapshotPosterior(*runtime, now_unix_ms);
  ResultDecision accepted{true, false, "", *completed, false, std::nullopt};
  accepted.cost = metrics.cost;
  return accepted;
}

Result<Scheduler::StudyRuntime*> Scheduler::Require(const std::string& study) {
  StudyRuntime* runtime = Find(study);
  if (runtime == nullptr) return store_->NoStudyNamed(study);
  return runtime;
}

std::vector<std::string> Scheduler::DependentsOf(const std::string& study) const {
  std::vector<std::string> dependents;
  for (const auto& [name, runtime] : studies_)
    if (runtime->config.prior_study && *runtime->config.prior_study == study) dependents.push_back(name);
  return dependents;
}

Status Scheduler::Refresh(StudyRuntime* runtime) {
  Result<std::optional<storage::StudyRow>> row = store_->FindStudyById(runtime->row.id);
  if (!row.ok()) return row.status();
  if (!row->has_value()) return Status::Internal("study '" + runtime->row.name + "' vanished");
  runtime->row = **row;
  return Status::Ok();
}

namespace {

std::string Joined(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "'" : ", '") + name + "'";
  return text;
}

storage::EventRow ManagementEvent(std::optional<std::int64_t> study_id, const std::string& kind,
                                  const std::string& detail, const std::string& who, std::int64_t now_unix_ms) {
  return {0, now_unix_ms, study_id, std::nullopt, "", kind, detail + (detail.empty() ? "" : "; ") + "by " + who};
}

}  // namespace

Result<storage::StudyRow> Scheduler::SetFlag(const std::string& name, const std::string& flag, bool value,
                                             const std::string& event_kind, const std::string& state_word,
                                             const std::string& who, std::int64_t now_unix_ms) {
  Result<StudyRuntime*> runtime = Require(name);
  if (!runtime.ok()) return runtime.status();
  storage::StudyRow& row = (*runtime)->row;
  const bool current = flag == "stopped" ? row.stopped : row.archived;
  if (current == value)
    return Status::FailedPrecondition("study '" + name + "' is " + (value ? "already " : "not ") + state_word);
  if (Status changed = store_->SetStudyFlag(row.id, flag, value, ManagementEvent(row.id, event_kind, "", who, now_unix_ms));
      !changed.ok())
    return changed;
  if (Status refreshed = Refresh(*runtime); !refreshed.ok()) return refreshed;
  return row;
}

Result<storage::StudyRow> Scheduler::StopStudy(const std::string& name, bool stop, const std::string& who,
                                               std::int64_t now_unix_ms) {
  const StudyRuntime* runtime = Find(name);
  if (stop && runtime != nullptr && runtime->row.state == storage::StudyState::kCompleted)
    return Status::FailedPrecondition("study '" + name + "' is complete; there is nothing to stop");
  return SetFlag(name, "stopped", stop, stop ? "study_stopped" : "study_resumed", "stopped", who, now_unix_ms);
}

Result<storage::StudyRow> Scheduler::ArchiveStudy(const std::string& name, bool archive, const std::string& who,
                                                  std::int64_t now_unix_ms) {
  return SetFlag(name, "archived", archive, archive ? "study_archived" : "study_unarchived", "archived", who,
                 now_unix_ms);
}

Result<storage::StudyRow> Scheduler::ExtendStudy(const std::string& name, int budget, const std::string& who,
                                                 std::int64_t now_unix_ms) {
  Result<StudyRuntime*> found = Require(name);
  if (!found.ok()) return found.status();
  StudyRuntime* runtime = *found;
  if (budget <= runtime->config.budget)
    return Status::InvalidArgument("study '" + name + "': the new budget " + std::to_string(budget) +
                                   " is not more than its budget " + std::to_string(runtime->config.budget));
  // A prior must stay complete: the studies built on it replay it as it was.
  if (const std::vector<std::string> dependents = DependentsOf(name); !dependents.empty())
    return Status::FailedPrecondition("study '" + name + "' is the prior of " + Joined(dependents) +
                                      "; clone it to run more trials");
  nlohmann::json config = nlohmann::json::parse(runtime->row.config_json);
  config["budget"] = budget;
  Result<StudyConfig> parsed = ParseStudy(config.dump());
  if (!parsed.ok()) return parsed.status().Prefixed("study '" + name + "': ");
  const std::string detail = "budget " + std::to_string(runtime->config.budget) + " -> " + std::to_string(budget);
  if (Status changed = store_->ExtendStudy(runtime->row.id, budget, StudyToJson(*parsed),
                                           ManagementEvent(runtime->row.id, "study_extended", detail, who, now_unix_ms));
      !changed.ok())
    return changed;
  runtime->config = std::move(parsed).value();
  if (Status refreshed = Refresh(runtime); !refreshed.ok()) return refreshed;
  // The optimiser is rebuilt from the database under the new config, as a restart would build it (an
  // optimiser may plan by its budget, and a completed study is loaded without one).
  if (runtime->row.state == storage::StudyState::kRunning)
    if (Status rebuilt = Rebuild(runtime); !rebuilt.ok()) return rebuilt;
  return runtime->row;
}

Status Scheduler::DeleteStudy(const std::string& name, const std::string& who, std::int64_t now_unix_ms) {
  Result<StudyRuntime*> found = Require(name);
  if (!found.ok()) return found.status();
  StudyRuntime* runtime = *found;
  if (const std::vector<std::string> dependents = DependentsOf(name); !dependents.empty())
    return Status::FailedPrecondition("study '" + name + "' is the prior of " + Joined(dependents) +
                                      "; delete those first");
  int completed = 0;
  Result<int> outstanding = CountOutstanding(*runtime, &completed);
  if (!outstanding.ok()) return outstanding.status();
  if (*outstanding > 0)
    return Status::FailedPrecondition("study '" + name + "' has " + std::to_string(*outstanding) +
                                      " trial(s) running; stop it and let them finish first");
  const std::string detail = "study '" + name + "' (" + runtime->row.algorithm + ", " + std::to_string(completed) +
                             " completed trials) deleted";
  if (Status deleted = store_->DeleteStudy(runtime->row.id,
                                           ManagementEvent(std::nullopt, "study_deleted", detail, who, now_unix_ms));
      !deleted.ok())
    return deleted;
  studies_.erase(name);
  return Status::Ok();
}

Result<storage::StudyRow> Scheduler::CloneStudy(const std::string& name, const std::string& new_name,
                                                const nlohmann::json& set, const std::string& who,
                                                std::int64_t now_unix_ms) {
  Result<StudyRuntime*> found = Require(name);
  if (!found.ok()) return found.status();
  if (Find(new_name) != nullptr) return Status::AlreadyExists("a study named '" + new_name + "' already exists");
  nlohmann::json config = nlohmann::json::parse((*found)->row.config_json);
  config["name"] = new_name;
  std::string changes;
  for (const auto& [key, value] : set.items()) {
    // "trial.duration_s" replaces config["trial"]["duration_s"]; every part but the last must exist.
    nlohmann::json* at = &config;
    std::size_t start = 0;
    for (std::size_t dot = key.find('.'); dot != std::string::npos; start = dot + 1, dot = key.find('.', start)) {
      const std::string part = key.substr(start, dot - start);
      if (!at->is_object() || !at->contains(part))
        return Status::InvalidArgument("study clone: --set " + key + ": the study has no '" + key.substr(0, dot) + "'");
      at = &(*at)[part];
    }
    if (!at->is_object()) return Status::InvalidArgument("study clone: --set " + key + ": not a field of an object");
    (*at)[key.substr(start)] = value;
    changes += (changes.empty() ? "" : ", ") + key + " = " + value.dump();
  }
  // A ucl horizon equal to the budget (its default with a prior) follows the clone's budget.
  const StudyConfig& source = (*found)->config;
  if (source.algorithm == "ucl" && set.contains("budget") && !set.contains("algorithm.horizon") &&
      source.ucl.horizon == source.budget && config["algorithm"].is_object())
    config["algorithm"]["horizon"] = config["budget"];
  Result<storage::StudyRow> created = CreateStudy(config.dump(), now_unix_ms);
  if (!created.ok()) return created.status().Prefixed("study clone: ");
  (void)store_->RecordEvent(ManagementEvent(created->id, "study_cloned",
                                            "from '" + name + "'" + (changes.empty() ? "" : " with " + changes), who,
                                            now_unix_ms));
  return created;
}

namespace {

// The gait {"duty": 0.5, ...} as a point in the study's space order: every searched parameter once, a
// finite number inside its range and, for studies over the grid (ucl, grid), one of its grid values.
Result<Point> PointOfGait(const StudyConfig& config, const nlohmann::json& gait) {
  const std::vector<std::string> names = config.ParameterNames();
  std::string listed;
  for (const std::string& name : names) listed += (listed.empty() ? "" : ", ") + name;
  if (!gait.is_object() || gait.empty())
    return Status::InvalidArgument("the gait must name every searched parameter (" + listed + ")");
  for (const auto& [key, value] : gait.items())
    if (std::find(names.begin(), names.end(), key) == names.end())
      return Status::InvalidArgument("the study does not search '" + key + "' (its parameters: " + listed + ")" +
                                     DidYouMean(key, names));
  const bool on_grid = config.algorithm == "ucl" || config.algorithm == "grid";
  Point point;
  for (const ParameterRange& range : config.space) {
    if (!gait.contains(range.name)) return Status::InvalidArgument("the gait gives no " + range.name + " (needs " + listed + ")");
    const nlohmann::json& value = gait.at(range.name);
    if (!value.is_number() || !std::isfinite(value.get<double>()))
      return Status::InvalidArgument(range.name + " must be a finite number");
    const double x = value.get<double>();
    if (!(x >= range.lower && x <= range.upper))
      return Status::InvalidArgument(range.name + " = " + FormatNumber(x) + " is outside the study's range [" +
                                     FormatNumber(range.lower) + ", " + FormatNumber(range.upper) + "]");
    if (!on_grid) {
      point.push_back(x);
      continue;
    }
    // The grid value nearest x; within a millionth of a step it is that value.
    const double step = (range.upper - range.lower) / (range.steps - 1);
    const int index = static_cast<int>(std::lround((x - range.lower) / step));
    const double nearest = range.GridValue(index);
    if (std::abs(x - nearest) > 1e-6 * step) {
      const int below = static_cast<int>(std::floor((x - range.lower) / step));
      return Status::InvalidArgument(range.name + " = " + FormatNumber(x) + " is not on the study's grid (" +
                                     std::to_string(range.steps) + " values from " + FormatNumber(range.lower) +
                                     " to " + FormatNumber(range.upper) + "); the nearest are " +
                                     FormatNumber(range.GridValue(below)) + " and " +
                                     FormatNumber(range.GridValue(std::min(below + 1, range.steps - 1))));
    }
    point.push_back(nearest);
  }
  return point;
}

}  // namespace

Result<std::pair<Scheduler::StudyRuntime*, Point>> Scheduler::GaitOfRunningStudy(const std::string& name,
                                                                                 const nlohmann::json& gait,
                                                                                 const std::string& verb) {
  Result<StudyRuntime*> found = Require(name);
  if (!found.ok()) return found.status();
  StudyRuntime* runtime = *found;
  if (runtime->row.state == storage::StudyState::kCompleted)
    return Status::FailedPrecondition(verb + ": study '" + name + "' is complete; raise its budget first (gaitopt study extend " +
                                      name + " --budget N)");
  Result<Point> point = PointOfGait(runtime->config, gait);
  if (!point.ok()) return point.status().Prefixed(verb + ": study '" + name + "': ");
  if (Status ready = EnsureOptimizer(runtime); !ready.ok()) return ready;
  return std::pair<StudyRuntime*, Point>(runtime, std::move(point).value());
}

Result<storage::QueuedGait> Scheduler::EnqueueGait(const std::string& name, const nlohmann::json& gait,
                                                   const std::string& who, std::int64_t now_unix_ms) {
  Result<std::pair<StudyRuntime*, Point>> found = GaitOfRunningStudy(name, gait, "study enqueue");
  if (!found.ok()) return found.status();
  auto& [runtime, point] = *found;
  int completed = 0;
  Result<int> outstanding = CountOutstanding(*runtime, &completed);
  if (!outstanding.ok()) return outstanding.status();
  const int left = runtime->config.budget - completed - *outstanding;
  if (static_cast<int>(runtime->queued.size()) >= left)
    return Status::FailedPrecondition("study enqueue: study '" + name + "' has " + std::to_string(std::max(left, 0)) +
                                      " trial(s) of its budget left to hand out and " +
                                      std::to_string(runtime->queued.size()) +
                                      " gait(s) queued; raise its budget first (gaitopt study extend)");
  const std::vector<std::string> names = runtime->config.ParameterNames();
  std::string detail;
  for (std::size_t i = 0; i < point.size(); ++i) detail += (i ? " " : "") + names[i] + "=" + FormatNumber(point[i]);
  Result<storage::QueuedGait> queued =
      store_->EnqueueGait({0, runtime->row.id, point, now_unix_ms, who},
                          ManagementEvent(runtime->row.id, "gait_enqueued", detail, who, now_unix_ms));
  if (!queued.ok()) return queued.status();
  runtime->queued.push_back(*queued);
  return queued;
}

Result<storage::TrialRow> Scheduler::TellResult(const std::string& name, const nlohmann::json& gait, double cost,
                                                std::optional<double> speed_mps, const std::string& who,
                                                std::int64_t now_unix_ms) {
  if (!std::isfinite(cost)) return Status::InvalidArgument("study tell: the cost must be a finite number");
  if (speed_mps && !std::isfinite(*speed_mps))
    return Status::InvalidArgument("study tell: the speed must be a finite number of m/s");
  Result<std::pair<StudyRuntime*, Point>> found = GaitOfRunningStudy(name, gait, "study tell");
  if (!found.ok()) return found.status();
  auto& [runtime, point] = *found;
  storage::ToldResult told;
  told.study_id = runtime->row.id;
  told.parameters = point;
  told.metrics.cost = cost;
  told.metrics.reward = -cost;
  const double not_measured = std::numeric_limits<double>::quiet_NaN();
  told.metrics.speed_mps = speed_mps.value_or(not_measured);
  told.metrics.harmonic_score = not_measured;
  told.metrics.distance_m = not_measured;
  told.now_unix_ms = now_unix_ms;
  told.parameter_names = runtime->config.ParameterNames();
  told.who = who;
  Result<std::pair<storage::TrialRow, bool>> stored = store_->InsertToldTrial(told);
  if (!stored.ok()) return stored.status();
  runtime->optimizer->Observe(point, cost);
  ScheduleModelWork(runtime, now_unix_ms);
  if (stored->second) runtime->row.state = storage::StudyState::kCompleted;
  SnapshotPosterior(*runtime, now_unix_ms);
  return stored->first;
}

}  // namespace gaitopt::server
