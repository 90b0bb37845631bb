#include "server/service.h"
#include "gait/json_text.h"
#include "idl/identity.h"

#include <spdlog/spdlog.h>

#include <unistd.h>

#include <chrono>
#include <thread>

#include "query/control.h"
#include "server/control_verbs.h"

namespace gaitopt::server {

std::int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

namespace {

// Earlier start first; the id breaks a tie, so of two servers exactly one defers.
bool StartedBefore(const wire::ServerPresenceMsg& a, const wire::ServerPresenceMsg& b) {
  return a.started_unix_ms != b.started_unix_ms ? a.started_unix_ms < b.started_unix_ms : a.server_id < b.server_id;
}

// The agent whose partition a sample's writer publishes in. Agents publish only in their own partition
// (wire::AgentPartition), and under DDS Security only an identity whose permissions grant that partition
// can, so a message naming another agent than its writer's is forged.
template <typename Msg>
Result<std::string> SendingAgent(wire::Reader<Msg>& reader, const wire::Received<Msg>& sample) {
  Result<std::vector<std::string>> partitions = reader.WriterPartitions(sample);
  if (!partitions.ok()) return partitions.status();
  if (partitions->size() != 1 || wire::AgentOfPartition(partitions->front()).empty())
    return Status::PermissionDenied("its writer is not in exactly one agent's partition");
  return wire::AgentOfPartition(partitions->front());
}

std::string Describe(const wire::ServerPresenceMsg& server) {
  return "gaitopt-server pid " + std::to_string(server.pid) + " on " + server.host + " with database " + server.db_path;
}

}  // namespace

Result<std::unique_ptr<Service>> Service::Start(const ServiceOptions& options) {
  wire::ServerPresenceMsg presence;
  presence.host = HostName();
  presence.pid = static_cast<std::int32_t>(::getpid());
  presence.db_path = options.db_path;
  presence.started_unix_ms = static_cast<std::uint64_t>(NowUnixMs());
  presence.version = GAITOPT_VERSION;
  presence.server_id = presence.host + ":" + std::to_string(presence.pid) + ":" + std::to_string(presence.started_unix_ms);
  Result<DatabaseLock> lock =
      DatabaseLock::Acquire(options.db_path, Describe(presence) + " on DDS domain " + std::to_string(options.domain_id));
  if (!lock.ok()) return lock.status();
  Result<std::unique_ptr<storage::ServerStore>> store =
      storage::ServerStore::Open(options.db_path, storage::OpenMode::kReadWrite);
  if (!store.ok()) return store.status();
  std::unique_ptr<Service> service;
  try {
    service.reset(new Service(std::move(lock).value(), std::move(store).value(), options, presence));
  } catch (const wire::DdsError& error) {
    return Status::Unavailable(error.what());
  }
  if (Status claimed = service->ClaimDomain(); !claimed.ok()) return claimed;
  if (const std::string certificate = wire::IdentityCertificateProperty(service->participant_); !certificate.empty()) {
    service->secured_ = true;
    Result<wire::Identity> identity = wire::ReadIdentity(certificate);
    spdlog::info("DDS Security on: serving as {}", identity.ok() ? identity->subject : identity.message());
  }
  if (Status loaded = service->scheduler_.Load(NowUnixMs()); !loaded.ok()) return loaded;
  (void)service->store_->RecordEvent({0, NowUnixMs(), std::nullopt, std::nullopt, "", "server_started",
                                      "domain " + std::to_string(options.domain_id)});
  return service;
}

Service::Service(DatabaseLock lock, std::unique_ptr<storage::ServerStore> store, const ServiceOptions& options,
                 wire::ServerPresenceMsg presence)
    : lock_(std::move(lock)),
      store_(std::move(store)),
      scheduler_(store_.get()),
      presence_(std::move(presence)),
      participant_(options.domain_id, options.dds_config),
      presence_writer_(participant_),
      presence_reader_(participant_),
      status_reader_(participant_, wire::kEveryAgentPartition),
      work_reader_(participant_, wire::kEveryAgentPartition),
      result_reader_(participant_, wire::kEveryAgentPartition),
      control_reader_(participant_),
      query_reader_(participant_),
      assignment_writers_(participant_),
      ack_writers_(participant_),
      reply_writer_(participant_),
      waitset_(participant_),
      model_worker_([this] { waitset_.Wake(); }) {
  scheduler_.UseModelWorker(&model_worker_);
  scheduler_.SetSnapshotInterval(Scheduler::kServiceSnapshotIntervalMs);
  waitset_.Attach(status_reader_.condition());
  waitset_.Attach(work_reader_.condition());
  waitset_.Attach(result_reader_.condition());
  waitset_.Attach(control_reader_.condition());
  waitset_.Attach(query_reader_.condition());
}

Status Service::ClaimDomain() {
  if (Status written = presence_writer_.Write(presence_); !written.ok()) return written;
  const auto deadline = std::chrono::steady_clock::now() + kPresenceWait;
  while (std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    Result<std::vector<wire::Received<wire::ServerPresenceMsg>>> samples = presence_reader_.Take();
    if (!samples.ok()) return samples.status();
    for (const auto& sample : *samples) {
      if (!sample.valid_data || !sample.instance_alive || sample.msg.server_id == presence_.server_id) continue;
      // A server of this host killed moments ago (its liveliness has not run out yet): this one replaces it.
      if (ProcessGoneFromThisHost(sample.msg.host, sample.msg.pid)) continue;
      if (StartedBefore(sample.msg, presence_))
        return Status::FailedPrecondition("another " + Describe(sample.msg) + " serves DDS domain " +
                                          std::to_string(participant_.domain_id()) + "; one gaitopt-server per domain");
      other_servers_.insert(sample.msg.server_id);  // a later one: it defers to this server
    }
  }
  return Status::Ok();
}

void Service::OnServerPresence() {
  Result<std::vector<wire::Received<wire::ServerPresenceMsg>>> samples = presence_reader_.Take();
  if (!samples.ok()) return spdlog::error("{}", samples.message());
  for (const auto& sample : *samples) {
    // A server that has already given up (its instance no longer alive) is still worth the record.
    if (!sample.valid_data || sample.msg.server_id == presence_.server_id) continue;
    if (!other_servers_.insert(sample.msg.server_id).second) continue;
    spdlog::warn("another {} joined DDS domain {}; it should refuse to serve", Describe(sample.msg),
                 participant_.domain_id());
    (void)store_->RecordEvent({0, NowUnixMs(), std::nullopt, std::nullopt, "", "other_server_seen",
                               Describe(sample.msg)});
  }
}

void Service::Run(const std::atomic<bool>& stop) {
  spdlog::info("serving on DDS domain {}", participant_.domain_id());
  auto next_lease_check = std::chrono::steady_clock::now();
  while (!stop.load()) {
    waitset_.Wait(std::chrono::milliseconds(200));
    // The one boundary where anything unexpected that a message provokes is caught: it is logged and
    // recorded, and the daemon goes on serving.
    Guarded("agent status", [this] { OnAgentStatus(); });
    Guarded("control request", [this] { OnControl(); });
    {
      // One transaction and one sync for the round's results and requests (group commit).
      Outgoing out;
      scheduler_.BeginGroup();
      Guarded("trial result", [this, &out] { OnResults(&out); });  // before requests: a result frees budget
      Guarded("work request", [this, &out] { OnWorkRequests(&out); });
      const Status committed = scheduler_.EndGroup(NowUnixMs());
      Guarded("reply", [this, &out, &committed] { Send(&out, committed); });
    }
    Guarded("model update", [this] {
      scheduler_.PollModelWork(NowUnixMs());
      scheduler_.FlushSnapshots(NowUnixMs());
    });
    if (std::chrono::steady_clock::now() >= next_lease_check) {
      Guarded("server presence", [this] { OnServerPresence(); });
      for (std::int64_t trial_id : scheduler_.ExpireLeases(NowUnixMs()))
        spdlog::warn("trial {} abandoned: its lease ran out; its point will be handed out again", trial_id);
      next_lease_check = std::chrono::steady_clock::now() + std::chrono::milliseconds(250);
    }
  }
  spdlog::info("stopping");
}

template <typename Handler>
void Service::Guarded(const char* what, Handler&& handler) {
  try {
    handler();
  } catch (const std::exception& error) {
    spdlog::error("handling a {}: {}", what, error.what());
    (void)store_->RecordEvent({0, NowUnixMs(), std::nullopt, std::nullopt, "", "server_error",
                               std::string("handling a ") + what + ": " + error.what()});
  }
}

void Service::OnAgentStatus() {
  Result<std::vector<wire::Received<wire::AgentStatusMsg>>> samples = status_reader_.Take();
  if (!samples.ok()) return spdlog::error("{}", samples.message());
  const std::int64_t now = NowUnixMs();
  for (const auto& sample : *samples) {
    const wire::AgentStatusMsg& status = sample.msg;
    if (status.agent_id.empty()) continue;
    // Also when its writer has gone (liveliness lost): only the agent's own writer may end its instance.
    if (!FromItsAgent("agent status", SendingAgent(status_reader_, sample), status.agent_id)) continue;
    if (!sample.valid_data || !sample.instance_alive) {
      // Liveliness lost or the agent unregistered: it is gone (its trial stays leased until the deadline).
      limits_.erase(status.agent_id);
      (void)store_->MarkAgentDisconnected(status.agent_id, now);
      (void)store_->RecordEvent({0, now, std::nullopt, std::nullopt, status.agent_id, "agent_lost", "liveliness lost"});
      spdlog::info("agent {} is gone", status.agent_id);
      continue;
    }
    storage::AgentRow row{status.agent_id, wire::AgentKindName(status.kind), status.host, status.pid,
                          status.version,  wire::AgentStateName(status.state), status.study,
                          static_cast<std::int64_t>(status.trial_id), true, now, now, "", 0, false};
    if (secured_) {
      // Governance lets only authenticated participants in, and their permissions the partition this
      // status came from. The subject the agent reports is kept when it is the identity that deploy/pki
      // grants this agent's partition: CN=<agent id>, or CN=<name> for the agents <name>-<k> of one process.
      row.authenticated = true;
      const std::string name = wire::CommonName(status.identity);
      if (!name.empty() && (status.agent_id == name || status.agent_id.rfind(name + "-", 0) == 0)) {
        row.identity = status.identity;
        row.identity_expires_unix_ms = status.identity_expires_unix_ms;
      } else if (forgeries_seen_.size() < kMaxForgeriesRecorded &&
                 forgeries_seen_.insert("identity\n" + status.agent_id + "\n" + status.identity).second) {
        spdlog::warn("agent {} reports the identity '{}', which is not the one its partition is granted to",
                     status.agent_id, status.identity);
        (void)store_->RecordEvent({0, now, std::nullopt, std::nullopt, status.agent_id, "identity_mismatch",
                                   "reported '" + status.identity + "'"});
      }
    }
    if (Status stored = store_->UpsertAgent(row); !stored.ok()) spdlog::error("{}", stored.message());
    AnnouncedLimit announced{{status.max_joint_velocity_rad_s, status.torque_margin}, ""};
    if (std::string why; !announced.limit.Valid(&why)) {
      announced.invalid = "its status announces an invalid limit: " + why;
      const auto known = limits_.find(status.agent_id);
      if (known == limits_.end() || known->second.invalid != announced.invalid) {
        spdlog::warn("agent {}: {}", status.agent_id, announced.invalid);
        (void)store_->RecordEvent({0, now, std::nullopt, std::nullopt, status.agent_id, "bad_agent_limits", why});
      }
    }
    limits_[status.agent_id] = announced;
    // The agent's own writers, before it asks for work, so they have matched its readers by then.
    for (const Status& prepared : {assignment_writers_.Prepare(status.agent_id), ack_writers_.Prepare(status.agent_id)})
      if (!prepared.ok()) spdlog::warn("{}", prepared.message());
  }
}

bool Service::FromItsAgent(const char* what, const Result<std::string>& sender, const std::string& agent_id) {
  if (sender.ok() && *sender == agent_id) return true;
  const std::string why = sender.ok() ? "it names agent " + agent_id + " but was sent by agent " + *sender
                                      : "it names agent " + agent_id + " but " + sender.message();
  spdlog::warn("ignored a {}: {}", what, why);
  // One event per forger and name it used, however often it tries.
  if (sender.code() != StatusCode::kNotFound && forgeries_seen_.size() < kMaxForgeriesRecorded &&
      forgeries_seen_.insert((sender.ok() ? *sender : "") + "\n" + agent_id).second)
    (void)store_->RecordEvent({0, NowUnixMs(), std::nullopt, std::nullopt, agent_id, "forged_agent_id",
                               std::string(what) + ": " + why});
  return false;
}

void Service::OnWorkRequests(Outgoing* out) {
  Result<std::vector<wire::Received<wire::WorkRequestMsg>>> samples = work_reader_.Take();
  if (!samples.ok()) return spdlog::error("{}", samples.message());
  for (const auto& sample : *samples) {
    if (!sample.valid_data) continue;
    const wire::WorkRequestMsg& request = sample.msg;
    if (request.agent_id.empty()) {
      spdlog::warn("ignored a work request without an agent id");
      continue;
    }
    if (!FromItsAgent("work request", SendingAgent(work_reader_, sample), request.agent_id)) continue;
    const auto announced = limits_.find(request.agent_id);
    WorkDecision decision;
    if (announced != limits_.end() && !announced->second.invalid.empty()) {
      decision.reason = "agent " + request.agent_id + ": " + announced->second.invalid;
    } else if (announced == limits_.end() && request.kind == wire::AgentKind::kRobot) {
      // A robot's limits come with its status, which may arrive after its first request.
      decision.status = WorkStatus::kWait;
      decision.reason = "waiting for the robot's status (the leg speeds it can follow)";
    } else {
      decision = scheduler_.RequestWork(request.agent_id, request.study, static_cast<std::int64_t>(request.request_seq),
                                        NowUnixMs(), announced == limits_.end() ? LegSpeedLimit{} : announced->second.limit);
    }
    out->assignments.push_back(Assignment(request, decision));
  }
}

wire::TrialAssignmentMsg Service::Assignment(const wire::WorkRequestMsg& request, const WorkDecision& decision) {
  wire::TrialAssignmentMsg assignment;
  assignment.agent_id = request.agent_id;
  assignment.request_seq = request.request_seq;
  assignment.study = request.study;
  assignment.reason = decision.reason;
  assignment.status = static_cast<wire::AssignmentStatus>(decision.status);
  if (decision.status == WorkStatus::kRun) {
    const storage::TrialRow& trial = *decision.trial;
    const StudyConfig& config = *decision.config;
    const BuehlerGait gait = config.GaitAt(trial.parameters);
    assignment.trial_id = static_cast<std::uint64_t>(trial.id);
    assignment.lease_token = trial.lease_token;
    assignment.deadline_unix_ms = trial.deadline_unix_ms;
    assignment.frequency_hz = gait.frequency_hz;
    assignment.duty = gait.duty;
    assignment.sweep_rad = gait.sweep_rad;
    assignment.offset_rad = gait.offset_rad;
    assignment.leg_phase_rad.assign(gait.leg_phase_rad.begin(), gait.leg_phase_rad.end());
    assignment.duration_s = config.trial.duration_s;
    assignment.sample_rate_hz = config.trial.sample_rate_hz;
    assignment.parameter_names = config.ParameterNames();
    assignment.parameter_values = trial.parameters;
    assignment.settle_s = config.cost.settle_s;
    assignment.height_source = config.cost.height_source;
  }
  return assignment;
}

void Service::OnResults(Outgoing* out) {
  Result<std::vector<wire::Received<wire::TrialResultMsg>>> samples = result_reader_.Take(16);
  if (!samples.ok()) return spdlog::error("{}", samples.message());
  for (const auto& sample : *samples) {
    if (!sample.valid_data) continue;
    const wire::TrialResultMsg& msg = sample.msg;
    const Result<std::string> sender = SendingAgent(result_reader_, sample);
    if (!FromItsAgent("trial result", sender, msg.agent_id)) {
      // A forger is told so in its own partition; a result whose writer is gone has no one to tell.
      if (!sender.ok()) continue;
      const std::string reason = "the result names agent " + msg.agent_id + " but was sent by agent " + *sender;
      out->acks.push_back({*sender, {msg.agent_id, msg.trial_id, false, reason, false, std::nullopt}, false});
      continue;
    }
    const ResultDecision decision = scheduler_.SubmitResult(msg, NowUnixMs());
    if (decision.accepted) {
      spdlog::info("trial {} from {}: accepted{}{}", msg.trial_id, msg.agent_id, decision.reason.empty() ? "" : ", ",
                   decision.reason);
    } else {
      spdlog::warn("trial {} from {}: rejected: {}", msg.trial_id, msg.agent_id, decision.reason);
    }
    if (decision.study_completed) spdlog::info("study {} completed its budget", msg.study);
    out->acks.push_back({msg.agent_id,
                         {msg.agent_id, msg.trial_id, decision.accepted, decision.reason, decision.retry_later,
                          decision.cost},
                         true});
  }
}

void Service::Send(Outgoing* out, const Status& committed) {
  if (!committed.ok())
    spdlog::error("storing this round's {} results and {} trials failed, agents are told to try again: {}",
                  out->acks.size(), out->assignments.size(), committed.message());
  for (Outgoing::Ack& ack : out->acks) {
    if (!committed.ok() && ack.decided) {
      ack.msg.accepted = false;
      ack.msg.retry_later = true;
      ack.msg.cost.reset();
      ack.msg.reason = "could not store the result yet: " + committed.message();
    }
    if (Status written = ack_writers_.Write(ack.partition, ack.msg); !written.ok())
      spdlog::error("ack to {}: {}", ack.partition, written.message());
  }
  for (wire::TrialAssignmentMsg& assignment : out->assignments) {
    if (!committed.ok() && assignment.status == wire::AssignmentStatus::kRun) {
      assignment = Assignment({assignment.agent_id, assignment.study, assignment.request_seq},
                              WorkDecision{WorkStatus::kWait, "could not store the trial yet: " + committed.message(),
                                           std::nullopt, nullptr});
    } else if (assignment.status == wire::AssignmentStatus::kRun) {
      spdlog::info("trial {} (study {}) -> agent {}", assignment.trial_id, assignment.study, assignment.agent_id);
    }
    if (Status written = assignment_writers_.Write(assignment.agent_id, assignment); !written.ok())
      spdlog::error("assignment for {}: {}", assignment.agent_id, written.message());
  }
}

void Service::OnControl() {
  Result<std::vector<wire::Received<wire::ControlRequestMsg>>> admin = control_reader_.Take();
  if (!admin.ok()) return spdlog::error("{}", admin.message());
  for (const auto& sample : *admin)
    if (sample.valid_data) Answer(sample.msg, /*admin=*/true);
  Result<std::vector<wire::Received<wire::QueryRequestMsg>>> queries = query_reader_.Take();
  if (!queries.ok()) return spdlog::error("{}", queries.message());
  for (const auto& sample : *queries)
    if (sample.valid_data) Answer(sample.msg, /*admin=*/false);
}

void Service::Answer(const wire::ControlRequestMsg& request, bool admin) {
  if (admin) {
    const auto remembered = remembered_.find(request.client_id);
    if (remembered != remembered_.end() && remembered->second.request_id == request.request_id &&
        remembered->second.verb == request.verb &&
        remembered->second.body_hash == std::hash<std::string>{}(request.body_json)) {
      if (Status written = reply_writer_.Write(remembered->second.reply); !written.ok())
        spdlog::error("reply to {}: {}", request.client_id, written.message());
      return;
    }
  }
  // A change arriving on the query topic is refused: with DDS Security only the admin topic's
  // permissions say who may change the server's state.
  const Result<nlohmann::json> answer =
      !admin && !wire::IsQueryVerb(request.verb)
          ? Result<nlohmann::json>(Status::PermissionDenied(
                "'" + request.verb + "' changes the server's state and is not a query; send it on gaitopt/admin_request"))
          : AnswerControl(&scheduler_, store_.get(), request.verb, request.body_json, NowUnixMs(), request.client_id);
  if (request.verb == "study.create" && answer.ok() && answer->contains("study")) {
    const nlohmann::json& study = answer->at("study");
    spdlog::info("study {} created ({}, budget {})", study.value("name", ""), study.value("algorithm", ""),
                 study.value("budget", 0));
  }
  wire::ControlReplyMsg reply{request.client_id, request.request_id, answer.ok(), answer.message(),
                              answer.ok() ? "" : std::string(StatusCodeName(answer.code())),
                              answer.ok() ? answer->dump() : ""};
  if (reply.body_json.size() > kMaxReplyBytes) {
    // Beyond what a DDS sample may carry (deploy/dds MaxSampleSize); the database file has it all.
    const Status too_big = Status::FailedPrecondition(
        request.verb + ": the answer is " + std::to_string(reply.body_json.size() >> 20) +
        " MiB, more than a reply carries; read it from the database file with --db");
    reply.ok = false;
    reply.error = too_big.message();
    reply.error_code = StatusCodeName(too_big.code());
    reply.body_json.clear();
  }
  if (Status written = reply_writer_.Write(reply); !written.ok())
    spdlog::error("reply to {}: {}", request.client_id, written.message());
  if (admin && reply.body_json.size() + reply.error.size() <= kMaxRememberedReplyBytes) {
    if (!remembered_.contains(request.client_id)) {
      remembered_order_.push_back(request.client_id);
      if (remembered_order_.size() > kMaxRememberedClients) {
        remembered_.erase(remembered_order_.front());
        remembered_order_.pop_front();
      }
    }
    remembered_[request.client_id] = {request.request_id, request.verb, std::hash<std::string>{}(request.body_json),
                                      std::move(reply)};
  }
}

}  // namespace gaitopt::server
