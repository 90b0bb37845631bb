// Tests of the trial scheduler over an in-memory ServerStore: leases, budgets, repeated requests,
// expiry and retries, result validation (every rejection changes nothing and is audited), and restart
// by replaying the database.
#include "server/scheduler.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace gaitopt::server {
namespace {

using storage::TrialRow;
using storage::TrialState;

constexpr std::int64_t kStart_ms = 1'700'000'000'000;
// The studies below run 10 s trials with a 5 s grace: a lease lasts 15 s.
constexpr std::int64_t kLease_ms = (10 + 5) * 1000;

std::string RandomStudyJson(const std::string& name, int budget, const std::string& extra = "") {
  return R"({"name": ")" + name + R"(", "algorithm": {"name": "random", "seed": 11}, "budget": )" +
         std::to_string(budget) + R"(,
    "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 13},
              {"name": "sweep_rad", "lower": 0.3, "upper": 2.5, "steps": 12}],
    "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
    "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5})" +
         extra + "}";
}

// A trace a healthy trial of `config` would give: exactly duration x rate samples at the study's rate,
// the body bouncing at the driving frequency and moving forward at speed_mps.
Trace HealthyTrace(const StudyConfig& config, const Point& point, double speed_mps = 0.25) {
  const double frequency_hz = config.GaitAt(point).frequency_hz;
  const double rate = config.trial.sample_rate_hz;
  const auto count = static_cast<std::size_t>(std::llround(config.trial.duration_s * rate));
  Trace trace;
  trace.sample_rate_hz = rate;
  for (std::size_t i = 0; i < count; ++i) {
    const double t = static_cast<double>(i) / rate;
    trace.t_s.push_back(t);
    trace.z_m.push_back(0.12 + 0.01 * std::sin(2.0 * std::numbers::pi * frequency_hz * t) +
                        0.003 * std::sin(4.0 * std::numbers::pi * frequency_hz * t));
    trace.x_m.push_back(speed_mps * t);
    trace.y_m.push_back(0.001 * t);
  }
  return trace;
}

void ExpectSameTrials(const std::vector<TrialRow>& before, const std::vector<TrialRow>& after) {
  ASSERT_EQ(before.size(), after.size());
  for (std::size_t i = 0; i < before.size(); ++i) {
    const TrialRow& a = before[i];
    const TrialRow& b = after[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.seq, b.seq);
    EXPECT_EQ(a.parameters, b.parameters);
    EXPECT_EQ(a.state, b.state) << "trial " << a.id;
    EXPECT_EQ(a.agent_id, b.agent_id);
    EXPECT_EQ(a.lease_token, b.lease_token);
    EXPECT_EQ(a.deadline_unix_ms, b.deadline_unix_ms);
    EXPECT_EQ(a.finished_unix_ms, b.finished_unix_ms);
    EXPECT_EQ(a.retry_of, b.retry_of);
    EXPECT_EQ(a.ask_step, b.ask_step);
    EXPECT_EQ(a.tell_step, b.tell_step);
    EXPECT_EQ(a.reason, b.reason);
    ASSERT_EQ(a.metrics.has_value(), b.metrics.has_value());
    if (a.metrics) {
      EXPECT_EQ(a.metrics->cost, b.metrics->cost);
      EXPECT_EQ(a.metrics->speed_mps, b.metrics->speed_mps);
      EXPECT_EQ(a.metrics->harmonic_score, b.metrics->harmonic_score);
    }
  }
}

class SchedulerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = OpenStore();
    scheduler_ = std::make_unique<Scheduler>(store_.get());
  }

  static std::unique_ptr<storage::ServerStore> OpenStore() {
    Result<std::unique_ptr<storage::ServerStore>> store =
        storage::ServerStore::Open(":memory:", storage::OpenMode::kReadWrite);
    EXPECT_TRUE(store.ok()) << store.message();
    return store.ok() ? std::move(store).value() : nullptr;
  }

  static storage::StudyRow MustCreate(Scheduler* scheduler, const std::string& json, std::int64_t now = kStart_ms) {
    Result<storage::StudyRow> created = scheduler->CreateStudy(json, now);
    EXPECT_TRUE(created.ok()) << created.message();
    return created.ok() ? *created : storage::StudyRow{};
  }
  storage::StudyRow MustCreate(const std::string& json) { return MustCreate(scheduler_.get(), json); }

  static TrialRow MustRun(Scheduler* scheduler, const std::string& agent, const std::string& study, std::int64_t seq,
                          std::int64_t now = kStart_ms) {
    WorkDecision work = scheduler->RequestWork(agent, study, seq, now);
    EXPECT_EQ(work.status, WorkStatus::kRun) << work.reason;
    EXPECT_TRUE(work.trial.has_value());
    return work.trial.value_or(TrialRow{});
  }
  TrialRow MustRun(const std::string& agent, const std::string& study, std::int64_t seq,
                   std::int64_t now = kStart_ms) {
    return MustRun(scheduler_.get(), agent, study, seq, now);
  }

  // The completed result an agent would send for `trial`.
  static TrialResult Completed(const Scheduler& scheduler, const TrialRow& trial, const std::string& study,
                                    double speed_mps = 0.25) {
    TrialResult result;
    result.agent_id = trial.agent_id;
    result.trial_id = static_cast<std::uint64_t>(trial.id);
    result.lease_token = trial.lease_token;
    result.study = study;
    result.outcome.kind = OutcomeKind::kCompleted;
    const StudyConfig* config = scheduler.FindConfig(study);
    EXPECT_NE(config, nullptr) << study;
    if (config != nullptr) result.outcome.trace = HealthyTrace(*config, trial.parameters, speed_mps);
    result.outcome.energy_j = 120.0;
    result.outcome.mass_kg = 2.0;
    return result;
  }
  TrialResult Completed(const TrialRow& trial, const std::string& study, double speed_mps = 0.25) const {
    return Completed(*scheduler_, trial, study, speed_mps);
  }

  static void MustComplete(Scheduler* scheduler, const TrialRow& trial, const std::string& study,
                           std::int64_t now = kStart_ms + 11'000) {
    ResultDecision decision = scheduler->SubmitResult(Completed(*scheduler, trial, study), now);
    EXPECT_TRUE(decision.accepted) << decision.reason;
    EXPECT_FALSE(decision.duplicate);
  }

  std::vector<TrialRow> Trials(std::int64_t study_id) {
    Result<std::vector<TrialRow>> trials = store_->TrialsOfStudy(study_id);
    EXPECT_TRUE(trials.ok()) << trials.message();
    return trials.ok() ? *trials : std::vector<TrialRow>{};
  }
  TrialRow Stored(std::int64_t trial_id) {
    Result<std::optional<TrialRow>> trial = store_->FindTrial(trial_id);
    EXPECT_TRUE(trial.ok() && trial->has_value()) << trial_id;
    return trial.ok() && trial->has_value() ? **trial : TrialRow{};
  }
  bool HasTrace(std::int64_t trial_id) {
    Result<std::optional<Trace>> trace = store_->LoadTrace(trial_id);
    EXPECT_TRUE(trace.ok()) << trace.message();
    return trace.ok() && trace->has_value();
  }
  int EventCount(const std::string& kind) {
    Result<std::vector<storage::EventRow>> events = store_->Events(std::nullopt);
    EXPECT_TRUE(events.ok()) << events.message();
    int count = 0;
    if (events.ok())
      for (const storage::EventRow& event : *events) count += event.kind == kind ? 1 : 0;
    return count;
  }

  // Submits `result` for `trial`, expects a rejection naming `why`, and checks nothing stored changed
  // and the rejection was audited.
  void ExpectRejected(const TrialRow& trial, const TrialResult& result, const std::string& why) {
    const std::vector<TrialRow> before = Trials(trial.study_id);
    const int rejections = EventCount("result_rejected");
    const ResultDecision decision = scheduler_->SubmitResult(result, kStart_ms + 11'000);
    EXPECT_FALSE(decision.accepted);
    EXPECT_FALSE(decision.duplicate);
    EXPECT_NE(decision.reason.find(why), std::string::npos) << "\"" << decision.reason << "\" lacks \"" << why << "\"";
    EXPECT_EQ(Stored(trial.id).state, TrialState::kIssued);
    EXPECT_FALSE(HasTrace(trial.id));
    ExpectSameTrials(before, Trials(trial.study_id));
    EXPECT_EQ(EventCount("result_rejected"), rejections + 1);
  }

  std::unique_ptr<storage::ServerStore> store_;
  std::unique_ptr<Scheduler> scheduler_;
};

// --- Creating studies ---------------------------------------------------------------------------------

TEST_F(SchedulerTest, CreateStudyRecordsTheNormalisedConfig) {
  const storage::StudyRow row = MustCreate(RandomStudyJson("bound", 5));
  EXPECT_EQ(row.name, "bound");
  EXPECT_EQ(row.algorithm, "random");
  EXPECT_EQ(row.seed, 11);
  EXPECT_EQ(row.budget, 5);
  ASSERT_NE(scheduler_->FindConfig("bound"), nullptr);
  Result<std::optional<storage::StudyRow>> stored = store_->FindStudy("bound");
  ASSERT_TRUE(stored.ok() && stored->has_value());
  EXPECT_TRUE(ParseStudy((*stored)->config_json).ok());
}

// A create repeated with the very same file (a retry after a lost reply) is answered with the study it
// made, once: no second study, no error.
TEST_F(SchedulerTest, CreateStudyRepeatedWithTheSameFileFindsTheStudyItMade) {
  const storage::StudyRow first = MustCreate(RandomStudyJson("bound", 5));
  Result<storage::StudyRow> again = scheduler_->CreateStudy(RandomStudyJson("bound", 5), kStart_ms + 1000);
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(again->id, first.id);
  EXPECT_EQ(again->created_unix_ms, first.created_unix_ms);
  Result<std::vector<storage::StudyRow>> studies = store_->ListStudies();
  ASSERT_TRUE(studies.ok());
  EXPECT_EQ(studies->size(), 1u);
}

TEST_F(SchedulerTest, CreateStudyRefusesADuplicateName) {
  MustCreate(RandomStudyJson("bound", 5));
  Result<storage::StudyRow> again = scheduler_->CreateStudy(RandomStudyJson("bound", 7), kStart_ms);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.code(), StatusCode::kAlreadyExists);
  EXPECT_NE(again.message().find("bound"), std::string::npos) << again.message();
  EXPECT_NE(again.message().find("budget: 5 stored, 7 given"), std::string::npos) << again.message();
  EXPECT_EQ(scheduler_->FindConfig("bound")->budget, 5);
}

TEST_F(SchedulerTest, CreateStudyRefusesAPriorThatDoesNotExist) {
  Result<storage::StudyRow> created =
      scheduler_->CreateStudy(RandomStudyJson("bound", 5, R"(, "prior": {"study": "qrhex-sim"})"), kStart_ms);
  ASSERT_FALSE(created.ok());
  EXPECT_NE(created.message().find("prior.study"), std::string::npos) << created.message();
  EXPECT_NE(created.message().find("qrhex-sim"), std::string::npos) << created.message();
  Result<std::optional<storage::StudyRow>> stored = store_->FindStudy("bound");
  ASSERT_TRUE(stored.ok());
  EXPECT_FALSE(stored->has_value());
}

TEST_F(SchedulerTest, CreateStudyRefusesAPriorStillRunning) {
  MustCreate(RandomStudyJson("qrhex-sim", 1));
  Result<storage::StudyRow> created =
      scheduler_->CreateStudy(RandomStudyJson("bound", 5, R"(, "prior": {"study": "qrhex-sim"})"), kStart_ms);
  ASSERT_FALSE(created.ok());
  EXPECT_NE(created.message().find("still running"), std::string::npos) << created.message();
}

TEST_F(SchedulerTest, CreateStudyAcceptsACompletedPrior) {
  MustCreate(RandomStudyJson("qrhex-sim", 1));
  MustComplete(scheduler_.get(), MustRun("sim-1", "qrhex-sim", 1), "qrhex-sim");
  MustCreate(RandomStudyJson("bound", 5, R"(, "prior": {"study": "qrhex-sim"})"));
  EXPECT_EQ(scheduler_->FindConfig("bound")->prior_study, "qrhex-sim");
}

TEST_F(SchedulerTest, CreateStudyRefusesAnInvalidFile) {
  Result<storage::StudyRow> created = scheduler_->CreateStudy(R"({"name": "x"})", kStart_ms);
  ASSERT_FALSE(created.ok());
  EXPECT_NE(created.message().find("algorithm"), std::string::npos) << created.message();
}

// --- Handing out work ----------------------------------------------------------------------------------

TEST_F(SchedulerTest, RequestWorkIssuesATrialWithALeaseOfDurationPlusGrace) {
  const storage::StudyRow study = MustCreate(RandomStudyJson("bound", 5));
  WorkDecision work = scheduler_->RequestWork("sim-1", "bound", 1, kStart_ms);
  ASSERT_EQ(work.status, WorkStatus::kRun) << work.reason;
  ASSERT_TRUE(work.trial.has_value());
  ASSERT_NE(work.config, nullptr);
  EXPECT_EQ(work.config->name, "bound");
  EXPECT_EQ(work.trial->deadline_unix_ms, kStart_ms + kLease_ms);
  EXPECT_EQ(work.trial->agent_id, "sim-1");
  EXPECT_NE(work.trial->lease_token, 0u);
  EXPECT_EQ(work.trial->parameters.size(), 2u);
  const TrialRow stored = Stored(work.trial->id);
  EXPECT_EQ(stored.state, TrialState::kIssued);  // recorded before the answer goes out
  EXPECT_EQ(stored.study_id, study.id);
  EXPECT_EQ(stored.lease_token, work.trial->lease_token);
  EXPECT_EQ(stored.deadline_unix_ms, kStart_ms + kLease_ms);
}

// A full disk is a passing condition: the result is neither accepted nor rejected but deferred (the agent
// keeps it and sends it again), its lease does not run out meanwhile, and once there is space the same
// result is stored.
TEST_F(SchedulerTest, AFullDiskDefersAResultInsteadOfRejectingIt) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  Result<std::int64_t> capped = store_->CapPages(1);  // the file cannot grow: SQLite's "database or disk is full"
  ASSERT_TRUE(capped.ok()) << capped.message();
  const ResultDecision full = scheduler_->SubmitResult(Completed(trial, "bound"), kStart_ms + 11'000);
  EXPECT_FALSE(full.accepted);
  EXPECT_TRUE(full.retry_later) << full.reason;
  EXPECT_NE(full.reason.find("database or disk is full"), std::string::npos) << full.reason;
  EXPECT_TRUE(scheduler_->ExpireLeases(kStart_ms + kLease_ms + 60'000).empty());
  EXPECT_EQ(Stored(trial.id).state, TrialState::kIssued);
  const ResultDecision still_full = scheduler_->SubmitResult(Completed(trial, "bound"), kStart_ms + kLease_ms + 60'000);
  EXPECT_TRUE(still_full.retry_later) << still_full.reason;
  EXPECT_NE(scheduler_->RequestWork("sim-2", "bound", 1, kStart_ms + 12'000).status, WorkStatus::kRefused);

  ASSERT_TRUE(store_->CapPages(0).ok());
  const ResultDecision stored = scheduler_->SubmitResult(Completed(trial, "bound"), kStart_ms + kLease_ms + 61'000);
  EXPECT_TRUE(stored.accepted) << stored.reason;
  EXPECT_FALSE(stored.retry_later);
  EXPECT_EQ(Stored(trial.id).state, TrialState::kCompleted);
}

// Group commit: results and requests of one round are stored by one commit. A full disk inside the
// group makes SQLite roll the whole transaction back: the result that hit it is deferred, every later
// call of the group is told to try again, the group's end reports the failure, nothing of it is stored,
// and the study is rebuilt from the database: its next proposals are those of a scheduler that never
// saw the group.
TEST_F(SchedulerTest, AFullDiskInsideAGroupStoresNothingOfItAndTheStudyIsRebuiltFromTheDatabase) {
  MustCreate(RandomStudyJson("bound", 10));
  const TrialRow first = MustRun("sim-1", "bound", 1), second = MustRun("sim-2", "bound", 1);
  std::unique_ptr<storage::ServerStore> twin_store = OpenStore();
  Scheduler twin(twin_store.get());
  MustCreate(&twin, RandomStudyJson("bound", 10));
  MustRun(&twin, "sim-1", "bound", 1);
  MustRun(&twin, "sim-2", "bound", 1);

  scheduler_->BeginGroup();
  const WorkDecision asked = scheduler_->RequestWork("sim-3", "bound", 1, kStart_ms + 11'000);
  EXPECT_EQ(asked.status, WorkStatus::kRun) << asked.reason;
  EXPECT_TRUE(scheduler_->SubmitResult(Completed(first, "bound"), kStart_ms + 11'000).accepted);
  ASSERT_TRUE(store_->CapPages(1).ok());
  const ResultDecision full = scheduler_->SubmitResult(Completed(second, "bound"), kStart_ms + 11'000);
  EXPECT_TRUE(full.retry_later) << full.reason;
  EXPECT_NE(full.reason.find("full"), std::string::npos) << full.reason;
  ASSERT_TRUE(store_->CapPages(0).ok());
  const ResultDecision later = scheduler_->SubmitResult(Completed(first, "bound"), kStart_ms + 11'000);
  EXPECT_TRUE(later.retry_later) << later.reason;
  EXPECT_FALSE(scheduler_->EndGroup(kStart_ms + 11'000).ok());

  EXPECT_EQ(Stored(first.id).state, TrialState::kIssued);
  EXPECT_EQ(Stored(second.id).state, TrialState::kIssued);
  Result<std::optional<TrialRow>> lost = store_->FindTrialForRequest("sim-3", 1);
  ASSERT_TRUE(lost.ok());
  EXPECT_FALSE(lost->has_value());
  EXPECT_EQ(EventCount("group_commit_failed"), 1);
  for (const char* agent : {"sim-3", "sim-4"})
    EXPECT_EQ(MustRun(agent, "bound", 1, kStart_ms + 12'000).parameters,
              MustRun(&twin, agent, "bound", 1, kStart_ms + 12'000).parameters)
        << agent;
  EXPECT_TRUE(scheduler_->SubmitResult(Completed(first, "bound"), kStart_ms + 13'000).accepted);
  EXPECT_TRUE(scheduler_->SubmitResult(Completed(second, "bound"), kStart_ms + 13'000).accepted);
  EXPECT_EQ(Stored(first.id).state, TrialState::kCompleted);
  EXPECT_EQ(Stored(second.id).state, TrialState::kCompleted);
}

// A group without failures stores everything at its end.
TEST_F(SchedulerTest, AGroupStoresItsResultsAndTrialsWhenItEnds) {
  MustCreate(RandomStudyJson("bound", 10));
  const TrialRow first = MustRun("sim-1", "bound", 1);
  scheduler_->BeginGroup();
  EXPECT_TRUE(scheduler_->SubmitResult(Completed(first, "bound"), kStart_ms + 11'000).accepted);
  const TrialRow second = MustRun("sim-2", "bound", 1, kStart_ms + 11'000);
  ASSERT_TRUE(scheduler_->EndGroup(kStart_ms + 11'000).ok());
  EXPECT_EQ(Stored(first.id).state, TrialState::kCompleted);
  EXPECT_EQ(Stored(second.id).state, TrialState::kIssued);
  EXPECT_EQ(EventCount("group_commit_failed"), 0);
}

// A real full disk at the group's commit (a small tmpfs, so this needs root; CI runs as root): nothing
// of the group is stored, and the scheduler's studies are rebuilt from the database, so its next
// proposals are those of a scheduler that never saw the group. The results are then stored when sent
// again.
TEST_F(SchedulerTest, AGroupWhoseCommitFailsLeavesNothingStoredAndTheStudyAsTheDatabaseHasIt) {
  char pattern[] = "/tmp/gaitopt-full-disk-XXXXXX";
  ASSERT_NE(::mkdtemp(pattern), nullptr);
  const std::string dir = pattern;
  if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=4m") != 0) {
    std::filesystem::remove(dir);
    GTEST_SKIP() << "cannot mount a tmpfs here (needs root): " << std::strerror(errno);
  }
  struct Unmount {
    std::string dir;
    ~Unmount() {
      ::umount2(dir.c_str(), MNT_DETACH);
      std::filesystem::remove(dir);
    }
  } unmount{dir};
  {
    Result<std::unique_ptr<storage::ServerStore>> opened =
        storage::ServerStore::Open(dir + "/server.db", storage::OpenMode::kReadWrite);
    ASSERT_TRUE(opened.ok()) << opened.message();
    std::unique_ptr<storage::ServerStore> store = std::move(opened).value();
    Scheduler scheduler(store.get());
    MustCreate(&scheduler, RandomStudyJson("bound", 10));
    const TrialRow first = MustRun(&scheduler, "sim-1", "bound", 1), second = MustRun(&scheduler, "sim-2", "bound", 1);

    // The same history on a scheduler that never sees the failed group.
    std::unique_ptr<storage::ServerStore> twin_store = OpenStore();
    Scheduler twin(twin_store.get());
    MustCreate(&twin, RandomStudyJson("bound", 10));
    MustRun(&twin, "sim-1", "bound", 1);
    MustRun(&twin, "sim-2", "bound", 1);

    // Leave a few KiB free: the group's pages (two 32 KB traces) reach the disk only at its commit.
    struct statvfs fs{};
    ASSERT_EQ(::statvfs(dir.c_str(), &fs), 0);
    const long long free_bytes = static_cast<long long>(fs.f_bavail) * static_cast<long long>(fs.f_frsize);
    const int filler = ::open((dir + "/filler").c_str(), O_CREAT | O_WRONLY, 0600);
    ASSERT_GE(filler, 0);
    ASSERT_EQ(::posix_fallocate(filler, 0, free_bytes - 8192), 0);
    ::close(filler);

    scheduler.BeginGroup();
    EXPECT_TRUE(scheduler.SubmitResult(Completed(scheduler, first, "bound"), kStart_ms + 11'000).accepted);
    EXPECT_TRUE(scheduler.SubmitResult(Completed(scheduler, second, "bound"), kStart_ms + 11'000).accepted);
    const TrialRow lost = MustRun(&scheduler, "sim-3", "bound", 1, kStart_ms + 11'000);
    const Status committed = scheduler.EndGroup(kStart_ms + 11'000);
    EXPECT_FALSE(committed.ok());
    EXPECT_NE(committed.message().find("full"), std::string::npos) << committed.message();

    std::filesystem::remove(dir + "/filler");
    for (const TrialRow& trial : {first, second}) {
      Result<std::optional<TrialRow>> stored = store->FindTrial(trial.id);
      ASSERT_TRUE(stored.ok() && stored->has_value());
      EXPECT_EQ((*stored)->state, TrialState::kIssued);
    }
    Result<std::optional<TrialRow>> issued = store->FindTrialForRequest("sim-3", 1);
    ASSERT_TRUE(issued.ok());
    EXPECT_FALSE(issued->has_value());
    // The point sim-3 was given and lost is proposed again, as by the twin.
    const TrialRow again = MustRun(&scheduler, "sim-3", "bound", 1, kStart_ms + 12'000);
    EXPECT_EQ(again.parameters, lost.parameters);
    EXPECT_EQ(again.parameters, MustRun(&twin, "sim-3", "bound", 1, kStart_ms + 12'000).parameters);
    EXPECT_EQ(MustRun(&scheduler, "sim-4", "bound", 1, kStart_ms + 12'000).parameters,
              MustRun(&twin, "sim-4", "bound", 1, kStart_ms + 12'000).parameters);
    EXPECT_TRUE(scheduler.SubmitResult(Completed(scheduler, first, "bound"), kStart_ms + 13'000).accepted);
    EXPECT_TRUE(scheduler.SubmitResult(Completed(scheduler, second, "bound"), kStart_ms + 13'000).accepted);
    Result<std::optional<TrialRow>> stored = store->FindTrial(first.id);
    ASSERT_TRUE(stored.ok() && stored->has_value());
    EXPECT_EQ((*stored)->state, TrialState::kCompleted);
  }
}

// A deferred result holds its trial's lease only while copies keep coming: when the agent falls silent
// (it died), the lease runs out as usual and the point is handed out again.
TEST_F(SchedulerTest, ADeferredTrialWhoseAgentFallsSilentIsAbandonedInTheEnd) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  ASSERT_TRUE(store_->CapPages(1).ok());
  EXPECT_TRUE(scheduler_->SubmitResult(Completed(trial, "bound"), kStart_ms + 11'000).retry_later);
  ASSERT_TRUE(store_->CapPages(0).ok());
  EXPECT_TRUE(scheduler_->ExpireLeases(kStart_ms + 11'000 + 60'000).empty());
  const std::vector<std::int64_t> abandoned = scheduler_->ExpireLeases(kStart_ms + 11'000 + 121'000);
  ASSERT_EQ(abandoned.size(), 1u);
  EXPECT_EQ(abandoned.front(), trial.id);
  EXPECT_EQ(Stored(trial.id).state, TrialState::kAbandoned);
}

TEST_F(SchedulerTest, RepeatedRequestGetsTheSameTrialAndToken) {
  const storage::StudyRow study = MustCreate(RandomStudyJson("bound", 5));
  const TrialRow first = MustRun("sim-1", "bound", 1);
  const TrialRow again = MustRun("sim-1", "bound", 1, kStart_ms + 500);
  EXPECT_EQ(again.id, first.id);
  EXPECT_EQ(again.lease_token, first.lease_token);
  EXPECT_EQ(again.parameters, first.parameters);
  EXPECT_EQ(Trials(study.id).size(), 1u);
}

TEST_F(SchedulerTest, RequestsBeyondTheBudgetWaitUntilTheStudyCompletes) {
  MustCreate(RandomStudyJson("bound", 2));
  const TrialRow a = MustRun("sim-a", "bound", 1);
  const TrialRow b = MustRun("sim-b", "bound", 1);
  EXPECT_EQ(scheduler_->RequestWork("sim-c", "bound", 1, kStart_ms).status, WorkStatus::kWait);
  MustComplete(scheduler_.get(), a, "bound");
  // One completed and one issued still fill the budget of 2.
  EXPECT_EQ(scheduler_->RequestWork("sim-c", "bound", 1, kStart_ms + 12'000).status, WorkStatus::kWait);
  const ResultDecision last = scheduler_->SubmitResult(Completed(b, "bound"), kStart_ms + 12'000);
  EXPECT_TRUE(last.accepted) << last.reason;
  EXPECT_TRUE(last.study_completed);
  const WorkDecision done = scheduler_->RequestWork("sim-c", "bound", 1, kStart_ms + 13'000);
  EXPECT_EQ(done.status, WorkStatus::kStudyComplete) << done.reason;
  EXPECT_FALSE(done.trial.has_value());
}

TEST_F(SchedulerTest, UnknownStudyIsRefusedByName) {
  MustCreate(RandomStudyJson("bound", 2));
  const WorkDecision work = scheduler_->RequestWork("sim-1", "bouncing", 1, kStart_ms);
  EXPECT_EQ(work.status, WorkStatus::kRefused);
  EXPECT_NE(work.reason.find("'bouncing'"), std::string::npos) << work.reason;
  EXPECT_FALSE(work.trial.has_value());
}

TEST_F(SchedulerTest, ExpiredLeaseIsAbandonedAndItsPointHandedOutAgain) {
  const storage::StudyRow study = MustCreate(RandomStudyJson("bound", 5));
  const TrialRow early = MustRun("sim-a", "bound", 1, kStart_ms);
  const TrialRow late = MustRun("sim-b", "bound", 1, kStart_ms + 5'000);
  EXPECT_TRUE(scheduler_->ExpireLeases(early.deadline_unix_ms - 1).empty());
  EXPECT_EQ(Stored(early.id).state, TrialState::kIssued);

  const std::vector<std::int64_t> expired = scheduler_->ExpireLeases(early.deadline_unix_ms + 1);
  EXPECT_EQ(expired, std::vector<std::int64_t>{early.id});
  EXPECT_EQ(Stored(early.id).state, TrialState::kAbandoned);
  EXPECT_NE(Stored(early.id).reason.find("lease expired"), std::string::npos) << Stored(early.id).reason;
  EXPECT_EQ(Stored(late.id).state, TrialState::kIssued);  // still in time
  EXPECT_EQ(scheduler_->RetryQueueLength("bound"), 1u);

  const TrialRow retry = MustRun("sim-c", "bound", 1, early.deadline_unix_ms + 2);
  EXPECT_EQ(retry.parameters, early.parameters);
  EXPECT_EQ(retry.retry_of, early.id);
  EXPECT_EQ(scheduler_->RetryQueueLength("bound"), 0u);
  // The next new request gets a fresh point from the optimiser.
  const TrialRow fresh = MustRun("sim-d", "bound", 1, early.deadline_unix_ms + 3);
  EXPECT_FALSE(fresh.retry_of.has_value());
  EXPECT_NE(fresh.parameters, early.parameters);
  EXPECT_EQ(Trials(study.id).size(), 4u);
}

TEST_F(SchedulerTest, NewRequestFromAnAgentHoldingATrialAbandonsTheOldTrial) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow old_trial = MustRun("sim-1", "bound", 1);
  const TrialRow next = MustRun("sim-1", "bound", 2, kStart_ms + 1'000);
  EXPECT_NE(next.id, old_trial.id);
  const TrialRow stored = Stored(old_trial.id);
  EXPECT_EQ(stored.state, TrialState::kAbandoned);
  EXPECT_NE(stored.reason.find("sim-1"), std::string::npos) << stored.reason;
  // The abandoned point is the first to run again.
  EXPECT_EQ(next.retry_of, old_trial.id);
  EXPECT_EQ(next.parameters, old_trial.parameters);
}

TEST_F(SchedulerTest, NewRequestDoesNotAbandonAnotherAgentsTrial) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow other = MustRun("sim-2", "bound", 1);
  MustRun("sim-1", "bound", 1);
  MustRun("sim-1", "bound", 2);
  EXPECT_EQ(Stored(other.id).state, TrialState::kIssued);
}

// --- Results -------------------------------------------------------------------------------------------

TEST_F(SchedulerTest, ValidResultIsStoredWithAFiniteCost) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  const TrialResult result = Completed(trial, "bound");
  const ResultDecision decision = scheduler_->SubmitResult(result, kStart_ms + 11'000);
  EXPECT_TRUE(decision.accepted) << decision.reason;
  EXPECT_FALSE(decision.duplicate);
  EXPECT_FALSE(decision.study_completed);
  const TrialRow stored = Stored(trial.id);
  EXPECT_EQ(stored.state, TrialState::kCompleted);
  ASSERT_TRUE(stored.metrics.has_value());
  EXPECT_TRUE(std::isfinite(stored.metrics->cost));
  EXPECT_NEAR(stored.metrics->speed_mps, std::hypot(0.25, 0.001), 1e-6);
  EXPECT_GT(stored.metrics->harmonic_score, 0.0);
  EXPECT_EQ(stored.metrics->energy_j, 120.0);
  ASSERT_TRUE(stored.metrics->specific_resistance.has_value());
  Result<std::optional<Trace>> trace = store_->LoadTrace(trial.id);
  ASSERT_TRUE(trace.ok() && trace->has_value());
  EXPECT_EQ((*trace)->z_m, result.outcome.trace.z_m);
  EXPECT_EQ((*trace)->sample_rate_hz, 100.0);
}

TEST_F(SchedulerTest, SecondIdenticalResultIsAnAcknowledgedDuplicateThatChangesNothing) {
  const storage::StudyRow study = MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  const TrialResult result = Completed(trial, "bound");
  ASSERT_TRUE(scheduler_->SubmitResult(result, kStart_ms + 11'000).accepted);
  const std::vector<TrialRow> before = Trials(study.id);
  const ResultDecision again = scheduler_->SubmitResult(result, kStart_ms + 12'000);
  EXPECT_TRUE(again.accepted);
  EXPECT_TRUE(again.duplicate);
  ExpectSameTrials(before, Trials(study.id));
  EXPECT_EQ(EventCount("result_duplicate"), 1);
  EXPECT_EQ(EventCount("trial_completed"), 1);
}

TEST_F(SchedulerTest, RejectsAWrongLeaseToken) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.lease_token ^= 1;
  ExpectRejected(trial, result, "lease token");
}

TEST_F(SchedulerTest, RejectsAnUnknownTrialId) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.trial_id = static_cast<std::uint64_t>(trial.id) + 1000;
  ExpectRejected(trial, result, "unknown trial");
}

TEST_F(SchedulerTest, RejectsAResultFromAnotherAgent) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.agent_id = "sim-2";
  ExpectRejected(trial, result, "belongs to agent sim-1");
}

TEST_F(SchedulerTest, RejectsAResultNamingAnotherStudy) {
  MustCreate(RandomStudyJson("bound", 5));
  MustCreate(RandomStudyJson("pronk", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.study = "pronk";
  ExpectRejected(trial, result, "not part of study 'pronk'");
  result.study = "missing";
  ExpectRejected(trial, result, "not part of study 'missing'");
}

TEST_F(SchedulerTest, RejectsANonFiniteHeightNamingTheVectorAndIndex) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.outcome.trace.z_m[417] = std::numeric_limits<double>::quiet_NaN();
  ExpectRejected(trial, result, "z_m[417]");
}

TEST_F(SchedulerTest, RejectsTheWrongNumberOfSamples) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  for (std::vector<double>* samples : {&result.outcome.trace.t_s, &result.outcome.trace.z_m, &result.outcome.trace.x_m, &result.outcome.trace.y_m})
    samples->pop_back();
  ExpectRejected(trial, result, "999 samples, expected 1000");
}

// --- Trials scored from an IMU (cost.height_source "imu") -------------------------------------------

// What an agent without motion capture sends: the planar track without heights, and the IMU's vertical
// acceleration at 500 Hz (the second derivative of HealthyTrace's height, exactly).
TrialResult FromImu(TrialResult result, const StudyConfig& config, const Point& point) {
  const double f = config.GaitAt(point).frequency_hz, w = 2.0 * std::numbers::pi * f;
  result.outcome.trace.z_m.clear();
  result.outcome.height_source = "imu";
  ImuTrace& imu = result.outcome.imu;
  imu.sample_rate_hz = 500.0;
  for (int k = 0; k < static_cast<int>(config.trial.duration_s * 500.0); ++k) {
    const double t = k / 500.0;
    imu.t_s.push_back(t);
    imu.accel_z_mps2.push_back(-0.01 * w * w * std::sin(w * t) - 0.003 * 4.0 * w * w * std::sin(2.0 * w * t));
  }
  return result;
}

TEST_F(SchedulerTest, AnImuStudyScoresTheAccelerationAndStoresItWithItsSource) {
  MustCreate(RandomStudyJson("imu", 5, R"(, "cost": {"height_source": "imu"})"));
  const TrialRow trial = MustRun("sim-1", "imu", 1);
  const StudyConfig& config = *scheduler_->FindConfig("imu");
  const TrialResult heights = Completed(trial, "imu");
  const TrialResult result = FromImu(heights, config, trial.parameters);
  const ResultDecision decision = scheduler_->SubmitResult(result, kStart_ms + 11'000);
  ASSERT_TRUE(decision.accepted) << decision.reason;
  const TrialRow stored = Stored(trial.id);
  ASSERT_TRUE(stored.metrics.has_value());
  EXPECT_EQ(stored.metrics->height_source, "imu");
  // S from the acceleration is the height's S (the same gait), and the speed comes from the track.
  Result<GaitMetrics> from_heights = ScoreTrace(heights.outcome.trace, config.GaitAt(trial.parameters).frequency_hz, config.cost);
  ASSERT_TRUE(from_heights.ok());
  EXPECT_NEAR(stored.metrics->harmonic_score, from_heights->harmonic_score, 0.05 * from_heights->harmonic_score);
  EXPECT_NEAR(stored.metrics->speed_mps, std::hypot(0.25, 0.001), 1e-6);
  Result<std::optional<ImuTrace>> imu = store_->LoadImuTrace(trial.id);
  ASSERT_TRUE(imu.ok() && imu->has_value()) << imu.message();
  EXPECT_EQ((*imu)->accel_z_mps2, result.outcome.imu.accel_z_mps2);
  EXPECT_EQ((*imu)->sample_rate_hz, 500.0);
  Result<std::optional<Trace>> trace = store_->LoadTrace(trial.id);
  ASSERT_TRUE(trace.ok() && trace->has_value()) << trace.message();
  EXPECT_TRUE((*trace)->z_m.empty());
  EXPECT_EQ((*trace)->x_m, result.outcome.trace.x_m);
}

TEST_F(SchedulerTest, AStudyRefusesATrialWhoseHeightSourceIsNotItsOwn) {
  MustCreate(RandomStudyJson("imu", 5, R"(, "cost": {"height_source": "imu"})"));
  MustCreate(RandomStudyJson("mocap", 5));
  const TrialRow on_imu = MustRun("sim-1", "imu", 1);
  ExpectRejected(on_imu, Completed(on_imu, "imu"), "the trial's height source is mocap, the study's cost.height_source is imu");
  const TrialRow on_mocap = MustRun("sim-2", "mocap", 1);
  ExpectRejected(on_mocap, FromImu(Completed(on_mocap, "mocap"), *scheduler_->FindConfig("mocap"), on_mocap.parameters),
                 "the trial's height source is imu, the study's cost.height_source is mocap");
  TrialResult unknown = Completed(on_mocap, "mocap");
  unknown.outcome.height_source = "sonar";
  ExpectRejected(on_mocap, unknown, "height_source 'sonar' is not mocap or imu");
  TrialResult stray = Completed(on_mocap, "mocap");
  stray.outcome.imu = FromImu(stray, *scheduler_->FindConfig("mocap"), on_mocap.parameters).outcome.imu;
  ExpectRejected(on_mocap, stray, "a motion-capture trial carries IMU samples");
}

// --- Speed sources: the track of motion capture or odometry, or an operator's measured distance -------

TEST_F(SchedulerTest, AnOperatorsDistanceIsTheSpeedOverTheScoredTimeAndIsStoredWithItsSource) {
  MustCreate(RandomStudyJson("floor", 5));
  const StudyConfig& config = *scheduler_->FindConfig("floor");
  const TrialRow trial = MustRun("robot-1", "floor", 1);
  TrialResult result = Completed(trial, "floor");
  const Result<GaitMetrics> tracked = ScoreTrace(result.outcome.trace, config.GaitAt(trial.parameters).frequency_hz, config.cost);
  ASSERT_TRUE(tracked.ok());
  result.outcome.speed_source = "operator";
  result.outcome.operator_distance_m = 2.4;
  const ResultDecision decision = scheduler_->SubmitResult(result, kStart_ms + 11'000);
  ASSERT_TRUE(decision.accepted) << decision.reason;
  const TrialRow stored = Stored(trial.id);
  ASSERT_TRUE(stored.metrics.has_value());
  const double speed = 2.4 / (config.trial.duration_s - config.cost.settle_s);
  EXPECT_EQ(stored.metrics->speed_source, "operator");
  EXPECT_EQ(stored.metrics->operator_distance_m, 2.4);
  EXPECT_DOUBLE_EQ(stored.metrics->speed_mps, speed);
  EXPECT_DOUBLE_EQ(stored.metrics->harmonic_score, tracked->harmonic_score);  // S is the trace's
  EXPECT_DOUBLE_EQ(stored.metrics->cost, -((1.0 - config.cost.alpha) * speed + config.cost.alpha * tracked->harmonic_score));
  ASSERT_TRUE(decision.cost.has_value());
  EXPECT_DOUBLE_EQ(*decision.cost, stored.metrics->cost);

  // Odometry: the track's speed, recorded as such.
  const TrialRow second = MustRun("robot-1", "floor", 2);
  TrialResult odometry = Completed(second, "floor");
  odometry.outcome.speed_source = "odometry";
  ASSERT_TRUE(scheduler_->SubmitResult(odometry, kStart_ms + 12'000).accepted);
  EXPECT_EQ(Stored(second.id).metrics->speed_source, "odometry");
  EXPECT_FALSE(Stored(second.id).metrics->operator_distance_m.has_value());
}

// A robot without motion capture: the IMU's acceleration, the trial's clock, no track, the operator's distance.
TEST_F(SchedulerTest, AnImuTrialWithoutATrackIsScoredFromTheOperatorsDistance) {
  MustCreate(RandomStudyJson("blind", 5, R"(, "cost": {"height_source": "imu"})"));
  const StudyConfig& config = *scheduler_->FindConfig("blind");
  const TrialRow trial = MustRun("robot-1", "blind", 1);
  TrialResult result = FromImu(Completed(trial, "blind"), config, trial.parameters);
  const Result<GaitMetrics> tracked = ScoreImuTrial(result.outcome.trace, result.outcome.imu,
                                                    config.GaitAt(trial.parameters).frequency_hz, config.cost);
  ASSERT_TRUE(tracked.ok()) << tracked.message();
  result.outcome.trace.x_m.clear();
  result.outcome.trace.y_m.clear();
  // Without the operator's distance a trial without a track is one of the wrong length.
  ExpectRejected(trial, result, "trace vectors t_s, x_m, y_m differ in length");
  result.outcome.speed_source = "operator";
  result.outcome.operator_distance_m = 3.0;
  const ResultDecision decision = scheduler_->SubmitResult(result, kStart_ms + 11'000);
  ASSERT_TRUE(decision.accepted) << decision.reason;
  const TrialRow stored = Stored(trial.id);
  EXPECT_DOUBLE_EQ(stored.metrics->harmonic_score, tracked->harmonic_score);
  EXPECT_DOUBLE_EQ(stored.metrics->speed_mps, 3.0 / (config.trial.duration_s - config.cost.settle_s));
  // What specific resistance divides the gait's energy by: the operator's speed over the whole gait.
  EXPECT_DOUBLE_EQ(stored.metrics->distance_m, 3.0 / (config.trial.duration_s - config.cost.settle_s) * config.trial.duration_s);
  Result<std::optional<Trace>> trace = store_->LoadTrace(trial.id);
  ASSERT_TRUE(trace.ok() && trace->has_value());
  EXPECT_TRUE((*trace)->x_m.empty() && (*trace)->z_m.empty());
  EXPECT_EQ((*trace)->t_s.size(), result.outcome.trace.t_s.size());
}

TEST_F(SchedulerTest, SpeedSourcesAndOperatorDistancesThatDoNotFitAreRefusedByName) {
  MustCreate(RandomStudyJson("floor", 5));
  const TrialRow trial = MustRun("robot-1", "floor", 1);
  TrialResult unknown = Completed(trial, "floor");
  unknown.outcome.speed_source = "pedometer";
  ExpectRejected(trial, unknown, "speed_source 'pedometer' is not mocap, odometry or operator");
  TrialResult missing = Completed(trial, "floor");
  missing.outcome.speed_source = "operator";
  ExpectRejected(trial, missing, "speed_source is operator, but the result carries no operator distance");
  TrialResult stray = Completed(trial, "floor");
  stray.outcome.operator_distance_m = 1.0;
  ExpectRejected(trial, stray, "a trial whose speed source is mocap carries an operator distance");
  for (double bad : {-0.5, 1e6, std::numeric_limits<double>::quiet_NaN()}) {
    TrialResult out_of_range = Completed(trial, "floor");
    out_of_range.outcome.speed_source = "operator";
    out_of_range.outcome.operator_distance_m = bad;
    ExpectRejected(trial, out_of_range, "is outside [0, 1000] m");
  }
}

// Finite samples near the largest double overflow the spectrum: the cost would not be finite, and the
// trial is refused instead of stored (the trial_result fuzz target found the IMU case).
TEST_F(SchedulerTest, ATraceWhoseValuesOverflowTheCostIsRefused) {
  MustCreate(RandomStudyJson("imu", 5, R"(, "cost": {"height_source": "imu"})"));
  MustCreate(RandomStudyJson("mocap", 5));
  const TrialRow on_imu = MustRun("sim-1", "imu", 1);
  TrialResult imu = FromImu(Completed(on_imu, "imu"), *scheduler_->FindConfig("imu"), on_imu.parameters);
  for (std::size_t k = 0; k < imu.outcome.imu.accel_z_mps2.size(); k += 2) imu.outcome.imu.accel_z_mps2[k] = 1e308;
  ExpectRejected(on_imu, imu, "the trace's values overflow the cost");
  // An operator's distance replaces the track's speed, but not the check of the track.
  TrialResult far = FromImu(Completed(on_imu, "imu"), *scheduler_->FindConfig("imu"), on_imu.parameters);
  far.outcome.speed_source = "operator";
  far.outcome.operator_distance_m = 2.0;
  far.outcome.trace.x_m.back() = 1e308;
  far.outcome.trace.x_m.front() = -1e308;
  ExpectRejected(on_imu, far, "the trace's values overflow the cost");
  const TrialRow on_mocap = MustRun("sim-2", "mocap", 1);
  TrialResult mocap = Completed(on_mocap, "mocap");
  for (std::size_t k = 0; k < mocap.outcome.trace.z_m.size(); k += 2) mocap.outcome.trace.z_m[k] = 1e308;
  ExpectRejected(on_mocap, mocap, "the trace's values overflow the cost");
}

TEST_F(SchedulerTest, AnImuTrialWithBadSamplesIsRefusedByName) {
  MustCreate(RandomStudyJson("imu", 5, R"(, "cost": {"height_source": "imu"})"));
  const TrialRow trial = MustRun("sim-1", "imu", 1);
  const StudyConfig& config = *scheduler_->FindConfig("imu");
  const TrialResult good = FromImu(Completed(trial, "imu"), config, trial.parameters);
  const auto with = [&](auto change) {
    TrialResult bad = good;
    change(bad.outcome);
    return bad;
  };
  ExpectRejected(trial, with([](TrialOutcome& o) { o.imu.accel_z_mps2[1234] = std::numeric_limits<double>::infinity(); }),
                 "IMU accel_z[1234]");
  ExpectRejected(trial, with([](TrialOutcome& o) { o.imu.accel_z_mps2.pop_back(); }), "IMU t_s has 5000 samples, accel_z 4999");
  ExpectRejected(trial, with([](TrialOutcome& o) { o.imu.sample_rate_hz = 20.0; }), "IMU rate 20 Hz is outside [50, 4000] Hz");
  // A rate that does not match the readings' clock.
  ExpectRejected(trial, with([](TrialOutcome& o) { o.imu.sample_rate_hz = 400.0; }), "IMU has 5000 samples, expected 4000");
  ExpectRejected(trial, with([](TrialOutcome& o) { for (double& t : o.imu.t_s) t += 1.7e9; }), "IMU t_s starts at");
  ExpectRejected(trial, with([](TrialOutcome& o) { std::swap(o.imu.t_s[10], o.imu.t_s[11]); }), "IMU t_s is not increasing at 11");
  ExpectRejected(trial, with([](TrialOutcome& o) { o.trace.z_m.assign(o.trace.t_s.size(), 0.1); }),
                 "an IMU trial's trace has no heights");
  ExpectRejected(trial, with([](TrialOutcome& o) { o.imu = {}; }), "IMU rate 0 Hz");
}

TEST_F(SchedulerTest, RejectsTheWrongSampleRate) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.outcome.trace.sample_rate_hz = 120.0;
  ExpectRejected(trial, result, "sample rate");
}

TEST_F(SchedulerTest, RejectsTimesThatDoNotIncrease) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.outcome.trace.t_s[300] = result.outcome.trace.t_s[299];
  ExpectRejected(trial, result, "t_s is not increasing at 300");
}

// A trace on the wall clock (t_s from 1.8e9) would silently skip the settle time; one on a clock that
// runs at the wrong speed spans the wrong time. Both are refused, naming the clock.
TEST_F(SchedulerTest, RejectsATraceWhoseClockIsNotTheTrials) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult wall = Completed(trial, "bound");
  for (double& t : wall.outcome.trace.t_s) t += 1.8e9;
  ExpectRejected(trial, wall, "trace t_s starts at 1.8e+09 s; a trial's clock starts at 0");
  TrialResult fast = Completed(trial, "bound");
  for (double& t : fast.outcome.trace.t_s) t *= 2.0;
  ExpectRejected(trial, fast, "trace t_s spans");
}

TEST_F(SchedulerTest, RejectsNegativeEnergy) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.outcome.energy_j = -1.0;
  ExpectRejected(trial, result, "energy_j");
}

TEST_F(SchedulerTest, RejectionEventNamesTheTrialAndTheReason) {
  const storage::StudyRow study = MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.lease_token ^= 1;
  ASSERT_FALSE(scheduler_->SubmitResult(result, kStart_ms + 11'000).accepted);
  Result<std::vector<storage::EventRow>> events = store_->Events(study.id);
  ASSERT_TRUE(events.ok());
  ASSERT_FALSE(events->empty());
  const storage::EventRow& event = events->back();
  EXPECT_EQ(event.kind, "result_rejected");
  EXPECT_EQ(event.agent_id, "sim-1");
  EXPECT_NE(event.detail.find(std::to_string(trial.id)), std::string::npos) << event.detail;
  EXPECT_NE(event.detail.find("lease token"), std::string::npos) << event.detail;
}

TEST_F(SchedulerTest, FailedOutcomeMarksTheTrialFailed) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.outcome.kind = OutcomeKind::kFailed;
  result.outcome.reason = "fell over";
  result.outcome.trace = Trace{};
  const ResultDecision decision = scheduler_->SubmitResult(result, kStart_ms + 11'000);
  EXPECT_TRUE(decision.accepted) << decision.reason;
  const TrialRow stored = Stored(trial.id);
  EXPECT_EQ(stored.state, TrialState::kFailed);
  EXPECT_NE(stored.reason.find("fell over"), std::string::npos) << stored.reason;
  EXPECT_FALSE(HasTrace(trial.id));
  EXPECT_EQ(scheduler_->RetryQueueLength("bound"), 0u);  // a failure is a verdict on the gait
}

TEST_F(SchedulerTest, AbortedOutcomeAbandonsTheTrialAndRunsItsPointAgain) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  TrialResult result = Completed(trial, "bound");
  result.outcome.kind = OutcomeKind::kAborted;
  result.outcome.reason = "operator skipped";
  result.outcome.trace = Trace{};
  const ResultDecision decision = scheduler_->SubmitResult(result, kStart_ms + 3'000);
  EXPECT_TRUE(decision.accepted) << decision.reason;
  EXPECT_EQ(Stored(trial.id).state, TrialState::kAbandoned);
  EXPECT_EQ(scheduler_->RetryQueueLength("bound"), 1u);
  const TrialRow again = MustRun("sim-2", "bound", 1, kStart_ms + 4'000);
  EXPECT_EQ(again.parameters, trial.parameters);
  EXPECT_EQ(again.retry_of, trial.id);
}

TEST_F(SchedulerTest, ResultForAnAbandonedTrialIsRejected) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  ASSERT_EQ(scheduler_->ExpireLeases(trial.deadline_unix_ms + 1).size(), 1u);
  const ResultDecision decision = scheduler_->SubmitResult(Completed(trial, "bound"), trial.deadline_unix_ms + 2);
  EXPECT_FALSE(decision.accepted);
  EXPECT_NE(decision.reason.find("abandoned"), std::string::npos) << decision.reason;
  EXPECT_FALSE(HasTrace(trial.id));
}

// --- Restart -------------------------------------------------------------------------------------------

// Runs the same history on a scheduler: a completed trial, a trial whose lease expired, one still
// issued. Returns the ids in issue order.
std::vector<TrialRow> RunHistory(Scheduler* scheduler) {
  std::vector<TrialRow> trials;
  EXPECT_TRUE(scheduler->CreateStudy(RandomStudyJson("bound", 10), kStart_ms).ok());
  auto run = [&](const std::string& agent, std::int64_t seq, std::int64_t now) {
    WorkDecision work = scheduler->RequestWork(agent, "bound", seq, now);
    EXPECT_EQ(work.status, WorkStatus::kRun) << work.reason;
    trials.push_back(work.trial.value_or(TrialRow{}));
  };
  run("sim-a", 1, kStart_ms);
  TrialResult result;
  result.agent_id = "sim-a";
  result.trial_id = static_cast<std::uint64_t>(trials[0].id);
  result.lease_token = trials[0].lease_token;
  result.study = "bound";
  result.outcome.kind = OutcomeKind::kCompleted;
  result.outcome.trace = HealthyTrace(*scheduler->FindConfig("bound"), trials[0].parameters);
  EXPECT_TRUE(scheduler->SubmitResult(result, kStart_ms + 11'000).accepted);
  run("sim-b", 1, kStart_ms + 12'000);
  run("sim-a", 2, kStart_ms + 20'000);
  // sim-b's lease (issued at +12 s) runs out at +27 s; sim-a's (issued at +20 s) not until +35 s.
  EXPECT_EQ(scheduler->ExpireLeases(kStart_ms + 30'000), std::vector<std::int64_t>{trials[1].id});
  return trials;
}

TEST_F(SchedulerTest, RestartedSchedulerContinuesWithTheSameNextPoints) {
  const std::vector<TrialRow> history = RunHistory(scheduler_.get());

  std::unique_ptr<storage::ServerStore> uninterrupted_store = OpenStore();
  Scheduler uninterrupted(uninterrupted_store.get());
  const std::vector<TrialRow> same_history = RunHistory(&uninterrupted);
  ASSERT_EQ(history.size(), same_history.size());
  for (std::size_t i = 0; i < history.size(); ++i) EXPECT_EQ(history[i].parameters, same_history[i].parameters);

  Scheduler restarted(store_.get());
  ASSERT_TRUE(restarted.Load(kStart_ms + 31'000).ok());
  ASSERT_NE(restarted.FindConfig("bound"), nullptr);
  EXPECT_EQ(restarted.RetryQueueLength("bound"), 1u);  // sim-b's abandoned point was not run again yet
  EXPECT_EQ(restarted.RetryQueueLength("bound"), uninterrupted.RetryQueueLength("bound"));

  // First the abandoned point, then the optimiser's next point: the same on both.
  for (int i = 0; i < 3; ++i) {
    const std::string agent = "sim-new-" + std::to_string(i);
    const TrialRow after_restart = MustRun(&restarted, agent, "bound", 1, kStart_ms + 32'000);
    const TrialRow without_restart = MustRun(&uninterrupted, agent, "bound", 1, kStart_ms + 32'000);
    EXPECT_EQ(after_restart.parameters, without_restart.parameters) << "request " << i;
    EXPECT_EQ(after_restart.retry_of.has_value(), without_restart.retry_of.has_value()) << "request " << i;
    if (i == 0) {
      EXPECT_EQ(after_restart.retry_of, history[1].id);
    } else {
      EXPECT_FALSE(after_restart.retry_of.has_value());
    }
  }
  EXPECT_EQ(restarted.RetryQueueLength("bound"), 0u);
}

TEST_F(SchedulerTest, RestartGivesIssuedTrialsTheGracePeriodAndStillAcceptsTheirResults) {
  MustCreate(RandomStudyJson("bound", 5));
  const TrialRow trial = MustRun("sim-1", "bound", 1);
  // The server was down past the trial's deadline.
  const std::int64_t restart_ms = trial.deadline_unix_ms + 60'000;
  Scheduler restarted(store_.get());
  ASSERT_TRUE(restarted.Load(restart_ms).ok());
  EXPECT_EQ(Stored(trial.id).deadline_unix_ms, restart_ms + 5'000);
  EXPECT_TRUE(restarted.ExpireLeases(restart_ms + 1'000).empty());
  const ResultDecision decision = restarted.SubmitResult(Completed(restarted, trial, "bound"), restart_ms + 2'000);
  EXPECT_TRUE(decision.accepted) << decision.reason;
  EXPECT_EQ(Stored(trial.id).state, TrialState::kCompleted);
}

TEST_F(SchedulerTest, RestartedCompletedStudyStillAcknowledgesALateDuplicateAndSaysItIsComplete) {
  const storage::StudyRow study = MustCreate(RandomStudyJson("bound", 2));
  const TrialRow first = MustRun("sim-1", "bound", 1);
  const TrialRow second = MustRun("sim-2", "bound", 1);
  MustComplete(scheduler_.get(), first, "bound");
  MustComplete(scheduler_.get(), second, "bound");
  const std::vector<TrialRow> before = Trials(study.id);

  // Loaded without its optimiser, which is built (by replay) only when a result arrives.
  Scheduler restarted(store_.get());
  ASSERT_TRUE(restarted.Load(kStart_ms + 20'000).ok());
  const ResultDecision again = restarted.SubmitResult(Completed(restarted, second, "bound"), kStart_ms + 21'000);
  EXPECT_TRUE(again.accepted) << again.reason;
  EXPECT_TRUE(again.duplicate);
  ExpectSameTrials(before, Trials(study.id));
  EXPECT_EQ(restarted.RequestWork("sim-3", "bound", 1, kStart_ms + 22'000).status, WorkStatus::kStudyComplete);
}

TEST_F(SchedulerTest, RestartedGridStudyContinuesWithTheNextArm) {
  const std::string grid = R"({"name": "grid", "algorithm": {"name": "grid"},
    "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 3}],
    "gait": {"sweep_rad": 1.0, "offset_rad": 0.0},
    "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})";
  MustCreate(grid);
  const TrialRow first = MustRun("sim-1", "grid", 1);
  MustComplete(scheduler_.get(), first, "grid");
  Scheduler restarted(store_.get());
  ASSERT_TRUE(restarted.Load(kStart_ms + 20'000).ok());
  const TrialRow second = MustRun(&restarted, "sim-1", "grid", 2, kStart_ms + 20'000);
  ASSERT_EQ(first.parameters.size(), 1u);
  ASSERT_EQ(second.parameters.size(), 1u);
  EXPECT_EQ(first.parameters[0], 0.2);
  EXPECT_DOUBLE_EQ(second.parameters[0], 0.5);
}

// A ucl study on a robot whose legs turn at most 40 rad/s: at 3.4 Hz the fast return of duty >= 0.65 needs
// more than that (8 of the 20 arms). The robot is never issued one; each is recorded once as a trial not
// run (failed, with the speeds in its reason, a gait_infeasible event), and ucl excludes it after that one
// failure. A restart replays the skipped proposals exactly.
TEST_F(SchedulerTest, GaitsFasterThanTheAgentsLegsAreRecordedNotRunAndNeverIssued) {
  const storage::StudyRow study = MustCreate(R"({"name": "limited", "budget": 12,
    "algorithm": {"name": "ucl", "seed": 5},
    "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 5},
              {"name": "sweep_rad", "lower": 0.5, "upper": 2.0, "steps": 4}],
    "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
    "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})");
  const StudyConfig& config = *scheduler_->FindConfig("limited");
  const LegSpeedLimit limit{50.0, 0.2};  // 40 rad/s usable
  int infeasible_arms = 0;
  for (int d = 0; d < 5; ++d)
    for (int s = 0; s < 4; ++s)
      infeasible_arms += limit.Allows(config.GaitAt({0.2 + 0.15 * d, 0.5 + 0.5 * s})) ? 0 : 1;
  ASSERT_EQ(infeasible_arms, 8);
  for (std::int64_t seq = 1; seq <= 12; ++seq) {
    WorkDecision work = scheduler_->RequestWork("robot", "limited", seq, kStart_ms, limit);
    ASSERT_EQ(work.status, WorkStatus::kRun) << work.reason;
    EXPECT_TRUE(limit.Allows(config.GaitAt(work.trial->parameters)))
        << "issued a gait needing " << PeakLegVelocity(config.GaitAt(work.trial->parameters)) << " rad/s";
    MustComplete(scheduler_.get(), *work.trial, "limited");
  }
  std::set<Point> skipped;
  int failed = 0;
  for (const TrialRow& trial : Trials(study.id)) {
    const bool feasible = limit.Allows(config.GaitAt(trial.parameters));
    if (trial.state == TrialState::kCompleted) {
      EXPECT_TRUE(feasible);
      continue;
    }
    ++failed;
    EXPECT_EQ(trial.state, TrialState::kFailed);
    EXPECT_FALSE(feasible);
    EXPECT_EQ(trial.agent_id, "robot");
    EXPECT_EQ(trial.reason.rfind("not run: the gait's clock needs ", 0), 0u) << trial.reason;
    EXPECT_NE(trial.reason.find("above agent robot's 40 rad/s (max_joint_velocity_rad_s 50 less torque_margin 0.2)"),
              std::string::npos)
        << trial.reason;
    EXPECT_TRUE(skipped.insert(trial.parameters).second) << "an infeasible arm was proposed twice";
  }
  EXPECT_GE(failed, 1) << "ucl never reached the infeasible region: the test shows nothing";
  EXPECT_EQ(EventCount("gait_infeasible"), failed);
  Scheduler restarted(store_.get());
  ASSERT_TRUE(restarted.Load(kStart_ms + 20'000).ok());
  EXPECT_EQ(EventCount("replay_mismatch"), 0);
}

// Without a limit (a simulation agent) every proposal is issued; with one that no gait meets, a request
// skips kMaxInfeasiblePerRequest proposals and answers wait, naming the limit.
TEST_F(SchedulerTest, AnAgentWithoutALimitGetsAnyGaitAndOneNoGaitMeetsWaits) {
  const storage::StudyRow study = MustCreate(RandomStudyJson("fast", 300));
  const StudyConfig& config = *scheduler_->FindConfig("fast");
  const LegSpeedLimit slow{10.0, 0.0};
  bool issued_one_beyond = false;
  for (std::int64_t seq = 1; seq <= 20; ++seq) {
    const TrialRow trial = MustRun("sim-1", "fast", seq);
    issued_one_beyond |= !slow.Allows(config.GaitAt(trial.parameters));
    MustComplete(scheduler_.get(), trial, "fast");
  }
  EXPECT_TRUE(issued_one_beyond);
  WorkDecision work = scheduler_->RequestWork("robot", "fast", 1, kStart_ms, {1.0, 0.0});
  EXPECT_EQ(work.status, WorkStatus::kWait);
  EXPECT_EQ(work.reason, "256 proposals in a row needed legs faster than 1 rad/s (agent robot's limit); asking again");
  EXPECT_EQ(EventCount("gait_infeasible"), Scheduler::kMaxInfeasiblePerRequest);
  int completed = 0;
  for (const TrialRow& trial : Trials(study.id)) completed += trial.state == TrialState::kCompleted ? 1 : 0;
  EXPECT_EQ(completed, 20);  // the skipped proposals do not count towards the budget
}

// A result whose feedback arrived late more often than the study's trial.max_late_feedback_fraction (5%
// by default) is stored, marked in its reason and with a timing_degraded event; one within it is not; an
// out-of-range share or an unknown energy source is refused.
TEST_F(SchedulerTest, ResultsWithLateFeedbackAreMarkedAndMalformedQualityFieldsRefused) {
  MustCreate(RandomStudyJson("timed", 5));
  const TrialRow late = MustRun("robot-1", "timed", 1);
  TrialResult result = Completed(late, "timed");
  result.outcome.energy_source = "joint-mechanical";
  result.outcome.late_feedback_fraction = 0.123;
  ASSERT_TRUE(scheduler_->SubmitResult(result, kStart_ms + 11'000).accepted);
  const TrialRow stored = Stored(late.id);
  EXPECT_EQ(stored.state, TrialState::kCompleted);
  EXPECT_EQ(stored.reason.rfind("timing degraded: 12.3% of the feedback arrived late (above "
                                "trial.max_late_feedback_fraction 5.0%)", 0), 0u) << stored.reason;
  EXPECT_EQ(stored.metrics->energy_source, "joint-mechanical");
  EXPECT_EQ(stored.metrics->late_feedback_fraction, 0.123);
  EXPECT_EQ(EventCount("timing_degraded"), 1);

  const TrialRow prompt = MustRun("robot-1", "timed", 2);
  result = Completed(prompt, "timed");
  result.outcome.late_feedback_fraction = 0.01;
  ASSERT_TRUE(scheduler_->SubmitResult(result, kStart_ms + 11'000).accepted);
  EXPECT_EQ(Stored(prompt.id).reason, "");
  EXPECT_EQ(EventCount("timing_degraded"), 1);

  const TrialRow bad = MustRun("robot-1", "timed", 3);
  for (double share : {-0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    result = Completed(bad, "timed");
    result.outcome.late_feedback_fraction = share;
    ExpectRejected(bad, result, "late_feedback_fraction must be in [0, 1]");
  }
  result = Completed(bad, "timed");
  result.outcome.energy_source = "vibes";
  ExpectRejected(bad, result, "energy_source 'vibes' is not battery, joint-mechanical or model-electrical");
  result.outcome.energy_source = "battery";
  result.outcome.energy_j.reset();
  ExpectRejected(bad, result, "energy_source without energy_j");
}

TEST(LegSpeedLimit, PeakVelocityAndValidity) {
  const BuehlerGait gait = BoundGait(2.0, 0.5, 1.0, 0.0);
  EXPECT_DOUBLE_EQ(PeakLegVelocity(gait), 2.0 * (2.0 * std::numbers::pi - 1.0) / 0.5);
  EXPECT_DOUBLE_EQ(PeakLegVelocity(BoundGait(2.0, 0.1, 1.0, 0.0)), 2.0 * 1.0 / 0.1);  // the slow sweep's
  EXPECT_TRUE(LegSpeedLimit{}.Allows(gait));
  EXPECT_TRUE((LegSpeedLimit{25.0, 0.0}.Allows(gait)));
  EXPECT_FALSE((LegSpeedLimit{25.0, 0.2}.Allows(gait)));  // 21.1 rad/s needed, 20 usable
  std::string why;
  EXPECT_FALSE((LegSpeedLimit{-1.0, 0.0}.Valid(&why)));
  EXPECT_NE(why.find("max_joint_velocity_rad_s must be in [0, 10000]"), std::string::npos);
  EXPECT_FALSE((LegSpeedLimit{10.0, 1.0}.Valid(&why)));
  EXPECT_NE(why.find("torque_margin must be in [0, 1)"), std::string::npos);
  EXPECT_FALSE((LegSpeedLimit{std::numeric_limits<double>::quiet_NaN(), 0.0}.Valid(&why)));
}

}  // namespace
}  // namespace gaitopt::server
