// Tests of the read verbs (query::AnswerQuery and the JSON views behind it): every document has the keys
// queries.h promises, `best` is the completed trial with the lowest cost, and unknown verbs and studies
// are refused by name.
#include "query/control.h"
#include "query/queries.h"
#include "query/posterior_snapshot.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/scheduler.h"

namespace gaitopt::server {
namespace {

TEST(PosteriorSnapshot, BinaryArraysRoundTripExactlyAndTheOldJsonFormatStillReads) {
  const std::vector<double> mean = {-1.5, 0.1 + 0.2, std::numeric_limits<double>::denorm_min(), 1e300};
  const std::vector<double> sd = {0.25, 0.5, 0.75, 1.0};
  const std::string bytes = query::EncodeSnapshot({{"arms", 4}, {"next_t", 7}, {"pending", {2, 3}}},
                                                  {{"mean_reward", mean}, {"sd_reward", sd}});
  EXPECT_EQ(bytes.rfind("gaitopt-posterior-snapshot 3\n", 0), 0u);
  // The arrays are the doubles themselves, the last one last.
  EXPECT_EQ(bytes.substr(bytes.size() - 32), std::string(reinterpret_cast<const char*>(sd.data()), 32));
  Result<nlohmann::json> decoded = query::DecodeSnapshot(bytes);
  ASSERT_TRUE(decoded.ok()) << decoded.message();
  EXPECT_EQ(decoded->at("format"), 3);
  EXPECT_EQ(decoded->at("next_t"), 7);
  EXPECT_EQ(decoded->at("pending"), nlohmann::json({2, 3}));
  EXPECT_EQ(decoded->at("mean_reward").get<std::vector<double>>(), mean);  // bit for bit
  EXPECT_EQ(decoded->at("sd_reward").get<std::vector<double>>(), sd);
  EXPECT_FALSE(decoded->contains("arrays"));
  Result<nlohmann::json> old = query::DecodeSnapshot(R"({"format": 2, "arms": 1, "mean_reward": [0.5]})");
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(old->at("mean_reward"), nlohmann::json({0.5}));
  for (const std::string& broken : {bytes.substr(0, bytes.size() - 1), bytes.substr(0, 20), std::string("{nope"),
                                    std::string("garbage"), std::string()}) {
    const Result<nlohmann::json> refused = query::DecodeSnapshot(broken);
    EXPECT_EQ(refused.code(), StatusCode::kCorruption) << broken.size();
    EXPECT_NE(refused.message().find("the stored posterior snapshot is not readable"), std::string::npos);
  }
}

using nlohmann::json;
using storage::TrialRow;

constexpr std::int64_t kStart_ms = 1'700'000'000'000;

const std::string kStudy = R"({"name": "bound", "algorithm": {"name": "random", "seed": 3}, "budget": 5,
  "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 13},
            {"name": "sweep_rad", "lower": 0.3, "upper": 2.5, "steps": 12}],
  "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
  "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})";

const std::vector<std::string> kTrialKeys = {"id",          "seq",          "state",           "agent_id",
                                             "parameters",  "issued_unix_ms", "finished_unix_ms", "retry_of",
                                             "reason",      "cost",         "speed_mps",       "harmonic_score",
                                             "reward",      "distance_m",   "energy_j",        "specific_resistance",
                                             "timing_jitter_s", "energy_source", "late_feedback_fraction", "height_source",
                                             "speed_source", "operator_distance_m"};

::testing::AssertionResult HasKeys(const json& object, const std::vector<std::string>& keys) {
  if (!object.is_object()) return ::testing::AssertionFailure() << "not an object: " << object.dump();
  for (const std::string& key : keys)
    if (!object.contains(key)) return ::testing::AssertionFailure() << "no \"" << key << "\" in " << object.dump();
  return ::testing::AssertionSuccess();
}

// A store with study "bound": three trials issued, two completed (the second one faster, hence with
// the lower cost), one still running; an empty study "idle"; and one agent.
class QueriesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::unique_ptr<storage::ServerStore>> store =
        storage::ServerStore::Open(":memory:", storage::OpenMode::kReadWrite);
    ASSERT_TRUE(store.ok()) << store.message();
    store_ = std::move(store).value();
    scheduler_ = std::make_unique<Scheduler>(store_.get());
    ASSERT_TRUE(scheduler_->CreateStudy(kStudy, kStart_ms).ok());
    std::string idle = kStudy;
    idle.replace(idle.find("\"bound\""), 7, "\"idle\"");
    ASSERT_TRUE(scheduler_->CreateStudy(idle, kStart_ms).ok());
    slow_ = Run("sim-a", 0.1);
    fast_ = Run("sim-b", 0.4);
    WorkDecision running = scheduler_->RequestWork("sim-c", "bound", 1, kStart_ms);
    ASSERT_EQ(running.status, WorkStatus::kRun) << running.reason;
    running_ = *running.trial;
    storage::AgentRow agent{"sim-a", "sim",     "lab-pc",  4242, "0.1.0", "idle", "bound", 0,
                            true,    kStart_ms, kStart_ms, "CN=sim-a,OU=sim,O=gaitopt-lab", kStart_ms + 1000, true};
    ASSERT_TRUE(store_->UpsertAgent(agent).ok());
  }

  TrialRow Run(const std::string& agent, double speed_mps) {
    WorkDecision work = scheduler_->RequestWork(agent, "bound", 1, kStart_ms);
    EXPECT_EQ(work.status, WorkStatus::kRun) << work.reason;
    const TrialRow trial = work.trial.value_or(TrialRow{});
    TrialResult result;
    result.agent_id = agent;
    result.trial_id = static_cast<std::uint64_t>(trial.id);
    result.lease_token = trial.lease_token;
    result.study = "bound";
    result.outcome.kind = OutcomeKind::kCompleted;
    result.outcome.trace.sample_rate_hz = 100.0;
    for (int i = 0; i < 1000; ++i) {
      const double t = i / 100.0;
      result.outcome.trace.t_s.push_back(t);
      result.outcome.trace.z_m.push_back(0.12 + 0.01 * std::sin(2.0 * std::numbers::pi * 3.4 * t));
      result.outcome.trace.x_m.push_back(speed_mps * t);
      result.outcome.trace.y_m.push_back(0.0);
    }
    const ResultDecision decision = scheduler_->SubmitResult(result, kStart_ms + 11'000);
    EXPECT_TRUE(decision.accepted) << decision.reason;
    return trial;
  }

  double StoredCost(std::int64_t trial_id) {
    Result<std::optional<TrialRow>> trial = store_->FindTrial(trial_id);
    EXPECT_TRUE(trial.ok() && trial->has_value() && (*trial)->metrics.has_value()) << trial_id;
    return trial.ok() && trial->has_value() && (*trial)->metrics ? (*trial)->metrics->cost : std::numeric_limits<double>::quiet_NaN();
  }

  json Ask(const std::string& verb, const std::string& body) {
    Result<json> answer = query::AnswerQuery(store_.get(), verb, body);
    EXPECT_TRUE(answer.ok()) << verb << ": " << answer.message();
    return answer.ok() ? *answer : json();
  }
  std::string Refusal(const std::string& verb, const std::string& body) {
    Result<json> answer = query::AnswerQuery(store_.get(), verb, body);
    EXPECT_FALSE(answer.ok()) << verb << " answered " << (answer.ok() ? answer->dump() : "");
    return answer.message();
  }

  std::unique_ptr<storage::ServerStore> store_;
  std::unique_ptr<Scheduler> scheduler_;
  TrialRow slow_, fast_, running_;
};

TEST_F(QueriesTest, StudyListCountsTrialsPerStudy) {
  json answer = Ask("study.list", "");
  ASSERT_TRUE(answer.contains("studies"));
  ASSERT_EQ(answer["studies"].size(), 2u);
  json& bound = answer["studies"][0];
  EXPECT_TRUE(HasKeys(bound, {"name", "algorithm", "state", "budget", "completed", "issued", "failed", "abandoned",
                              "best_cost"}));
  EXPECT_EQ(bound["name"], "bound");
  EXPECT_EQ(bound["algorithm"], "random");
  EXPECT_EQ(bound["state"], "running");
  EXPECT_EQ(bound["budget"], 5);
  EXPECT_EQ(bound["completed"], 2);
  EXPECT_EQ(bound["issued"], 1);
  EXPECT_EQ(bound["failed"], 0);
  EXPECT_EQ(bound["abandoned"], 0);
  EXPECT_EQ(bound["best_cost"].get<double>(), StoredCost(fast_.id));
  EXPECT_TRUE(answer["studies"][1]["best_cost"].is_null());
}

TEST_F(QueriesTest, StudyShowHasProgressBestAndConfig) {
  json answer = Ask("study.show", R"({"name": "bound"})");
  ASSERT_TRUE(answer.contains("study"));
  json& study = answer["study"];
  EXPECT_TRUE(HasKeys(study, {"name", "algorithm", "state", "seed", "budget", "created_unix_ms", "completed_unix_ms",
                              "progress", "best", "config"}));
  EXPECT_EQ(study["name"], "bound");
  EXPECT_EQ(study["seed"], 3);
  EXPECT_EQ(study["created_unix_ms"], kStart_ms);
  EXPECT_TRUE(study["completed_unix_ms"].is_null());
  EXPECT_TRUE(HasKeys(study["progress"], {"completed", "budget", "issued", "failed", "abandoned"}));
  EXPECT_EQ(study["progress"]["completed"], 2);
  EXPECT_EQ(study["progress"]["issued"], 1);
  EXPECT_TRUE(HasKeys(study["best"], kTrialKeys));
  EXPECT_EQ(study["best"]["id"], fast_.id);
  EXPECT_EQ(study["config"]["name"], "bound");
  EXPECT_EQ(study["config"]["space"].size(), 2u);
}

TEST_F(QueriesTest, TrialsListsEveryTrialInIssueOrderWithNamedParameters) {
  json answer = Ask("trials", R"({"name": "bound"})");
  EXPECT_EQ(answer["study"], "bound");
  EXPECT_EQ(answer["parameters"], json({"duty", "sweep_rad"}));
  ASSERT_EQ(answer["trials"].size(), 3u);
  const std::vector<TrialRow> expected = {slow_, fast_, running_};
  for (std::size_t i = 0; i < expected.size(); ++i) {
    json& trial = answer["trials"][i];
    EXPECT_TRUE(HasKeys(trial, kTrialKeys));
    EXPECT_EQ(trial["id"], expected[i].id);
    EXPECT_EQ(trial["seq"], i + 1);
    EXPECT_EQ(trial["agent_id"], expected[i].agent_id);
    EXPECT_EQ(trial["parameters"]["duty"].get<double>(), expected[i].parameters[0]);
    EXPECT_EQ(trial["parameters"]["sweep_rad"].get<double>(), expected[i].parameters[1]);
  }
  EXPECT_EQ(answer["trials"][0]["state"], "completed");
  EXPECT_TRUE(answer["trials"][0]["cost"].is_number());
  EXPECT_EQ(answer["trials"][2]["state"], "issued");
  EXPECT_TRUE(answer["trials"][2]["cost"].is_null());
  EXPECT_TRUE(answer["trials"][2]["finished_unix_ms"].is_null());
}

TEST_F(QueriesTest, BestIsTheCompletedTrialWithTheLowestCost) {
  json answer = Ask("best", R"({"name": "bound"})");
  EXPECT_EQ(answer["study"], "bound");
  ASSERT_TRUE(HasKeys(answer["best"], kTrialKeys));
  EXPECT_EQ(answer["best"]["id"], fast_.id);
  double lowest = std::numeric_limits<double>::infinity();
  Result<std::vector<TrialRow>> trials = store_->TrialsOfStudy(slow_.study_id);
  ASSERT_TRUE(trials.ok()) << trials.message();
  for (const TrialRow& trial : *trials)
    if (trial.metrics) lowest = std::min(lowest, trial.metrics->cost);
  EXPECT_EQ(answer["best"]["cost"].get<double>(), lowest);
  EXPECT_LT(answer["best"]["cost"].get<double>(), StoredCost(slow_.id));
}

TEST_F(QueriesTest, BestOfAStudyWithoutResultsIsNull) {
  json answer = Ask("best", R"({"name": "idle"})");
  EXPECT_EQ(answer["study"], "idle");
  EXPECT_TRUE(answer["best"].is_null());
}

TEST_F(QueriesTest, AgentsListsEveryField) {
  json answer = Ask("agents", "{}");
  ASSERT_EQ(answer["agents"].size(), 1u);
  json& agent = answer["agents"][0];
  EXPECT_TRUE(HasKeys(agent, {"id", "kind", "host", "pid", "version", "state", "study", "current_trial", "connected",
                              "first_seen_unix_ms", "last_seen_unix_ms", "identity", "identity_expires_unix_ms",
                              "authenticated"}));
  EXPECT_EQ(agent["identity"], "CN=sim-a,OU=sim,O=gaitopt-lab");
  EXPECT_EQ(agent["authenticated"], true);
  EXPECT_EQ(agent["id"], "sim-a");
  EXPECT_EQ(agent["kind"], "sim");
  EXPECT_EQ(agent["pid"], 4242);
  EXPECT_EQ(agent["connected"], true);
}

TEST_F(QueriesTest, TraceGivesTheStoredSamplesAndWhatItsPlotsNeed) {
  json answer = Ask("trace", json{{"trial_id", fast_.id}}.dump());
  EXPECT_TRUE(HasKeys(answer, {"study", "parameter_names", "trial", "gait", "cost_settings", "trace"}));
  EXPECT_EQ(answer["study"], "bound");
  EXPECT_EQ(answer["parameter_names"], json({"duty", "sweep_rad"}));
  EXPECT_EQ(answer["trial"]["id"], fast_.id);
  EXPECT_EQ(answer["gait"]["frequency_hz"], 3.4);
  EXPECT_EQ(answer["cost_settings"]["settle_s"], 2.0);
  Result<std::optional<Trace>> stored = store_->LoadTrace(fast_.id);
  ASSERT_TRUE(stored.ok() && stored->has_value());
  EXPECT_EQ(answer["trace"]["samples"], 1000);
  EXPECT_EQ(answer["trace"]["z_m"].get<std::vector<double>>(), (*stored)->z_m);
  EXPECT_EQ(answer["trace"]["x_m"].get<std::vector<double>>(), (*stored)->x_m);
}

TEST_F(QueriesTest, TraceRefusesUnknownTrialsTrialsWithoutATraceAndBadIds) {
  EXPECT_EQ(Refusal("trace", R"({"trial_id": 999})"), "no trial 999");
  EXPECT_EQ(Refusal("trace", json{{"trial_id", running_.id}}.dump()),
            "trial " + std::to_string(running_.id) + " has no stored trace (it is issued)");
  EXPECT_EQ(Refusal("trace", R"({"trial_id": "7"})"), "trace: trial_id must be an integer >= 1");
  EXPECT_EQ(Refusal("trace", R"({})"), "trace: trial_id must be an integer >= 1");
  EXPECT_EQ(Refusal("trace", R"({"trial_id": 0})"), "trace: trial_id must be an integer >= 1");
}

TEST_F(QueriesTest, EventsOfAStudyHaveTheDocumentedKeys) {
  json answer = Ask("events", R"({"name": "bound"})");
  EXPECT_EQ(answer["study"], "bound");
  ASSERT_FALSE(answer["events"].empty());
  for (json& event : answer["events"]) {
    EXPECT_TRUE(HasKeys(event, {"id", "unix_ms", "study_id", "trial_id", "agent_id", "kind", "detail"}));
    EXPECT_EQ(event["study_id"], slow_.study_id);
  }
  EXPECT_TRUE(Ask("events", "{}")["study"].is_null());
}

TEST_F(QueriesTest, UnknownVerbIsRefusedByName) {
  const std::string message = Refusal("study.delete", R"({"name": "bound"})");
  EXPECT_NE(message.find("unknown verb 'study.delete'"), std::string::npos) << message;
}

TEST_F(QueriesTest, UnknownStudyIsRefusedByName) {
  for (const char* verb : {"study.show", "trials", "best", "events"}) {
    const std::string message = Refusal(verb, R"({"name": "pronk"})");
    EXPECT_NE(message.find("no study named 'pronk'"), std::string::npos) << verb << ": " << message;
  }
}

TEST_F(QueriesTest, VerbsNeedingAStudyRefuseABodyWithoutName) {
  for (const char* verb : {"study.show", "trials", "best"}) {
    const std::string message = Refusal(verb, "{}");
    EXPECT_NE(message.find("needs a study name"), std::string::npos) << verb << ": " << message;
  }
}

TEST_F(QueriesTest, MalformedBodyIsRefused) {
  const std::string message = Refusal("trials", "[1, 2");
  EXPECT_NE(message.find("not a JSON object"), std::string::npos) << message;
}

}  // namespace
}  // namespace gaitopt::server
