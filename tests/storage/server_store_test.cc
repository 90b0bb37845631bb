#include "storage/server_store.h"
#include "storage/detail/schema.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>

namespace gaitopt::storage {
namespace {

// Runs each test on an in-memory database and on a file on disk.
class ServerStoreTest : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override {
    if (GetParam()) {
      std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
      for (char& c : name)
        if (c == '/') c = '_';
      path_ = (std::filesystem::temp_directory_path() /
               ("gaitopt-store-" + std::to_string(::getpid()) + "-" + name + ".db"))
                  .string();
      std::filesystem::remove(path_);
    } else {
      path_ = ":memory:";
    }
    store_ = Open();
  }
  void TearDown() override {
    if (store_) {
      Result<std::string> integrity = store_->IntegrityCheck();
      ASSERT_TRUE(integrity.ok()) << integrity.message();
      EXPECT_EQ(*integrity, "ok");
    }
    store_.reset();
    if (path_ != ":memory:") {
      std::filesystem::remove(path_);
      std::filesystem::remove(path_ + "-wal");
      std::filesystem::remove(path_ + "-shm");
    }
  }
  std::unique_ptr<ServerStore> Open(OpenMode mode = OpenMode::kReadWrite) {
    Result<std::unique_ptr<ServerStore>> store = ServerStore::Open(path_, mode);
    EXPECT_TRUE(store.ok()) << store.message();
    return store.ok() ? std::move(store).value() : nullptr;
  }
  // Closes the store, runs `sql` on the file (taking it back to an older schema) and opens it again, which
  // migrates it; the reopened store is checked to be at kSchemaVersion.
  void DowngradeAndReopen(const std::string& sql) {
    store_.reset();
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
    sqlite3_close(db);
    store_ = Open();
    ASSERT_NE(store_, nullptr);
    EXPECT_EQ(store_->schema_version(), kSchemaVersion);
  }
  StudyRow MakeStudy(const std::string& name, int budget) {
    StudyRow study;
    study.name = name;
    study.config_json = R"({"name":")" + name + R"("})";
    study.algorithm = "random";
    study.seed = 7;
    study.budget = budget;
    study.created_unix_ms = 1000;
    Result<StudyRow> created = store_->CreateStudy(study);
    EXPECT_TRUE(created.ok()) << created.message();
    return created.ok() ? *created : StudyRow{};
  }
  TrialRow Issue(std::int64_t study_id, const std::string& agent, std::int64_t request_seq) {
    NewTrial trial{study_id, {0.5, 1.25, -0.125}, agent, request_seq, 0xfedcba9876543210ULL, 5000, 1000, {}, {"duty", "sweep_rad", "offset_rad"}, TrialSource::kOptimizer, std::nullopt};
    Result<TrialRow> issued = store_->InsertIssuedTrial(trial);
    EXPECT_TRUE(issued.ok()) << issued.message();
    return issued.ok() ? *issued : TrialRow{};
  }
  static Trace MakeTrace() {
    Trace trace;
    trace.sample_rate_hz = 100.0;
    for (int i = 0; i < 300; ++i) {
      trace.t_s.push_back(i / 100.0);
      trace.z_m.push_back(0.1 + 0.01 * (i % 7));
      trace.x_m.push_back(0.003 * i);
      trace.y_m.push_back(0.0);
    }
    return trace;
  }

  std::string path_;
  std::unique_ptr<ServerStore> store_;
};

TEST_P(ServerStoreTest, NewDatabaseIsMigratedToCurrentSchema) {
  EXPECT_EQ(store_->schema_version(), kSchemaVersion);
}

TEST_P(ServerStoreTest, StudyNamesAreUnique) {
  MakeStudy("bound", 5);
  StudyRow again;
  again.name = "bound";
  again.config_json = "{}";
  again.algorithm = "grid";
  again.budget = 3;
  Result<StudyRow> duplicate = store_->CreateStudy(again);
  ASSERT_FALSE(duplicate.ok());
  EXPECT_EQ(duplicate.code(), StatusCode::kAlreadyExists);
  EXPECT_NE(duplicate.message().find("already exists"), std::string::npos);
  Result<std::vector<StudyRow>> studies = store_->ListStudies();
  ASSERT_TRUE(studies.ok());
  ASSERT_EQ(studies->size(), 1u);
  EXPECT_EQ(studies->front().algorithm, "random");
}

TEST_P(ServerStoreTest, IssuedTrialKeepsLeaseAndParametersExactly) {
  const StudyRow study = MakeStudy("bound", 5);
  const TrialRow issued = Issue(study.id, "sim-a", 1);
  Result<std::optional<TrialRow>> found = store_->FindTrial(issued.id);
  ASSERT_TRUE(found.ok() && found->has_value());
  const TrialRow& trial = **found;
  EXPECT_EQ(trial.seq, 1);
  EXPECT_EQ(trial.state, TrialState::kIssued);
  EXPECT_EQ(trial.lease_token, 0xfedcba9876543210ULL);
  EXPECT_EQ(trial.parameters, (std::vector<double>{0.5, 1.25, -0.125}));
  Result<std::optional<TrialRow>> by_request = store_->FindTrialForRequest("sim-a", 1);
  ASSERT_TRUE(by_request.ok() && by_request->has_value());
  EXPECT_EQ((*by_request)->id, issued.id);
  EXPECT_EQ(Issue(study.id, "sim-b", 1).seq, 2);
}

TEST_P(ServerStoreTest, CompletingTheLastTrialOfTheBudgetCompletesTheStudy) {
  const StudyRow study = MakeStudy("bound", 2);
  const TrialRow first = Issue(study.id, "sim-a", 1);
  const TrialRow second = Issue(study.id, "sim-b", 1);
  TrialMetrics metrics{-12.5, 0.4, 25.0, 12.5, 3.0, 40.0, 0.3, 0.0, "", std::nullopt, "", "mocap", "mocap", std::nullopt};
  Result<bool> done = store_->CompleteTrial(first.id, metrics, MakeTrace(), 2000);
  ASSERT_TRUE(done.ok()) << done.message();
  EXPECT_FALSE(*done);
  done = store_->CompleteTrial(second.id, metrics, MakeTrace(), 2100);
  ASSERT_TRUE(done.ok()) << done.message();
  EXPECT_TRUE(*done);
  Result<std::optional<StudyRow>> reread = store_->FindStudy("bound");
  ASSERT_TRUE(reread.ok() && reread->has_value());
  EXPECT_EQ((*reread)->state, StudyState::kCompleted);
}

// The counts an issue decision reads are kept by triggers; they follow every change of a trial's state,
// in this study only, and a study's deletion.
TEST_P(ServerStoreTest, TrialCountsFollowEveryStateChangeOfTheStudysTrials) {
  const StudyRow study = MakeStudy("counted", 10);
  const StudyRow other = MakeStudy("other", 10);
  auto counts = [&](std::int64_t id) {
    Result<ServerStore::TrialCounts> c = store_->CountTrials(id);
    EXPECT_TRUE(c.ok()) << c.message();
    return c.ok() ? std::pair{c->issued, c->completed} : std::pair{-1, -1};
  };
  EXPECT_EQ(counts(study.id), std::pair(0, 0));
  const TrialRow a = Issue(study.id, "sim-a", 1), b = Issue(study.id, "sim-b", 1), c = Issue(study.id, "sim-c", 1);
  Issue(other.id, "sim-d", 1);
  EXPECT_EQ(counts(study.id), std::pair(3, 0));
  EXPECT_EQ(counts(other.id), std::pair(1, 0));
  TrialMetrics metrics{-12.5, 0.4, 25.0, 12.5, 3.0, 40.0, 0.3, 0.0, "", std::nullopt, "", "mocap", "mocap", std::nullopt};
  ASSERT_TRUE(store_->CompleteTrial(a.id, metrics, MakeTrace(), 2000).ok());
  EXPECT_EQ(counts(study.id), std::pair(2, 1));
  ASSERT_TRUE(store_->EndTrial(b.id, TrialState::kFailed, "fell over", 2100).ok());
  ASSERT_TRUE(store_->EndTrial(c.id, TrialState::kAbandoned, "lease expired", 2200).ok());
  EXPECT_EQ(counts(study.id), std::pair(0, 1));
  // Refused changes leave the counts alone.
  EXPECT_FALSE(store_->CompleteTrial(a.id, metrics, MakeTrace(), 2300).ok());
  EXPECT_EQ(counts(study.id), std::pair(0, 1));
  EXPECT_EQ(counts(other.id), std::pair(1, 0));
  ASSERT_TRUE(store_->DeleteStudy(other.id, EventRow{0, 3000, std::nullopt, std::nullopt, "", "study_deleted", "other"}).ok());
  EXPECT_EQ(counts(study.id), std::pair(0, 1));
}

TEST_P(ServerStoreTest, CompletedTrialStoresTraceAndMetricsAndCannotCompleteTwice) {
  const StudyRow study = MakeStudy("bound", 5);
  const TrialRow trial = Issue(study.id, "sim-a", 1);
  TrialMetrics metrics{-12.5, 0.4, 25.0, 12.5, 3.0, 40.0, 0.3, 0.001, "joint-mechanical", 0.25, "timing degraded: test", "mocap", "mocap", std::nullopt};
  const Trace trace = MakeTrace();
  ASSERT_TRUE(store_->CompleteTrial(trial.id, metrics, trace, 2000).ok());
  Result<bool> again = store_->CompleteTrial(trial.id, metrics, trace, 2100);
  EXPECT_FALSE(again.ok());
  Result<std::optional<Trace>> stored = store_->LoadTrace(trial.id);
  ASSERT_TRUE(stored.ok() && stored->has_value());
  EXPECT_EQ((*stored)->z_m, trace.z_m);
  EXPECT_EQ((*stored)->x_m, trace.x_m);
  Result<std::optional<TrialRow>> row = store_->FindTrial(trial.id);
  ASSERT_TRUE(row.ok() && row->has_value() && (*row)->metrics.has_value());
  EXPECT_DOUBLE_EQ((*row)->metrics->cost, -12.5);
  EXPECT_DOUBLE_EQ(*(*row)->metrics->specific_resistance, 0.3);
  EXPECT_EQ((*row)->metrics->energy_source, "joint-mechanical");
  EXPECT_EQ((*row)->metrics->late_feedback_fraction, 0.25);
  EXPECT_EQ((*row)->reason, "timing degraded: test");
  EXPECT_EQ((*row)->finished_unix_ms, 2000);
}

TEST_P(ServerStoreTest, AbandonedTrialKeepsReasonAndEventsTellTheStory) {
  const StudyRow study = MakeStudy("bound", 5);
  const TrialRow trial = Issue(study.id, "sim-a", 1);
  ASSERT_TRUE(store_->EndTrial(trial.id, TrialState::kAbandoned, "lease expired", 6000).ok());
  EXPECT_FALSE(store_->EndTrial(trial.id, TrialState::kFailed, "too late", 6100).ok());
  Result<std::optional<TrialRow>> row = store_->FindTrial(trial.id);
  ASSERT_TRUE(row.ok() && row->has_value());
  EXPECT_EQ((*row)->state, TrialState::kAbandoned);
  EXPECT_EQ((*row)->reason, "lease expired");
  Result<std::vector<EventRow>> events = store_->Events(study.id);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 3u);
  EXPECT_EQ((*events)[0].kind, "study_created");
  EXPECT_EQ((*events)[1].kind, "trial_issued");
  EXPECT_EQ((*events)[1].detail, "seq 1: duty=0.5 sweep_rad=1.25 offset_rad=-0.125");  // named, readable
  EXPECT_EQ((*events)[2].kind, "trial_abandoned");
}

TEST_P(ServerStoreTest, AskAndTellStepsOrderTheHistory) {
  const StudyRow study = MakeStudy("bound", 5);
  const TrialRow a = Issue(study.id, "sim-a", 1);
  const TrialRow b = Issue(study.id, "sim-b", 1);
  TrialMetrics metrics{-1.0, 0.1, 2.0, 1.0, 1.0, std::nullopt, std::nullopt, 0.0, "", std::nullopt, "", "mocap", "mocap", std::nullopt};
  ASSERT_TRUE(store_->CompleteTrial(b.id, metrics, MakeTrace(), 2000).ok());
  ASSERT_TRUE(store_->CompleteTrial(a.id, metrics, MakeTrace(), 2100).ok());
  Result<std::vector<TrialRow>> trials = store_->TrialsOfStudy(study.id);
  ASSERT_TRUE(trials.ok());
  ASSERT_EQ(trials->size(), 2u);
  EXPECT_LT((*trials)[0].ask_step, (*trials)[1].ask_step);
  EXPECT_GT(*(*trials)[0].tell_step, *(*trials)[1].tell_step);
  EXPECT_FALSE((*trials)[0].metrics->energy_j.has_value());
}

TEST_P(ServerStoreTest, ExtendLeasesMovesOnlyEarlierIssuedDeadlines) {
  const StudyRow study = MakeStudy("bound", 5);
  const TrialRow a = Issue(study.id, "sim-a", 1);  // issued at 1000 with deadline 5000: a 4000 ms lease
  Result<int> extended = store_->ExtendLeases(study.id, 9000, 4000, 8000);
  ASSERT_TRUE(extended.ok());
  EXPECT_EQ(*extended, 1);
  EXPECT_EQ((*store_->FindTrial(a.id))->deadline_unix_ms, 9000);
  extended = store_->ExtendLeases(study.id, 7000, 4000, 8000);
  EXPECT_EQ(*extended, 0);
}

// Every restart re-graces issued trials, but each trial at most once: a second restart leaves a trial
// that an earlier one extended alone, so a dead agent's trial is abandoned in bounded time.
TEST_P(ServerStoreTest, ExtendLeasesReGracesATrialOnlyOnce) {
  const StudyRow study = MakeStudy("bound", 5);
  const TrialRow a = Issue(study.id, "sim-a", 1);
  ASSERT_EQ(*store_->ExtendLeases(study.id, 9000, 4000, 8000), 1);
  Result<int> again = store_->ExtendLeases(study.id, 14000, 4000, 13000);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(*again, 0);
  EXPECT_EQ((*store_->FindTrial(a.id))->deadline_unix_ms, 9000);
}

TEST_P(ServerStoreTest, AgentsAreUpsertedAndMarkedGone) {
  AgentRow agent{"sim-a", "sim", "host", 42, "0.1.0", "idle", "bound", 0, true, 100, 100, "", 0, false};
  ASSERT_TRUE(store_->UpsertAgent(agent).ok());
  agent.state = "running";
  agent.identity = "CN=sim,OU=sim,O=gaitopt-lab";
  agent.identity_expires_unix_ms = 5000;
  agent.authenticated = true;
  agent.last_seen_unix_ms = 200;
  ASSERT_TRUE(store_->UpsertAgent(agent).ok());
  ASSERT_TRUE(store_->MarkAgentDisconnected("sim-a", 300).ok());
  Result<std::vector<AgentRow>> agents = store_->ListAgents();
  ASSERT_TRUE(agents.ok());
  ASSERT_EQ(agents->size(), 1u);
  EXPECT_FALSE(agents->front().connected);
  EXPECT_EQ(agents->front().first_seen_unix_ms, 100);
  EXPECT_EQ(agents->front().last_seen_unix_ms, 300);
  EXPECT_EQ(agents->front().identity, "CN=sim,OU=sim,O=gaitopt-lab");
  EXPECT_EQ(agents->front().identity_expires_unix_ms, 5000);
  EXPECT_TRUE(agents->front().authenticated);
}

// Tests that reopen the database need it on disk.
using ServerStoreFileTest = ServerStoreTest;

TEST_P(ServerStoreFileTest, DataSurvivesReopeningAndReadOnlyCannotWrite) {
  const StudyRow study = MakeStudy("bound", 5);
  Issue(study.id, "sim-a", 1);
  store_.reset();
  store_ = Open(OpenMode::kReadOnly);
  ASSERT_NE(store_, nullptr);
  Result<std::vector<TrialRow>> trials = store_->TrialsOfStudy(study.id);
  ASSERT_TRUE(trials.ok());
  EXPECT_EQ(trials->size(), 1u);
  StudyRow other = study;
  other.name = "other";
  EXPECT_FALSE(store_->CreateStudy(other).ok());
}

TEST_P(ServerStoreFileTest, NewerSchemaIsRefusedByName) {
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version=99", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  Result<std::unique_ptr<ServerStore>> reopened = ServerStore::Open(path_, OpenMode::kReadWrite);
  ASSERT_FALSE(reopened.ok());
  EXPECT_NE(reopened.message().find("schema version 99"), std::string::npos);
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  const std::string restore = "PRAGMA user_version=" + std::to_string(kSchemaVersion);
  ASSERT_EQ(sqlite3_exec(db, restore.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  store_ = Open();
}

// What a downgrade below v12 drops: the speed source columns.
#define DROP_V12_COLUMNS "ALTER TABLE trials DROP COLUMN speed_source; ALTER TABLE trials DROP COLUMN operator_distance_m; "

TEST_P(ServerStoreFileTest, VersionOneDatabaseIsMigratedKeepingItsData) {
  store_.reset();
  std::filesystem::remove(path_);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, detail::kServerMigrations[0], nullptr, nullptr, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "PRAGMA user_version=1; INSERT INTO studies (name, config_json, algorithm, state, seed, "
                         "budget, created_unix_ms) VALUES ('old', '{}', 'random', 'running', 1, 3, 5)",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  store_ = Open();
  ASSERT_NE(store_, nullptr);
  EXPECT_EQ(store_->schema_version(), kSchemaVersion);
  Result<std::optional<StudyRow>> old = store_->FindStudy("old");
  ASSERT_TRUE(old.ok() && old->has_value());
  EXPECT_EQ((*old)->budget, 3);
  Result<std::optional<CalibrationRow>> none = store_->LatestCalibration((*old)->id);
  ASSERT_TRUE(none.ok()) << none.message();
  EXPECT_FALSE(none->has_value());
}

// A database from before the trial counts (v6) gets them counted from its trials by the migration.
TEST_P(ServerStoreFileTest, VersionSixDatabaseGetsItsTrialCountsOnMigration) {
  const StudyRow study = MakeStudy("old", 10);
  const TrialRow a = Issue(study.id, "sim-a", 1);
  Issue(study.id, "sim-b", 1);
  Issue(study.id, "sim-c", 1);
  TrialMetrics metrics{-12.5, 0.4, 25.0, 12.5, 3.0, 40.0, 0.3, 0.0, "", std::nullopt, "", "mocap", "mocap", std::nullopt};
  ASSERT_TRUE(store_->CompleteTrial(a.id, metrics, MakeTrace(), 2000).ok());
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  // Back to version 6 as it was: no triggers, no count columns, no model update plans (v8), no trial
  // quality columns (v10).
  ASSERT_EQ(sqlite3_exec(db,
                         "DROP TRIGGER trials_counted_on_insert; DROP TRIGGER trials_counted_on_update; "
                         "DROP TRIGGER trials_counted_on_delete; ALTER TABLE studies DROP COLUMN issued_trials; "
                         "ALTER TABLE studies DROP COLUMN completed_trials; ALTER TABLE model_updates DROP COLUMN plan; "
                         "ALTER TABLE trials DROP COLUMN energy_source; "
                         "ALTER TABLE trials DROP COLUMN late_feedback_fraction; "
                         "ALTER TABLE trials DROP COLUMN height_source; DROP TABLE imu_traces; " DROP_V12_COLUMNS "PRAGMA user_version=6",
                         nullptr, nullptr, nullptr),
            SQLITE_OK)
      << sqlite3_errmsg(db);
  sqlite3_close(db);
  store_ = Open();
  ASSERT_NE(store_, nullptr);
  EXPECT_EQ(store_->schema_version(), kSchemaVersion);
  Result<ServerStore::TrialCounts> counts = store_->CountTrials(study.id);
  ASSERT_TRUE(counts.ok()) << counts.message();
  EXPECT_EQ(counts->issued, 2);
  EXPECT_EQ(counts->completed, 1);
}

// v11: trials stored before IMUs were scored from heights, and say so; an IMU trial keeps its acceleration.
TEST_P(ServerStoreFileTest, VersionTenTrialsAreMotionCaptureTrialsAfterMigration) {
  const StudyRow study = MakeStudy("old", 10);
  const TrialRow a = Issue(study.id, "sim-a", 1);
  TrialMetrics metrics{-12.5, 0.4, 25.0, 12.5, 3.0, 40.0, 0.3, 0.0, "", std::nullopt, "", "mocap", "mocap", std::nullopt};
  ASSERT_TRUE(store_->CompleteTrial(a.id, metrics, MakeTrace(), 2000).ok());
  DowngradeAndReopen("ALTER TABLE trials DROP COLUMN height_source; DROP TABLE imu_traces; " DROP_V12_COLUMNS "PRAGMA user_version=10");
  Result<std::optional<TrialRow>> old = store_->FindTrial(a.id);
  ASSERT_TRUE(old.ok() && old->has_value() && (*old)->metrics.has_value());
  EXPECT_EQ((*old)->metrics->height_source, "mocap");
  EXPECT_FALSE(store_->LoadImuTrace(a.id)->has_value());

  const TrialRow b = Issue(study.id, "sim-b", 1);
  metrics.height_source = "imu";
  Trace track = MakeTrace();
  track.z_m.clear();
  const ImuTrace imu{500.0, {0.0, 0.002, 0.004}, {0.5, -0.25, 0.125}};
  ASSERT_TRUE(store_->CompleteTrial(b.id, metrics, track, 3000, imu).ok());
  Result<std::optional<ImuTrace>> stored = store_->LoadImuTrace(b.id);
  ASSERT_TRUE(stored.ok() && stored->has_value()) << stored.message();
  EXPECT_EQ((*stored)->accel_z_mps2, imu.accel_z_mps2);
  EXPECT_EQ((*stored)->t_s, imu.t_s);
  EXPECT_EQ((*store_->FindTrial(b.id))->metrics->height_source, "imu");
  Result<std::optional<Trace>> trace = store_->LoadTrace(b.id);
  ASSERT_TRUE(trace.ok() && trace->has_value()) << trace.message();
  EXPECT_TRUE((*trace)->z_m.empty());
  EXPECT_EQ((*trace)->x_m, track.x_m);
  // The schema refuses a source it does not know.
  metrics.height_source = "sonar";
  const TrialRow c = Issue(study.id, "sim-c", 1);
  EXPECT_FALSE(store_->CompleteTrial(c.id, metrics, MakeTrace(), 4000).ok());
  // A study with IMU trials can be deleted, and takes their accelerations with it.
  ASSERT_TRUE(store_->DeleteStudy(study.id, EventRow{0, 5000, std::nullopt, std::nullopt, "", "study_deleted", "old"}).ok());
  EXPECT_FALSE(store_->LoadImuTrace(b.id)->has_value());
}

// v12: trials stored before speed sources took their speed from motion capture; an operator's distance is kept.
TEST_P(ServerStoreFileTest, VersionElevenTrialsAreMotionCaptureSpeedsAfterMigration) {
  const StudyRow study = MakeStudy("old", 10);
  const TrialRow a = Issue(study.id, "sim-a", 1);
  TrialMetrics metrics{-12.5, 0.4, 25.0, 12.5, 3.0, 40.0, 0.3, 0.0, "", std::nullopt, "", "mocap", "mocap", std::nullopt};
  ASSERT_TRUE(store_->CompleteTrial(a.id, metrics, MakeTrace(), 2000).ok());
  DowngradeAndReopen(DROP_V12_COLUMNS "PRAGMA user_version=11");
  Result<std::optional<TrialRow>> old = store_->FindTrial(a.id);
  ASSERT_TRUE(old.ok() && old->has_value() && (*old)->metrics.has_value());
  EXPECT_EQ((*old)->metrics->speed_source, "mocap");
  EXPECT_FALSE((*old)->metrics->operator_distance_m.has_value());

  const TrialRow b = Issue(study.id, "sim-b", 1);
  metrics.speed_source = "operator";
  metrics.operator_distance_m = 3.25;
  ASSERT_TRUE(store_->CompleteTrial(b.id, metrics, MakeTrace(), 3000).ok());
  const TrialRow c = Issue(study.id, "sim-c", 1);
  metrics.speed_source = "odometry";
  metrics.operator_distance_m.reset();
  ASSERT_TRUE(store_->CompleteTrial(c.id, metrics, MakeTrace(), 3100).ok());
  EXPECT_EQ((*store_->FindTrial(b.id))->metrics->speed_source, "operator");
  EXPECT_EQ((*store_->FindTrial(b.id))->metrics->operator_distance_m, 3.25);
  EXPECT_EQ((*store_->FindTrial(c.id))->metrics->speed_source, "odometry");
  // The schema refuses a source it does not know.
  metrics.speed_source = "pedometer";
  const TrialRow d = Issue(study.id, "sim-d", 1);
  EXPECT_FALSE(store_->CompleteTrial(d.id, metrics, MakeTrace(), 4000).ok());
}

// v9: a ucl study stored before algorithm.exploration and algorithm.horizon existed ran the paper's index,
// and says so after the migration; one that states it, and the other algorithms' studies, keep their config unchanged.
TEST_P(ServerStoreFileTest, VersionEightUclStudiesKeepThePapersIndexOnMigration) {
  const auto create = [&](const std::string& name, const std::string& algorithm, const std::string& config) {
    StudyRow study;
    study.name = name;
    study.config_json = config;
    study.algorithm = algorithm;
    study.seed = 7;
    study.budget = 10;
    study.created_unix_ms = 1000;
    Result<StudyRow> created = store_->CreateStudy(study);
    EXPECT_TRUE(created.ok()) << created.message();
    return created.ok() ? created->id : 0;
  };
  const std::string old_ucl = R"({"name":"old","algorithm":{"name":"ucl","policy":"argmax","refit_every":1},"budget":10})";
  const std::string stated = R"({"name":"stated","algorithm":{"name":"ucl","exploration":0.25,"horizon":30,"failed_arms":"exclude"}})";
  const std::string random = R"({"name":"random","algorithm":{"name":"random"}})";
  const std::int64_t old_id = create("old", "ucl", old_ucl);
  const std::int64_t stated_id = create("stated", "ucl", stated);
  const std::int64_t random_id = create("random", "random", random);
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "ALTER TABLE trials DROP COLUMN energy_source; "
                         "ALTER TABLE trials DROP COLUMN late_feedback_fraction; "
                         "ALTER TABLE trials DROP COLUMN height_source; DROP TABLE imu_traces; " DROP_V12_COLUMNS "PRAGMA user_version=8",
                         nullptr, nullptr, nullptr),
            SQLITE_OK)
      << sqlite3_errmsg(db);
  sqlite3_close(db);
  store_ = Open();
  ASSERT_NE(store_, nullptr);
  EXPECT_EQ(store_->schema_version(), kSchemaVersion);
  const auto config_of = [&](std::int64_t id) {
    Result<std::optional<StudyRow>> row = store_->FindStudyById(id);
    EXPECT_TRUE(row.ok() && row->has_value());
    return row.ok() && row->has_value() ? nlohmann::json::parse((*row)->config_json) : nlohmann::json();
  };
  nlohmann::json expected = nlohmann::json::parse(old_ucl);
  expected["algorithm"]["exploration"] = 1.0;
  expected["algorithm"]["horizon"] = 0;
  expected["algorithm"]["failed_arms"] = "retry";
  EXPECT_EQ(config_of(old_id), expected);
  EXPECT_EQ(config_of(stated_id), nlohmann::json::parse(stated));
  EXPECT_EQ(config_of(random_id), nlohmann::json::parse(random));
}

// Group commit: what the methods store inside a batch is seen by another connection only once the
// batch commits; a method that fails inside it undoes only its own change; a batch given up undoes all.
TEST_P(ServerStoreFileTest, ABatchCommitsTogetherAndAFailureInsideItUndoesOnlyItsOwnChange) {
  const StudyRow study = MakeStudy("bound", 10);
  const TrialRow a = Issue(study.id, "sim-a", 1), b = Issue(study.id, "sim-b", 1);
  std::unique_ptr<ServerStore> reader = Open(OpenMode::kReadOnly);
  ASSERT_NE(reader, nullptr);
  auto state_seen = [&](std::int64_t trial_id) {
    Result<std::optional<TrialRow>> trial = reader->FindTrial(trial_id);
    EXPECT_TRUE(trial.ok() && trial->has_value());
    return trial.ok() && trial->has_value() ? (*trial)->state : TrialState::kAbandoned;
  };
  TrialMetrics metrics{-12.5, 0.4, 25.0, 12.5, 3.0, 40.0, 0.3, 0.0, "", std::nullopt, "", "mocap", "mocap", std::nullopt};
  {
    ServerStore::Batch batch(store_.get());
    ASSERT_TRUE(batch.begun().ok()) << batch.begun().message();
    ASSERT_TRUE(store_->CompleteTrial(a.id, metrics, MakeTrace(), 2000).ok());
    // b's completion fails inside the batch (a second completion of a): a's stays.
    EXPECT_FALSE(store_->CompleteTrial(a.id, metrics, MakeTrace(), 2050).ok());
    EXPECT_EQ((*store_->FindTrial(a.id))->state, TrialState::kCompleted);
    EXPECT_EQ(state_seen(a.id), TrialState::kIssued);  // not committed yet
    ASSERT_TRUE(store_->EndTrial(b.id, TrialState::kFailed, "fell over", 2100).ok());
    ASSERT_TRUE(batch.Commit().ok());
  }
  EXPECT_EQ(state_seen(a.id), TrialState::kCompleted);
  EXPECT_EQ(state_seen(b.id), TrialState::kFailed);
  Result<std::optional<Trace>> trace = reader->LoadTrace(a.id);
  ASSERT_TRUE(trace.ok() && trace->has_value());
  EXPECT_EQ((*trace)->z_m, MakeTrace().z_m);

  const TrialRow c = Issue(study.id, "sim-c", 1);
  {
    ServerStore::Batch batch(store_.get());
    ASSERT_TRUE(batch.begun().ok());
    ASSERT_TRUE(store_->CompleteTrial(c.id, metrics, MakeTrace(), 3000).ok());
    Issue(study.id, "sim-d", 1);
  }  // given up: neither is stored
  EXPECT_EQ((*store_->FindTrial(c.id))->state, TrialState::kIssued);
  Result<std::optional<TrialRow>> d = store_->FindTrialForRequest("sim-d", 1);
  ASSERT_TRUE(d.ok());
  EXPECT_FALSE(d->has_value());
  Result<ServerStore::TrialCounts> counts = store_->CountTrials(study.id);
  ASSERT_TRUE(counts.ok());
  EXPECT_EQ(counts->issued, 1);
  EXPECT_EQ(counts->completed, 1);
}

// A reader of a file no server has open creates nothing beside it (no -wal, no -shm), so it also works
// on a read-only file system, and it reads what was committed.
TEST_P(ServerStoreFileTest, ReadingAClosedFileCreatesNoFilesBesideIt) {
  MakeStudy("bound", 5);
  store_.reset();  // the last connection checkpoints and removes the WAL
  ASSERT_FALSE(std::filesystem::exists(path_ + "-wal"));
  ASSERT_FALSE(std::filesystem::exists(path_ + "-shm"));
  {
    std::unique_ptr<ServerStore> reader = Open(OpenMode::kReadOnly);
    ASSERT_NE(reader, nullptr);
    Result<std::vector<StudyRow>> studies = reader->ListStudies();
    ASSERT_TRUE(studies.ok()) << studies.message();
    EXPECT_EQ(studies->size(), 1u);
    EXPECT_FALSE(std::filesystem::exists(path_ + "-wal"));
    EXPECT_FALSE(std::filesystem::exists(path_ + "-shm"));
  }
  store_ = Open();
}

// A file whose pages after the first are zeroed (a damaged disk) is refused on a read-write open, as
// Corruption naming the file; a server never serves it.
TEST_P(ServerStoreFileTest, DamagedFileIsRefusedOnOpen) {
  const StudyRow study = MakeStudy("bound", 50);
  for (int i = 0; i < 40; ++i) Issue(study.id, "a", i + 1);
  store_.reset();
  std::filesystem::remove(path_ + "-wal");
  std::filesystem::remove(path_ + "-shm");
  const auto size = std::filesystem::file_size(path_);
  ASSERT_GT(size, 4096u * 3);
  {
    std::FILE* file = std::fopen(path_.c_str(), "r+b");
    ASSERT_NE(file, nullptr);
    std::fseek(file, 4096, SEEK_SET);
    const std::vector<char> zeros(size - 4096, 0);
    ASSERT_EQ(std::fwrite(zeros.data(), 1, zeros.size(), file), zeros.size());
    std::fclose(file);
  }
  Result<std::unique_ptr<ServerStore>> opened = ServerStore::Open(path_, OpenMode::kReadWrite);
  ASSERT_FALSE(opened.ok());
  EXPECT_EQ(opened.code(), StatusCode::kCorruption) << opened.message();
  EXPECT_NE(opened.message().find("database " + path_ + " is damaged"), std::string::npos) << opened.message();
}

// Rows a damaged or hand-edited file holds are refused as Corruption, naming the row, never guessed at.
TEST_P(ServerStoreFileTest, UndecodableRowsAreCorruptionNotGuesses) {
  const StudyRow study = MakeStudy("bound", 5);
  const TrialRow first = Issue(study.id, "a", 1);
  const TrialRow second = Issue(study.id, "a", 2);
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  const std::string damage = "PRAGMA ignore_check_constraints=ON; UPDATE trials SET state = 'lost' WHERE id = " +
                             std::to_string(first.id) + "; UPDATE trials SET parameters_json = '[0.5,,x]' WHERE id = " +
                             std::to_string(second.id) + ";";
  ASSERT_EQ(sqlite3_exec(db, damage.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  // The server refuses the file: its quick check sees the broken CHECK constraint...
  Result<std::unique_ptr<ServerStore>> served = ServerStore::Open(path_, OpenMode::kReadWrite);
  ASSERT_FALSE(served.ok());
  EXPECT_EQ(served.code(), StatusCode::kCorruption) << served.message();
  // ...and a reader that opens it anyway gets each bad row as Corruption.
  store_ = Open(OpenMode::kReadOnly);
  ASSERT_NE(store_, nullptr);

  Result<std::optional<TrialRow>> lost = store_->FindTrial(first.id);
  ASSERT_FALSE(lost.ok());
  EXPECT_EQ(lost.code(), StatusCode::kCorruption);
  EXPECT_NE(lost.message().find("state 'lost'"), std::string::npos) << lost.message();
  Result<std::optional<TrialRow>> garbled = store_->FindTrial(second.id);
  ASSERT_FALSE(garbled.ok());
  EXPECT_EQ(garbled.code(), StatusCode::kCorruption);
  EXPECT_NE(garbled.message().find("trial " + std::to_string(second.id)), std::string::npos) << garbled.message();
  Result<std::vector<TrialRow>> all = store_->TrialsOfStudy(study.id);
  ASSERT_FALSE(all.ok());
  EXPECT_EQ(all.code(), StatusCode::kCorruption);
  // The statement was reset on the error path: the next query on it works.
  Result<std::optional<StudyRow>> found = store_->FindStudy("bound");
  ASSERT_TRUE(found.ok()) << found.message();
  EXPECT_TRUE(found->has_value());
  store_.reset();  // TearDown checks integrity of the stores it is left; this one is damaged on purpose
}

TEST_P(ServerStoreTest, MissingStudyAndTrialCarryTheirCodes) {
  Result<std::int64_t> none = Status::NotFound("x");
  EXPECT_EQ(none.code(), StatusCode::kNotFound);
  const StudyRow study = MakeStudy("bound", 5);
  const TrialRow trial = Issue(study.id, "a", 1);
  ASSERT_TRUE(store_->EndTrial(trial.id, TrialState::kAbandoned, "lease expired", 2000).ok());
  Status again = store_->EndTrial(trial.id, TrialState::kFailed, "late", 3000);
  EXPECT_EQ(again.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(store_->EndTrial(trial.id, TrialState::kCompleted, "", 3000).code(), StatusCode::kInternal);
}

TEST_P(ServerStoreTest, LatestCalibrationIsTheNewestOfItsStudy) {
  const StudyRow study = MakeStudy("physical", 10);
  const StudyRow other = MakeStudy("other", 10);
  CalibrationRow first{0, study.id, 100, R"({"leg_mass_kg":0.04})", 2.0, 0.5, 8, "{}"};
  CalibrationRow second{0, study.id, 200, R"({"leg_mass_kg":0.06})", 1.0, 0.35, 8, "{}"};
  ASSERT_TRUE(store_->AddCalibration(first).ok());
  ASSERT_TRUE(store_->AddCalibration(second).ok());
  Result<std::optional<CalibrationRow>> latest = store_->LatestCalibration(study.id);
  ASSERT_TRUE(latest.ok() && latest->has_value());
  EXPECT_EQ((*latest)->gamma_json, second.gamma_json);
  EXPECT_DOUBLE_EQ((*latest)->rms, 0.35);
  EXPECT_FALSE(store_->LatestCalibration(other.id)->has_value());
  EXPECT_EQ(store_->Events(study.id)->back().kind, "calibration_stored");
}

TEST_P(ServerStoreTest, OnlyTheNewestPosteriorSnapshotKeepsItsBytes) {
  const StudyRow study = MakeStudy("ucl", 10);
  std::string bytes(1000, '\0');
  bytes[10] = '\x7f';
  ASSERT_TRUE(store_->StorePosterior({study.id, 1, R"({"noise":0.1})", "first", 10}).ok());
  ASSERT_TRUE(store_->StorePosterior({study.id, 2, R"({"noise":0.2})", bytes, 20}).ok());
  Result<std::optional<PosteriorRow>> latest = store_->LatestPosterior(study.id);
  ASSERT_TRUE(latest.ok() && latest->has_value()) << latest.message();
  EXPECT_EQ((*latest)->trial_count, 2);
  EXPECT_EQ((*latest)->snapshot, bytes);  // binary-safe, embedded NULs included
  Result<std::optional<PosteriorRow>> other = store_->LatestPosterior(study.id + 1);
  ASSERT_TRUE(other.ok());
  EXPECT_FALSE(other->has_value());
}

INSTANTIATE_TEST_SUITE_P(InMemoryAndOnDisk, ServerStoreTest, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "OnDisk" : "InMemory"; });
INSTANTIATE_TEST_SUITE_P(OnDisk, ServerStoreFileTest, ::testing::Values(true));

}  // namespace
}  // namespace gaitopt::storage
