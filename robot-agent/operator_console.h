// Operator mode of gaitopt-robot: before each trial the operator sees the gait and
// presses Enter to run it, or types "s" (skip) or "q" (quit); after a completed trial they accept it
// (Enter) or reject it with a reason ("r slipped on the cable"), which reports the trial failed with
// that reason. With the speed measured on the floor (trace.speed_source operator), an accepted trial then
// asks for the distance between the marks the operator made at the settle time and at the end of the gait.
// --auto runs without asking. Input comes from a LineSource (stdin, or a pipe in tests);
// prompts go to an ostream (stderr: stdout stays for program output). Used from the agent's thread.
#pragma once

#include <atomic>
#include <optional>
#include <ostream>
#include <string>

#include "gait/trace.h"
#include "agent/body.h"

namespace gaitopt::robot {

class LineSource {
 public:
  virtual ~LineSource() = default;
  // The next line without its newline; nullopt at end of input or once *stop is true.
  virtual std::optional<std::string> ReadLine(const std::atomic<bool>& stop) = 0;
};

// Lines from a file descriptor (stdin: 0), read with poll() so that a stop (SIGINT) is seen while
// waiting. Does not own the descriptor.
class FdLineSource : public LineSource {
 public:
  explicit FdLineSource(int fd) : fd_(fd) {}
  std::optional<std::string> ReadLine(const std::atomic<bool>& stop) override;

 private:
  int fd_;
  std::string buffer_;
  bool eof_ = false;
};

enum class PreTrialChoice { kRun, kSkip, kQuit };

struct OperatorVerdict {
  bool accepted = true;
  std::string reason;  // why it was rejected
};

// One line describing the gait of a trial, e.g. "trial 7: bound, f 3.4 Hz, duty 0.5, sweep 1 rad, ...".
std::string DescribeTrial(const TrialRequest& request);

class OperatorConsole {
 public:
  // Both must outlive the console.
  OperatorConsole(LineSource* input, std::ostream* output) : input_(input), output_(output) {}
  // Shows the gait, asks until it gets Enter, s/skip or q/quit. End of input or a stop means quit.
  PreTrialChoice BeforeTrial(const TrialRequest& request, const std::atomic<bool>& stop);
  // Shows the outcome, asks until it gets Enter/a/accept or r/reject (with a reason, asked for when
  // missing). End of input or a stop accepts: the data were measured; rejecting needs a person.
  OperatorVerdict AfterTrial(const TrialOutcome& outcome, const std::atomic<bool>& stop);
  // Asks for the distance between the operator's two floor marks, m, until it gets a number in [0, 1000];
  // nullopt at end of input or once stop is set.
  std::optional<double> AskDistance(const std::atomic<bool>& stop);
  // Shows an outcome (samples, distance, height, jitter, reason) without asking.
  void ShowOutcome(const TrialOutcome& outcome);

 private:
  LineSource* input_;
  std::ostream* output_;
};

// A Body that asks the operator around each trial of another Body. Skip: the trial is reported aborted
// ("skipped by the operator") without moving. Quit: *quit is set (the agent stops) and the trial is
// reported aborted. Reject: the trial is reported failed with the operator's reason. ask_distance: an
// accepted trial carries the operator's distance (speed_source "operator"), and one whose distance is not
// given (end of input, a stop) is reported aborted, to run again.
class OperatorBody : public agent::Body {
 public:
  OperatorBody(agent::Body* inner, OperatorConsole* console, std::atomic<bool>* quit, bool ask_distance = false)
      : inner_(inner), console_(console), quit_(quit), ask_distance_(ask_distance) {}
  TrialOutcome RunTrial(const TrialRequest& request, const std::atomic<bool>& stop) override;
  Status CanRun(const TrialRequest& request) const override { return inner_->CanRun(request); }

 private:
  agent::Body* inner_;
  OperatorConsole* console_;
  std::atomic<bool>* quit_;
  bool ask_distance_;
};

}  // namespace gaitopt::robot
