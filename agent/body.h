// A Body is what runs a trial: the robot's motors and motion capture, or the simulator. The agent
// runtime hands it one TrialRequest at a time and stores what it returns.
#pragma once

#include <atomic>
#include <string>

#include "gait/status.h"
#include "gait/trace.h"

namespace gaitopt::agent {

class Body {
 public:
  virtual ~Body() = default;
  // Runs one trial and returns its outcome; never throws for a bad gait or a failed run (the outcome
  // says so). Returns early with kAborted when *stop becomes true. Called from one thread at a time.
  virtual TrialOutcome RunTrial(const TrialRequest& request, const std::atomic<bool>& stop) = 0;
  // Whether this body can measure what the study scores (request.height_source); when it cannot, the agent
  // hands the trial back unrun (aborted, so it runs again elsewhere) and leaves the study with the reason.
  virtual Status CanRun(const TrialRequest&) const { return Status::Ok(); }
};

}  // namespace gaitopt::agent
