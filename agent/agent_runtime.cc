#include "agent/agent_runtime.h"
#include "gait/host.h"
#include "gait/trial_limits.h"
#include "idl/identity.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

namespace gaitopt::agent {
namespace {

std::int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::chrono::milliseconds Millis(double seconds) {
  return std::chrono::milliseconds(static_cast<long>(seconds * 1000.0));
}

// The request a Body runs, checked: a malformed assignment is reported as a failed trial, not run.
Result<TrialRequest> ToRequest(const wire::TrialAssignmentMsg& assignment) {
  TrialRequest request;
  request.trial_id = assignment.trial_id;
  request.gait.frequency_hz = assignment.frequency_hz;
  request.gait.duty = assignment.duty;
  request.gait.sweep_rad = assignment.sweep_rad;
  request.gait.offset_rad = assignment.offset_rad;
  if (assignment.leg_phase_rad.size() != static_cast<std::size_t>(kLegCount))
    return Status::InvalidArgument("assignment has " + std::to_string(assignment.leg_phase_rad.size()) + " leg phases, not 4");
  std::copy(assignment.leg_phase_rad.begin(), assignment.leg_phase_rad.end(), request.gait.leg_phase_rad.begin());
  std::string why;
  if (!request.gait.Valid(&why)) return Status::InvalidArgument("assignment gait: " + why);
  if (!(assignment.duration_s > 0.0 && assignment.duration_s <= kMaxTrialDurationS))
    return Status::InvalidArgument("assignment duration_s must be in (0, 600]");
  if (!(assignment.sample_rate_hz >= kMinSampleRateHz && assignment.sample_rate_hz <= kMaxSampleRateHz))
    return Status::InvalidArgument("assignment sample_rate_hz must be in [1, 2000]");
  request.duration_s = assignment.duration_s;
  request.sample_rate_hz = assignment.sample_rate_hz;
  if (!(assignment.settle_s >= 0.0 && assignment.settle_s < assignment.duration_s))
    return Status::InvalidArgument("assignment settle_s must be in [0, duration_s)");
  request.settle_s = assignment.settle_s;
  request.height_source = assignment.height_source.empty() ? "mocap" : assignment.height_source;
  if (!IsHeightSource(request.height_source))
    return Status::InvalidArgument("assignment height_source '" + request.height_source.substr(0, 64) + "' is not mocap or imu");
  return request;
}

}  // namespace

std::string DefaultAgentId(wire::AgentKind kind) {
  return std::string(wire::AgentKindName(kind)) + "-" + HostName() + "-" + std::to_string(getpid());
}

bool AgentOptions::Valid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (agent_id.empty() || agent_id.size() > 128) return fail("agent id must be 1-128 characters");
  if (study.empty()) return fail("--study is required");
  if (outbox_path.empty()) return fail("an outbox path is required");
  if (!(request_interval_s > 0.0) || !(resend_interval_s > 0.0) || !(wait_interval_s > 0.0))
    return fail("retry intervals must be positive");
  if (max_trials < 0) return fail("max trials must be >= 0");
  if (std::string limit; !leg_speed_limit.Valid(&limit)) return fail(limit);
  return true;
}

Result<std::unique_ptr<AgentRuntime>> AgentRuntime::Create(const AgentOptions& options, Body* body,
                                                           std::shared_ptr<wire::Participant> participant) {
  std::string why;
  if (!options.Valid(&why)) return Status::InvalidArgument(why);
  Result<std::unique_ptr<storage::Outbox>> outbox = storage::Outbox::Open(options.outbox_path);
  if (!outbox.ok()) return outbox.status();
  try {
    if (!participant) participant = std::make_shared<wire::Participant>(options.domain_id, options.dds_config);
    return std::unique_ptr<AgentRuntime>(
        new AgentRuntime(options, body, std::move(outbox).value(), std::move(participant)));
  } catch (const wire::DdsError& error) {
    return Status::Unavailable(error.what());
  }
}

AgentRuntime::AgentRuntime(const AgentOptions& options, Body* body, std::unique_ptr<storage::Outbox> outbox,
                           std::shared_ptr<wire::Participant> participant)
    : options_(options),
      body_(body),
      outbox_(std::move(outbox)),
      host_(HostName()),
      participant_(std::move(participant)),
      // Everything this agent says goes in its own partition: the server attributes a message to the agent
      // whose partition its writer is in, and DDS Security grants an identity only its own agents' partitions.
      status_writer_(*participant_, wire::AgentPartition(options_.agent_id)),
      request_writer_(*participant_, wire::AgentPartition(options_.agent_id)),
      result_writer_(*participant_, wire::AgentPartition(options_.agent_id)),
      assignment_reader_(*participant_, wire::AgentPartition(options_.agent_id)),
      ack_reader_(*participant_, wire::AgentPartition(options_.agent_id)),
      assignment_waitset_(*participant_),
      ack_waitset_(*participant_) {
  assignment_waitset_.Attach(assignment_reader_.condition());
  ack_waitset_.Attach(ack_reader_.condition());
  // Under DDS Security the agent tells the server which certificate it runs as; the server checks it
  // against the partition the agent's permissions let it speak in.
  if (const std::string certificate = wire::IdentityCertificateProperty(*participant_); !certificate.empty()) {
    if (Result<wire::Identity> identity = wire::ReadIdentity(certificate); identity.ok())
      identity_ = *identity;
    else
      spdlog::warn("DDS Security identity: {}", identity.message());
  }
}

void AgentRuntime::Announce(wire::AgentState state, std::uint64_t trial_id) {
  wire::AgentStatusMsg status{options_.agent_id, options_.kind, state, options_.study, trial_id,
                              host_, static_cast<std::int32_t>(getpid()), GAITOPT_VERSION,
                              identity_.subject, identity_.not_after_unix_ms,
                              options_.leg_speed_limit.max_velocity_rad_s, options_.leg_speed_limit.torque_margin};
  if (Status written = status_writer_.Write(status); !written.ok()) spdlog::warn("{}", written.message());
}

Status AgentRuntime::CheckIdIsOurs() {
  wire::Reader<wire::AgentStatusMsg> peers(*participant_, wire::AgentPartition(options_.agent_id));
  const auto pid = static_cast<std::int32_t>(getpid());
  const auto deadline = std::chrono::steady_clock::now() + kIdCheckWait;
  while (std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    Result<std::vector<wire::Received<wire::AgentStatusMsg>>> samples = peers.Take();
    if (!samples.ok()) return samples.status();
    for (const auto& sample : *samples) {
      const wire::AgentStatusMsg& other = sample.msg;
      if (!sample.valid_data || !sample.instance_alive || other.agent_id != options_.agent_id) continue;
      if (other.host == host_ && other.pid == pid) continue;  // this process
      // A process of this host that has died (killed, crashed) before its liveliness lease ran out: the
      // agent being restarted under its own id.
      if (ProcessGoneFromThisHost(other.host, other.pid)) continue;
      return Status::AlreadyExists("another agent runs with --agent-id " + options_.agent_id + " (pid " +
                                   std::to_string(other.pid) + " on " + other.host +
                                   "); give every agent an id of its own");
    }
  }
  return Status::Ok();
}

Result<wire::TrialAssignmentMsg> AgentRuntime::RequestAssignment(std::uint64_t request_seq,
                                                                 const std::atomic<bool>& stop) {
  wire::WorkRequestMsg request{options_.agent_id, options_.study, request_seq, options_.kind};
  auto next_send = std::chrono::steady_clock::now();
  while (!stop.load()) {
    if (std::chrono::steady_clock::now() >= next_send) {
      // Work requests are volatile: one sent before the server's reader matched is lost, so keep asking.
      if (Status written = request_writer_.Write(request); !written.ok()) spdlog::warn("{}", written.message());
      next_send = std::chrono::steady_clock::now() + Millis(options_.request_interval_s);
    }
    assignment_waitset_.Wait(std::chrono::milliseconds(100));
    Result<std::vector<wire::Received<wire::TrialAssignmentMsg>>> samples = assignment_reader_.Take();
    if (!samples.ok()) return samples.status();
    for (const auto& sample : *samples)
      if (sample.valid_data && sample.msg.agent_id == options_.agent_id && sample.msg.request_seq == request_seq)
        return sample.msg;
  }
  return Status::Cancelled("stopped");
}

storage::OutboxEntry AgentRuntime::RunAssignment(const wire::TrialAssignmentMsg& assignment,
                                                 const std::atomic<bool>& stop) {
  storage::OutboxEntry entry;
  entry.trial_id = assignment.trial_id;
  entry.agent_id = options_.agent_id;
  entry.study = assignment.study;
  entry.lease_token = assignment.lease_token;
  Result<TrialRequest> request = ToRequest(assignment);
  Status can_run = request.ok() ? body_->CanRun(*request) : Status::Ok();
  if (!request.ok()) {
    entry.outcome.kind = OutcomeKind::kFailed;
    entry.outcome.reason = request.message();
  } else if (!can_run.ok()) {
    // Not the gait's fault: the trial goes back to the study for another agent, and this one leaves.
    entry.outcome.kind = OutcomeKind::kAborted;
    entry.outcome.reason = "this agent cannot run the study's trials: " + can_run.message();
    cannot_run_ = can_run;
  } else {
    spdlog::info("trial {}: duty {:.4g}, sweep {:.4g} rad, offset {:.4g} rad at {:.3g} Hz for {:.4g} s",
                 assignment.trial_id, assignment.duty, assignment.sweep_rad, assignment.offset_rad,
                 assignment.frequency_hz, assignment.duration_s);
    entry.outcome = body_->RunTrial(*request, stop);
    entry.timing_jitter_s = entry.outcome.timing_jitter_s;  // the wire carries it beside the outcome
  }
  entry.created_unix_ms = NowUnixMs();
  return entry;
}

Status AgentRuntime::Deliver(const storage::OutboxEntry& entry, const std::atomic<bool>& stop, AgentSummary* summary) {
  wire::TrialResultMsg result{entry.agent_id, entry.trial_id, entry.lease_token, entry.study, entry.outcome};
  result.outcome.timing_jitter_s = entry.timing_jitter_s;
  Announce(wire::AgentState::kDelivering, entry.trial_id);
  int sends = 0;
  // After a retry_later (the server cannot store it now) the wait before the next send doubles, up to a
  // minute, so a full disk is not hammered; any other answer ends the delivery.
  double backoff_s = options_.resend_interval_s;
  // When stopping, try once more and leave the result in the outbox for the next run.
  while (!stop.load() || sends == 0) {
    if (Status written = result_writer_.Write(result); !written.ok()) spdlog::warn("{}", written.message());
    ++sends;
    (void)outbox_->NoteSent(entry.trial_id);
    const auto deadline = std::chrono::steady_clock::now() + Millis(options_.resend_interval_s);
    bool deferred = false;
    while (std::chrono::steady_clock::now() < deadline) {
      ack_waitset_.Wait(std::chrono::milliseconds(100));
      Result<std::vector<wire::Received<wire::ResultAckMsg>>> acks = ack_reader_.Take();
      if (!acks.ok()) return acks.status();
      for (const auto& ack : *acks) {
        if (!ack.valid_data || ack.msg.agent_id != options_.agent_id || ack.msg.trial_id != entry.trial_id) continue;
        if (ack.msg.retry_later) {
          // The server could not store it now (e.g. its disk is full): the result stays in the outbox.
          spdlog::warn("trial {}: the server could not store it yet: {}", entry.trial_id, ack.msg.reason);
          deferred = true;
          continue;
        }
        if (Status marked = outbox_->MarkAcked(entry.trial_id, ack.msg.accepted, ack.msg.reason, NowUnixMs());
            !marked.ok())
          return marked;
        if (ack.msg.accepted) {
          ++summary->results_accepted;
          if (entry.outcome.kind == OutcomeKind::kFailed) ++summary->trials_failed;
          if (entry.outcome.kind == OutcomeKind::kAborted) ++summary->trials_aborted;
          spdlog::info("trial {}: accepted by the server after {} send(s){}{}{}", entry.trial_id, sends,
                       ack.msg.cost ? fmt::format(", cost {:.5g} (lower is better)", *ack.msg.cost) : "",
                       ack.msg.reason.empty() ? "" : ": ", ack.msg.reason);
        } else {
          ++summary->results_rejected;
          spdlog::warn("trial {}: rejected by the server: {}", entry.trial_id, ack.msg.reason);
        }
        return Status::Ok();
      }
      if (deferred) {
        const auto resend = std::chrono::steady_clock::now() + Millis(backoff_s);
        while (!stop.load() && std::chrono::steady_clock::now() < resend)
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        backoff_s = std::min(2.0 * backoff_s, 60.0);
        break;  // send it again
      }
    }
    if (stop.load()) break;
    if (!deferred) spdlog::info("trial {}: no acknowledgement yet (send {}), sending again", entry.trial_id, sends);
  }
  return Status::Cancelled("stopped with trial " + std::to_string(entry.trial_id) + " still in the outbox");
}

Status AgentRuntime::DeliverPending(const std::atomic<bool>& stop, AgentSummary* summary) {
  Result<std::vector<storage::OutboxEntry>> pending = outbox_->Pending();
  if (!pending.ok()) return pending.status();
  for (const storage::OutboxEntry& entry : *pending) {
    if (entry.agent_id != options_.agent_id) continue;  // another agent's file: not ours to send
    spdlog::info("delivering trial {} left in the outbox", entry.trial_id);
    if (Status delivered = Deliver(entry, stop, summary); !delivered.ok()) return delivered;
  }
  return Status::Ok();
}

Result<AgentSummary> AgentRuntime::Run(const std::atomic<bool>& stop) {
  AgentSummary summary;
  if (Status ours = CheckIdIsOurs(); !ours.ok()) return ours;
  Announce(wire::AgentState::kIdle, 0);
  if (Status delivered = DeliverPending(stop, &summary); !delivered.ok()) return delivered;
  std::uint64_t request_seq = static_cast<std::uint64_t>(NowUnixMs());
  while (!stop.load() && (options_.max_trials == 0 || summary.trials_run < options_.max_trials)) {
    Announce(wire::AgentState::kIdle, 0);
    Result<wire::TrialAssignmentMsg> assignment = RequestAssignment(request_seq, stop);
    if (!assignment.ok()) break;  // stopped
    switch (assignment->status) {
      case wire::AssignmentStatus::kStudyComplete:
        spdlog::info("study {} is complete", options_.study);
        summary.study_complete = true;
        Announce(wire::AgentState::kStopping, 0);
        return summary;
      case wire::AssignmentStatus::kRefused:
        return Status::InvalidArgument("the server refused work on study '" + options_.study + "': " + assignment->reason);
      case wire::AssignmentStatus::kWait:
        std::this_thread::sleep_for(Millis(options_.wait_interval_s));
        request_seq = std::max(request_seq + 1, static_cast<std::uint64_t>(NowUnixMs()));
        continue;
      case wire::AssignmentStatus::kRun:
        break;
    }
    Announce(wire::AgentState::kRunning, assignment->trial_id);
    storage::OutboxEntry entry = RunAssignment(*assignment, stop);
    ++summary.trials_run;
    // Durable before it is sent: a result finished now survives the server, the link, or this process.
    if (Status stored = outbox_->Put(entry); !stored.ok()) return stored;
    if (Status delivered = Deliver(entry, stop, &summary); !delivered.ok()) {
      spdlog::warn("{}", delivered.message());
      break;
    }
    if (!cannot_run_.ok()) break;
    request_seq = std::max(request_seq + 1, static_cast<std::uint64_t>(NowUnixMs()));
  }
  Announce(wire::AgentState::kStopping, 0);
  if (!cannot_run_.ok())
    return Status::InvalidArgument("cannot run the trials of study '" + options_.study + "': " + cannot_run_.message());
  return summary;
}

}  // namespace gaitopt::agent
