// Operator prompts: what the operator types (through a pipe, as from a terminal) decides whether a
// trial runs, is skipped or ends the session, and whether its result is accepted or rejected with a
// reason. The operator's Body wraps the simulator's here, a real Body.
#include "robot-agent/operator_console.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <sstream>
#include <string>

#include "sim-agent/sim_body.h"

namespace gaitopt::robot {
namespace {

// A pipe whose write end holds `typed` and is then closed (end of input after it).
class TypedInput {
 public:
  explicit TypedInput(const std::string& typed) {
    EXPECT_EQ(pipe(fds_), 0);
    EXPECT_EQ(write(fds_[1], typed.data(), typed.size()), static_cast<ssize_t>(typed.size()));
    close(fds_[1]);
  }
  ~TypedInput() { close(fds_[0]); }
  int fd() const { return fds_[0]; }

 private:
  int fds_[2];
};

TrialRequest Request() {
  TrialRequest request;
  request.trial_id = 7;
  request.gait = BoundGait(3.4, 0.5, 1.0, -0.2);
  request.duration_s = 3.0;
  request.sample_rate_hz = 100.0;
  return request;
}

PreTrialChoice Choose(const std::string& typed, std::string* shown = nullptr) {
  TypedInput input(typed);
  FdLineSource lines(input.fd());
  std::ostringstream out;
  OperatorConsole console(&lines, &out);
  std::atomic<bool> stop{false};
  const PreTrialChoice choice = console.BeforeTrial(Request(), stop);
  if (shown != nullptr) *shown = out.str();
  return choice;
}

TEST(OperatorConsole, ShowsTheGaitThenRunsSkipsOrQuits) {
  std::string shown;
  EXPECT_EQ(Choose("\n", &shown), PreTrialChoice::kRun);
  EXPECT_NE(shown.find("trial 7: bound, f 3.4 Hz, duty 0.5, sweep 1 rad, offset -0.2 rad"), std::string::npos) << shown;
  EXPECT_EQ(Choose("s\n"), PreTrialChoice::kSkip);
  EXPECT_EQ(Choose("skip\n"), PreTrialChoice::kSkip);
  EXPECT_EQ(Choose("q\n"), PreTrialChoice::kQuit);
  EXPECT_EQ(Choose("maybe\n\n", &shown), PreTrialChoice::kRun);
  EXPECT_NE(shown.find("not understood: \"maybe\""), std::string::npos);
  EXPECT_EQ(Choose(""), PreTrialChoice::kQuit) << "end of input: nobody is there to watch the robot";
}

TEST(OperatorConsole, StopWhileWaitingQuits) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);  // nothing is ever typed
  FdLineSource lines(fds[0]);
  std::ostringstream out;
  OperatorConsole console(&lines, &out);
  std::atomic<bool> stop{true};
  EXPECT_EQ(console.BeforeTrial(Request(), stop), PreTrialChoice::kQuit);
  close(fds[0]);
  close(fds[1]);
}

OperatorVerdict Judge(const std::string& typed) {
  TypedInput input(typed);
  FdLineSource lines(input.fd());
  std::ostringstream out;
  OperatorConsole console(&lines, &out);
  std::atomic<bool> stop{false};
  TrialOutcome outcome;
  outcome.kind = OutcomeKind::kCompleted;
  return console.AfterTrial(outcome, stop);
}

TEST(OperatorConsole, AcceptsOrRejectsWithAReason) {
  EXPECT_TRUE(Judge("\n").accepted);
  EXPECT_TRUE(Judge("accept\n").accepted);
  const OperatorVerdict inline_reason = Judge("r slipped on the cable\n");
  EXPECT_FALSE(inline_reason.accepted);
  EXPECT_EQ(inline_reason.reason, "slipped on the cable");
  const OperatorVerdict asked = Judge("reject\n\nbattery came loose\n");
  EXPECT_FALSE(asked.accepted);
  EXPECT_EQ(asked.reason, "battery came loose");
}

TEST(OperatorConsole, AsksForTheDistanceBetweenTheMarksUntilItIsOne) {
  TypedInput input("two metres\n-1\n1e9\n 2.35 \n");
  FdLineSource lines(input.fd());
  std::ostringstream out;
  OperatorConsole console(&lines, &out);
  std::atomic<bool> stop{false};
  EXPECT_EQ(console.AskDistance(stop), 2.35);
  EXPECT_NE(out.str().find("not a distance in metres in [0, 1000]: \"two metres\""), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("\"-1\""), std::string::npos);
  EXPECT_NE(out.str().find("\"1e9\""), std::string::npos);
  EXPECT_FALSE(console.AskDistance(stop).has_value()) << "end of input";
}

TEST(OperatorBody, AnAcceptedTrialCarriesTheOperatorsDistanceAsItsSpeedSource) {
  sim::SimBody simulator(sim::ModelParams{}, 0.0);
  std::atomic<bool> stop{false}, quit{false};
  std::ostringstream out;
  TrialRequest request = Request();
  request.duration_s = 1.0;
  {
    TypedInput input("\n\n1.75\n");
    FdLineSource lines(input.fd());
    OperatorConsole console(&lines, &out);
    OperatorBody body(&simulator, &console, &quit, /*ask_distance=*/true);
    const TrialOutcome outcome = body.RunTrial(request, stop);
    EXPECT_EQ(outcome.kind, OutcomeKind::kCompleted);
    EXPECT_EQ(outcome.speed_source, "operator");
    EXPECT_EQ(outcome.operator_distance_m, 1.75);
  }
  {
    TypedInput input("\n\n");  // accepted, then nothing typed: the trial runs again
    FdLineSource lines(input.fd());
    OperatorConsole console(&lines, &out);
    OperatorBody body(&simulator, &console, &quit, true);
    const TrialOutcome outcome = body.RunTrial(request, stop);
    EXPECT_EQ(outcome.kind, OutcomeKind::kAborted);
    EXPECT_EQ(outcome.reason, "no distance between the marks was entered");
  }
  {
    TypedInput input("\nr slipped\n");  // rejected: no distance is asked for
    FdLineSource lines(input.fd());
    OperatorConsole console(&lines, &out);
    OperatorBody body(&simulator, &console, &quit, true);
    const TrialOutcome outcome = body.RunTrial(request, stop);
    EXPECT_EQ(outcome.kind, OutcomeKind::kFailed);
    EXPECT_FALSE(outcome.operator_distance_m.has_value());
  }
}

TEST(OperatorBody, SkipDoesNotRunQuitStopsRejectFailsWithTheReason) {
  sim::SimBody simulator(sim::ModelParams{}, 0.0);
  std::atomic<bool> stop{false};
  std::atomic<bool> quit{false};
  std::ostringstream out;
  TrialRequest request = Request();
  request.duration_s = 1.0;
  {
    TypedInput input("s\n");
    FdLineSource lines(input.fd());
    OperatorConsole console(&lines, &out);
    OperatorBody body(&simulator, &console, &quit);
    const TrialOutcome outcome = body.RunTrial(request, stop);
    EXPECT_EQ(outcome.kind, OutcomeKind::kAborted);
    EXPECT_EQ(outcome.reason, "skipped by the operator");
    EXPECT_TRUE(outcome.trace.z_m.empty());
    EXPECT_FALSE(quit.load());
  }
  {
    TypedInput input("\nr fell over\n");
    FdLineSource lines(input.fd());
    OperatorConsole console(&lines, &out);
    OperatorBody body(&simulator, &console, &quit);
    const TrialOutcome outcome = body.RunTrial(request, stop);
    EXPECT_EQ(outcome.kind, OutcomeKind::kFailed);
    EXPECT_EQ(outcome.reason, "rejected by the operator: fell over");
    EXPECT_EQ(outcome.trace.z_m.size(), 100u) << "the trial did run";
  }
  {
    TypedInput input("\n\n");
    FdLineSource lines(input.fd());
    OperatorConsole console(&lines, &out);
    OperatorBody body(&simulator, &console, &quit);
    EXPECT_EQ(body.RunTrial(request, stop).kind, OutcomeKind::kCompleted);
  }
  {
    TypedInput input("q\n");
    FdLineSource lines(input.fd());
    OperatorConsole console(&lines, &out);
    OperatorBody body(&simulator, &console, &quit);
    EXPECT_EQ(body.RunTrial(request, stop).kind, OutcomeKind::kAborted);
    EXPECT_TRUE(quit.load()) << "quitting stops the agent";
  }
}

}  // namespace
}  // namespace gaitopt::robot
