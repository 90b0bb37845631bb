// The agent runtime every agent shares: announce with liveliness, ask for work on a study,
// run each trial on a Body, put the result in a durable local outbox before sending it, and re-send
// until the server acknowledges. Results left in the outbox by an earlier run are delivered first.
//
// Request sequence numbers start from the wall clock in milliseconds and grow by one per trial, so an
// agent restarted under the same id never repeats a request the server has already answered.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "gait/buehler_clock.h"
#include "gait/status.h"
#include "idl/dds.h"
#include "idl/identity.h"
#include "idl/messages.h"
#include "agent/body.h"
#include "storage/outbox.h"

namespace gaitopt::agent {

struct AgentOptions {
  std::string agent_id;  // unique per agent; default "<kind>-<host>-<pid>"
  wire::AgentKind kind = wire::AgentKind::kSim;
  std::string study;
  std::string outbox_path;  // SQLite file
  int domain_id = 0;
  std::string dds_config;
  double request_interval_s = 1.0;  // re-send an unanswered work request this often
  double resend_interval_s = 2.0;   // re-send an unacknowledged result this often
  double wait_interval_s = 1.0;     // ask again this long after "wait"
  int max_trials = 0;               // stop after this many trials (0: until the study is complete)
  LegSpeedLimit leg_speed_limit;    // announced with the status: the gaits this agent can follow
  bool Valid(std::string* why) const;
};

struct AgentSummary {
  int trials_run = 0;
  int results_accepted = 0;  // acknowledged by the server, of which:
  int trials_failed = 0;     //   ended as failed (no cost)
  int trials_aborted = 0;    //   stopped before their end (the point runs again)
  int results_rejected = 0;
  bool study_complete = false;

  // "4 accepted (1 failed, 0 aborted), 0 rejected; study complete"
  std::string Describe() const {
    return std::to_string(results_accepted) + " accepted (" + std::to_string(results_accepted - trials_failed - trials_aborted) +
           " completed, " + std::to_string(trials_failed) + " failed, " + std::to_string(trials_aborted) +
           " aborted), " + std::to_string(results_rejected) + " rejected" + (study_complete ? "; study complete" : "");
  }
};

class AgentRuntime {
 public:
  // Opens the outbox and joins the DDS domain, through `participant` when given (several agents of one
  // process share it) or a participant of its own. The body must outlive the runtime.
  static Result<std::unique_ptr<AgentRuntime>> Create(const AgentOptions& options, Body* body,
                                                      std::shared_ptr<wire::Participant> participant = nullptr);
  // Works until the study is complete, max_trials are done, or *stop becomes true. Fails when the
  // server refuses the agent (e.g. unknown study).
  Result<AgentSummary> Run(const std::atomic<bool>& stop);

 private:
  AgentRuntime(const AgentOptions& options, Body* body, std::unique_ptr<storage::Outbox> outbox,
               std::shared_ptr<wire::Participant> participant);
  void Announce(wire::AgentState state, std::uint64_t trial_id);
  // Listens kIdCheckWait for another process announcing this agent id; AlreadyExists naming it when one
  // does. Two agents under one id would run each other's trials and reject each other's results.
  Status CheckIdIsOurs();
  Result<wire::TrialAssignmentMsg> RequestAssignment(std::uint64_t request_seq, const std::atomic<bool>& stop);
  Status Deliver(const storage::OutboxEntry& entry, const std::atomic<bool>& stop, AgentSummary* summary);
  Status DeliverPending(const std::atomic<bool>& stop, AgentSummary* summary);
  storage::OutboxEntry RunAssignment(const wire::TrialAssignmentMsg& assignment, const std::atomic<bool>& stop);

  static constexpr std::chrono::milliseconds kIdCheckWait{1000};

  AgentOptions options_;
  Body* body_;
  std::unique_ptr<storage::Outbox> outbox_;
  std::string host_;
  std::shared_ptr<wire::Participant> participant_;
  wire::Identity identity_;  // empty subject when unsecured
  wire::Writer<wire::AgentStatusMsg> status_writer_;
  wire::Writer<wire::WorkRequestMsg> request_writer_;
  wire::Writer<wire::TrialResultMsg> result_writer_;
  wire::Reader<wire::TrialAssignmentMsg> assignment_reader_;
  wire::Reader<wire::ResultAckMsg> ack_reader_;
  wire::WaitSet assignment_waitset_;
  wire::WaitSet ack_waitset_;
  Status cannot_run_ = Status::Ok();  // set when the body cannot run the study's trials (Body::CanRun)
};

// "<kind>-<host>-<pid>".
std::string DefaultAgentId(wire::AgentKind kind);

}  // namespace gaitopt::agent
