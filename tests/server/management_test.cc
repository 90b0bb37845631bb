// Study management through the control verbs (AnswerControl): stop and resume, extend, archive, clone
// and delete, each with its success and its refusals, each recorded as an event naming who asked, and
// nothing stored changed by a refusal.
#include "server/control_verbs.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

#include "server/scheduler.h"

namespace gaitopt::server {
namespace {

using nlohmann::json;

constexpr std::int64_t kNow = 1'700'000'000'000;

json Study(const std::string& name, int budget) {
  json study = json::parse(R"({"algorithm": {"name": "random", "seed": 3},
    "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 13},
              {"name": "sweep_rad", "lower": 0.3, "upper": 2.5, "steps": 12}],
    "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
    "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})");
  study["name"] = name;
  study["budget"] = budget;
  return study;
}

class ManagementTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::unique_ptr<storage::ServerStore>> store =
        storage::ServerStore::Open(":memory:", storage::OpenMode::kReadWrite);
    ASSERT_TRUE(store.ok()) << store.message();
    store_ = std::move(store).value();
    scheduler_ = std::make_unique<Scheduler>(store_.get());
    ASSERT_TRUE(Ask("study.create", {{"study", Study("bound", 2)}}).ok());
  }

  Result<json> Ask(const std::string& verb, const json& body) {
    return AnswerControl(scheduler_.get(), store_.get(), verb, body.dump(), kNow, "cli-test-1");
  }
  json Show(const std::string& name) { return Ask("study.show", {{"name", name}}).value().at("study"); }

  WorkDecision Request(const std::string& agent, std::int64_t seq) {
    return scheduler_->RequestWork(agent, "bound", seq, kNow);
  }

  // Runs one trial of "bound" to completion for `agent`.
  void RunOne(const std::string& agent, std::int64_t seq) {
    WorkDecision work = Request(agent, seq);
    ASSERT_EQ(work.status, WorkStatus::kRun) << work.reason;
    TrialResult result;
    result.agent_id = agent;
    result.trial_id = static_cast<std::uint64_t>(work.trial->id);
    result.lease_token = work.trial->lease_token;
    result.study = "bound";
    result.outcome.kind = OutcomeKind::kCompleted;
    result.outcome.trace.sample_rate_hz = 100.0;
    for (int i = 0; i < 1000; ++i) {
      const double t = i / 100.0;
      result.outcome.trace.t_s.push_back(t);
      result.outcome.trace.z_m.push_back(0.12 + 0.01 * std::sin(2.0 * std::numbers::pi * 3.4 * t));
      result.outcome.trace.x_m.push_back(0.3 * t);
      result.outcome.trace.y_m.push_back(0.0);
    }
    ASSERT_TRUE(scheduler_->SubmitResult(result, kNow + 11'000).accepted);
  }

  std::vector<storage::EventRow> EventsOf(const std::string& kind) {
    std::vector<storage::EventRow> found;
    Result<std::vector<storage::EventRow>> events = store_->Events(std::nullopt);
    EXPECT_TRUE(events.ok()) << events.message();
    if (!events.ok()) return found;
    const std::vector<storage::EventRow> all = std::move(events).value();
    for (const storage::EventRow& event : all)
      if (event.kind == kind) found.push_back(event);
    return found;
  }

  std::unique_ptr<storage::ServerStore> store_;
  std::unique_ptr<Scheduler> scheduler_;
};

TEST_F(ManagementTest, StopHandsOutNoTrialsButLetsRunningOnesFinishAndResumeUndoesIt) {
  WorkDecision running = Request("a", 1);
  ASSERT_EQ(running.status, WorkStatus::kRun);
  Result<json> stopped = Ask("study.stop", {{"name", "bound"}});
  ASSERT_TRUE(stopped.ok()) << stopped.message();
  EXPECT_EQ(stopped->at("study").at("stopped"), true);
  WorkDecision waiting = Request("b", 1);
  EXPECT_EQ(waiting.status, WorkStatus::kWait);
  EXPECT_EQ(waiting.reason, "study 'bound' is stopped (gaitopt study resume bound)");
  EXPECT_EQ(Ask("study.stop", {{"name", "bound"}}).message(), "study 'bound' is already stopped");
  ASSERT_TRUE(Ask("study.resume", {{"name", "bound"}}).ok());
  EXPECT_EQ(Request("b", 2).status, WorkStatus::kRun);
  EXPECT_EQ(Ask("study.resume", {{"name", "bound"}}).message(), "study 'bound' is not stopped");
  const std::vector<storage::EventRow> events = EventsOf("study_stopped");
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].detail, "by cli-test-1");
  EXPECT_EQ(EventsOf("study_resumed").size(), 1u);
}

TEST_F(ManagementTest, ExtendRunsACompletedStudyAgainAndRefusesASmallerBudget) {
  RunOne("a", 1);
  RunOne("a", 2);
  ASSERT_EQ(Show("bound").at("state"), "completed");
  EXPECT_EQ(Request("a", 3).status, WorkStatus::kStudyComplete);
  EXPECT_EQ(Ask("study.extend", {{"name", "bound"}, {"budget", 2}}).message(),
            "study 'bound': the new budget 2 is not more than its budget 2");
  EXPECT_EQ(Ask("study.extend", {{"name", "bound"}, {"budget", "3"}}).message(),
            "study.extend: budget must be an integer in [1, 1000000]");
  Result<json> extended = Ask("study.extend", {{"name", "bound"}, {"budget", 3}});
  ASSERT_TRUE(extended.ok()) << extended.message();
  EXPECT_EQ(extended->at("study").at("state"), "running");
  EXPECT_EQ(extended->at("study").at("budget"), 3);
  EXPECT_EQ(extended->at("study").at("config").at("budget"), 3);
  RunOne("a", 3);
  EXPECT_EQ(Show("bound").at("state"), "completed");
  EXPECT_EQ(EventsOf("study_extended").at(0).detail, "budget 2 -> 3; by cli-test-1");
  // A restarted server rebuilds the extended study as it now is.
  Scheduler restarted(store_.get());
  ASSERT_TRUE(restarted.Load(kNow).ok());
  EXPECT_EQ(restarted.FindConfig("bound")->budget, 3);
}

TEST_F(ManagementTest, ArchiveHidesAStudyFromTheListUnlessAllIsAsked) {
  ASSERT_TRUE(Ask("study.archive", {{"name", "bound"}}).ok());
  EXPECT_TRUE(Ask("study.list", json::object())->at("studies").empty());
  const json all = Ask("study.list", {{"all", true}}).value();
  ASSERT_EQ(all.at("studies").size(), 1u);
  EXPECT_EQ(all.at("studies")[0].at("archived"), true);
  EXPECT_EQ(Ask("study.archive", {{"name", "bound"}}).message(), "study 'bound' is already archived");
  ASSERT_TRUE(Ask("study.unarchive", {{"name", "bound"}}).ok());
  EXPECT_EQ(Ask("study.list", json::object())->at("studies").size(), 1u);
}

TEST_F(ManagementTest, CloneReplacesDottedKeysAndRefusesWhatTheStudyFileWould) {
  Result<json> cloned = Ask("study.clone", {{"name", "bound"},
                                            {"new_name", "bound-2"},
                                            {"set", {{"budget", 7}, {"trial.duration_s", 20}}}});
  ASSERT_TRUE(cloned.ok()) << cloned.message();
  EXPECT_EQ(cloned->at("study").at("name"), "bound-2");
  EXPECT_EQ(cloned->at("study").at("budget"), 7);
  EXPECT_EQ(cloned->at("study").at("config").at("trial").at("duration_s"), 20.0);
  EXPECT_EQ(EventsOf("study_cloned").at(0).detail,
            "from 'bound' with budget = 7, trial.duration_s = 20; by cli-test-1");
  EXPECT_EQ(Ask("study.clone", {{"name", "bound"}, {"new_name", "bound-2"}}).message(),
            "a study named 'bound-2' already exists");
  EXPECT_EQ(Ask("study.clone", {{"name", "bound"}, {"new_name", "x"}, {"set", {{"trail.duration_s", 1}}}}).message(),
            "study clone: --set trail.duration_s: the study has no 'trail'");
  EXPECT_NE(Ask("study.clone", {{"name", "bound"}, {"new_name", "y"}, {"set", {{"budget", -1}}}}).message().find("budget"),
            std::string::npos);
  EXPECT_EQ(Ask("study.clone", {{"name", "nosuch"}, {"new_name", "z"}}).message(), "no study named 'nosuch'");
  EXPECT_EQ(Ask("study.list", json::object())->at("studies").size(), 2u);  // no half-made clones
}

// A ucl horizon equal to the budget (the default with a prior) follows a clone's new budget; another one, or
// one the clone sets, is the clone's.
TEST_F(ManagementTest, CloneOfAUclStudyCarriesItsHorizonWithItsBudget) {
  json ucl = json::parse(R"({"name": "h", "budget": 8, "algorithm": {"name": "ucl", "seed": 7, "horizon": 8},
    "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 5},
              {"name": "sweep_rad", "lower": 0.5, "upper": 2.0, "steps": 4}],
    "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
    "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})");
  ASSERT_TRUE(Ask("study.create", {{"study", ucl}}).ok());
  ucl["name"] = "h5";
  ucl["algorithm"]["horizon"] = 5;
  ASSERT_TRUE(Ask("study.create", {{"study", ucl}}).ok());
  const auto horizon_of = [&](const std::string& from, const json& set) {
    Result<json> cloned = Ask("study.clone", {{"name", from}, {"new_name", from + "-clone"}, {"set", set}});
    EXPECT_TRUE(cloned.ok()) << cloned.message();
    return cloned.ok() ? cloned->at("study").at("config").at("algorithm").at("horizon").get<int>() : -1;
  };
  EXPECT_EQ(horizon_of("h", {{"budget", 12}}), 12);
  EXPECT_EQ(horizon_of("h5", {{"budget", 12}}), 5);
  ASSERT_TRUE(Ask("study.delete", {{"name", "h-clone"}, {"yes", true}}).ok());
  EXPECT_EQ(horizon_of("h", {{"budget", 12}, {"algorithm.horizon", 3}}), 3);
}

TEST_F(ManagementTest, DeleteRemovesAStudyWithItsDataButNotARunningOneOrAPrior) {
  RunOne("a", 1);
  WorkDecision running = Request("a", 2);
  ASSERT_EQ(running.status, WorkStatus::kRun);
  EXPECT_EQ(Ask("study.delete", {{"name", "bound"}}).message(),
            "study.delete: removes the study and all its data; confirm with \"yes\": true");
  EXPECT_EQ(Ask("study.delete", {{"name", "bound"}, {"yes", true}}).message(),
            "study 'bound' has 1 trial(s) running; stop it and let them finish first");
  RunOne("a", 2);  // the same request: its trial completes
  ASSERT_EQ(Show("bound").at("state"), "completed");
  // A study another one is built on stays, and is not reopened either.
  json dependent = Study("dependent", 3);
  dependent["algorithm"] = {{"name", "annealing"}, {"seed", 1}};
  dependent["prior"] = {{"study", "bound"}};
  Result<json> created = Ask("study.create", {{"study", dependent}});
  ASSERT_TRUE(created.ok()) << created.message();
  EXPECT_EQ(Ask("study.delete", {{"name", "bound"}, {"yes", true}}).message(),
            "study 'bound' is the prior of 'dependent'; delete those first");
  EXPECT_EQ(Ask("study.extend", {{"name", "bound"}, {"budget", 5}}).message(),
            "study 'bound' is the prior of 'dependent'; clone it to run more trials");
  ASSERT_TRUE(Ask("study.delete", {{"name", "dependent"}, {"yes", true}}).ok());
  Result<json> deleted = Ask("study.delete", {{"name", "bound"}, {"yes", true}});
  ASSERT_TRUE(deleted.ok()) << deleted.message();
  EXPECT_EQ(deleted->at("deleted"), "bound");
  EXPECT_EQ(Ask("study.show", {{"name", "bound"}}).message(), "no study named 'bound'");
  EXPECT_EQ(Ask("study.delete", {{"name", "bound"}, {"yes", true}}).message(), "no study named 'bound'");
  EXPECT_TRUE(Ask("study.list", json::object())->at("studies").empty());
  // Its audit trail stays, unlinked; the deletion is recorded with who asked.
  const std::vector<storage::EventRow> events = EventsOf("study_deleted");
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1].detail, "study 'bound' (random, 2 completed trials) deleted; by cli-test-1");
  EXPECT_FALSE(EventsOf("study_created").at(0).study_id.has_value());
  EXPECT_EQ(store_->IntegrityCheck().value(), "ok");
  // The name is free again.
  EXPECT_TRUE(Ask("study.create", {{"study", Study("bound", 2)}}).ok());
}

TEST_F(ManagementTest, EnqueueRunsTheQueuedGaitNextMarkedAsEnqueued) {
  Result<json> queued = Ask("study.enqueue", {{"name", "bound"}, {"gait", {{"sweep_rad", 1.1}, {"duty", 0.35}}}});
  ASSERT_TRUE(queued.ok()) << queued.message();
  const json& queue = queued->at("study").at("queued");
  ASSERT_EQ(queue.size(), 1u);
  EXPECT_EQ(queue[0].at("parameters"), (json{{"duty", 0.35}, {"sweep_rad", 1.1}}));
  EXPECT_EQ(queue[0].at("requested_by"), "cli-test-1");
  EXPECT_EQ(EventsOf("gait_enqueued").at(0).detail, "duty=0.35 sweep_rad=1.1; by cli-test-1");
  // The budget has one more trial to hand out than is queued, and no more.
  EXPECT_EQ(Ask("study.enqueue", {{"name", "bound"}, {"gait", {{"duty", 0.4}, {"sweep_rad", 1.0}}}}).message(), "");
  EXPECT_EQ(Ask("study.enqueue", {{"name", "bound"}, {"gait", {{"duty", 0.5}, {"sweep_rad", 1.0}}}}).message(),
            "study enqueue: study 'bound' has 2 trial(s) of its budget left to hand out and 2 gait(s) queued; raise "
            "its budget first (gaitopt study extend)");
  WorkDecision first = Request("a", 1);
  ASSERT_EQ(first.status, WorkStatus::kRun) << first.reason;
  EXPECT_EQ(first.trial->parameters, (Point{0.35, 1.1}));
  EXPECT_EQ(first.trial->source, storage::TrialSource::kEnqueued);
  EXPECT_EQ(Show("bound").at("queued").size(), 1u);
  // A restarted server keeps the rest of the queue.
  Scheduler restarted(store_.get());
  ASSERT_TRUE(restarted.Load(kNow).ok());
  WorkDecision second = restarted.RequestWork("b", "bound", 1, kNow);
  ASSERT_EQ(second.status, WorkStatus::kRun) << second.reason;
  EXPECT_EQ(second.trial->parameters, (Point{0.4, 1.0}));
  EXPECT_TRUE(Show("bound").at("queued").empty());
  const json trials = Ask("trials", {{"name", "bound"}}).value().at("trials");
  EXPECT_EQ(trials[0].at("source"), "enqueued");
  EXPECT_EQ(trials[1].at("source"), "enqueued");
  EXPECT_NE(EventsOf("trial_issued").at(0).detail.find("(enqueued)"), std::string::npos);
}

TEST_F(ManagementTest, EnqueueAndTellRefuseAGaitOutsideTheStudyByName) {
  const auto refusal = [this](const json& gait) {
    return Ask("study.enqueue", {{"name", "bound"}, {"gait", gait}}).message();
  };
  EXPECT_EQ(refusal({{"dutty", 0.5}, {"sweep_rad", 1.0}}),
            "study enqueue: study 'bound': the study does not search 'dutty' (its parameters: duty, sweep_rad); did "
            "you mean 'duty'?");
  EXPECT_EQ(refusal({{"duty", 0.5}}), "study enqueue: study 'bound': the gait gives no sweep_rad (needs duty, sweep_rad)");
  EXPECT_EQ(refusal({{"duty", 0.9}, {"sweep_rad", 1.0}}),
            "study enqueue: study 'bound': duty = 0.9 is outside the study's range [0.2, 0.8]");
  EXPECT_EQ(refusal({{"duty", "half"}, {"sweep_rad", 1.0}}), "study enqueue: study 'bound': duty must be a finite number");
  EXPECT_EQ(refusal(json()), "study enqueue: study 'bound': the gait must name every searched parameter (duty, sweep_rad)");
  EXPECT_EQ(Ask("study.enqueue", {{"name", "nosuch"}, {"gait", {{"duty", 0.5}}}}).message(), "no study named 'nosuch'");
  EXPECT_EQ(Ask("study.tell", {{"name", "bound"}, {"gait", {{"duty", 0.5}, {"sweep_rad", 1.0}}}}).message(),
            "study.tell: needs cost, the measured cost (a number; lower is better)");
  EXPECT_EQ(Ask("study.tell", {{"name", "bound"}, {"gait", {{"duty", 0.5}, {"sweep_rad", 1.0}}}, {"cost", 1.0},
                               {"speed_mps", "fast"}})
                .message(),
            "study.tell: speed_mps must be a number");
  EXPECT_EQ(Ask("study.tell", {{"name", "bound"}, {"gait", {{"duty", 0.1}, {"sweep_rad", 1.0}}}, {"cost", 1.0}}).message(),
            "study tell: study 'bound': duty = 0.1 is outside the study's range [0.2, 0.8]");
  // Nothing was stored by a refusal.
  EXPECT_TRUE(Show("bound").at("queued").empty());
  EXPECT_TRUE(Ask("trials", {{"name", "bound"}}).value().at("trials").empty());
  EXPECT_TRUE(EventsOf("gait_enqueued").empty());
  EXPECT_TRUE(EventsOf("result_told").empty());
}

TEST_F(ManagementTest, TellRecordsAManualResultThatCountsTowardsTheBudget) {
  Result<json> told = Ask("study.tell", {{"name", "bound"},
                                         {"gait", {{"duty", 0.5}, {"sweep_rad", 1.3}}},
                                         {"cost", -12.5},
                                         {"speed_mps", 0.4}});
  ASSERT_TRUE(told.ok()) << told.message();
  const json trial = Ask("trials", {{"name", "bound"}}).value().at("trials").at(0);
  EXPECT_EQ(trial.at("id"), told->at("trial_id"));
  EXPECT_EQ(trial.at("source"), "manual");
  EXPECT_EQ(trial.at("state"), "completed");
  EXPECT_EQ(trial.at("agent_id"), "");
  EXPECT_EQ(trial.at("cost"), -12.5);
  EXPECT_EQ(trial.at("reward"), 12.5);
  EXPECT_EQ(trial.at("speed_mps"), 0.4);
  EXPECT_TRUE(trial.at("harmonic_score").is_null());
  EXPECT_TRUE(trial.at("distance_m").is_null());
  EXPECT_EQ(trial.at("reason"), "measured by hand; entered by cli-test-1");
  EXPECT_EQ(EventsOf("result_told").at(0).detail, "duty=0.5 sweep_rad=1.3: cost -12.5, speed 0.4 m/s; by cli-test-1");
  // It is the study's best measured gait (random recommends the best measured one).
  EXPECT_EQ(told->at("study").at("best").at("id"), told->at("trial_id"));
  EXPECT_EQ(Ask("trace", {{"trial_id", told->at("trial_id")}}).message(),
            "trial 1 has no trace: it is a result measured by hand (study tell)");
  // The second result reaches the budget of 2: the study completes, and takes no more.
  ASSERT_TRUE(Ask("study.tell", {{"name", "bound"}, {"gait", {{"duty", 0.6}, {"sweep_rad", 1.3}}}, {"cost", -3}}).ok());
  EXPECT_EQ(Show("bound").at("state"), "completed");
  EXPECT_EQ(Ask("study.tell", {{"name", "bound"}, {"gait", {{"duty", 0.6}, {"sweep_rad", 1.3}}}, {"cost", -3}}).message(),
            "study tell: study 'bound' is complete; raise its budget first (gaitopt study extend bound --budget N)");
  EXPECT_EQ(Ask("study.enqueue", {{"name", "bound"}, {"gait", {{"duty", 0.6}, {"sweep_rad", 1.3}}}}).message(),
            "study enqueue: study 'bound' is complete; raise its budget first (gaitopt study extend bound --budget N)");
}

TEST_F(ManagementTest, UclTakesQueuedAndToldGaitsOnItsGridAndReplaysThemAfterARestart) {
  json ucl = json::parse(R"({"name": "grid-ucl", "budget": 8, "algorithm": {"name": "ucl", "seed": 7},
    "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 5},
              {"name": "sweep_rad", "lower": 0.5, "upper": 2.0, "steps": 4}],
    "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
    "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})");
  ASSERT_TRUE(Ask("study.create", {{"study", ucl}}).ok());
  EXPECT_EQ(Ask("study.tell", {{"name", "grid-ucl"}, {"gait", {{"duty", 0.47}, {"sweep_rad", 1.0}}}, {"cost", -9}}).message(),
            "study tell: study 'grid-ucl': duty = 0.47 is not on the study's grid (5 values from 0.2 to 0.8); the "
            "nearest are 0.35 and 0.5");
  ASSERT_TRUE(Ask("study.tell", {{"name", "grid-ucl"}, {"gait", {{"duty", 0.5}, {"sweep_rad", 1.0}}}, {"cost", -9}}).ok());
  const std::int64_t study_id = store_->FindStudy("grid-ucl").value()->id;
  Result<std::optional<storage::PosteriorRow>> posterior = store_->LatestPosterior(study_id);
  ASSERT_TRUE(posterior.ok() && posterior->has_value());
  EXPECT_EQ((*posterior)->trial_count, 1);  // the told result is in the model
  ASSERT_TRUE(Ask("study.enqueue", {{"name", "grid-ucl"}, {"gait", {{"duty", 0.35}, {"sweep_rad", 2.0}}}}).ok());
  std::vector<Point> issued;
  for (const char* agent : {"a", "b", "c"}) {
    WorkDecision work = scheduler_->RequestWork(agent, "grid-ucl", 1, kNow);
    ASSERT_EQ(work.status, WorkStatus::kRun) << work.reason;
    issued.push_back(work.trial->parameters);
    if (issued.size() == 1) {
      EXPECT_NEAR(work.trial->parameters.at(0), 0.35, 1e-15);  // the grid's value
      EXPECT_EQ(work.trial->parameters.at(1), 2.0);
      EXPECT_EQ(work.trial->source, storage::TrialSource::kEnqueued);
    }
  }
  // A restart replays the told result and the queued gait where they happened: every stored proposal is
  // the one the rebuilt optimiser makes.
  Scheduler restarted(store_.get());
  ASSERT_TRUE(restarted.Load(kNow).ok());
  EXPECT_TRUE(EventsOf("replay_mismatch").empty());
}

TEST_F(ManagementTest, ManagementVerbsNeedAStudyName) {
  for (const char* verb : {"study.stop", "study.resume", "study.archive", "study.extend", "study.delete", "study.clone",
                           "study.enqueue", "study.tell"}) {
    EXPECT_EQ(Ask(verb, json::object()).message(), std::string(verb) + ": needs a study name");
    EXPECT_EQ(AnswerControl(scheduler_.get(), store_.get(), verb, "[", kNow, "x").code(), StatusCode::kInvalidArgument);
  }
}

}  // namespace
}  // namespace gaitopt::server
