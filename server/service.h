// gaitopt-server's DDS service: reads agent status, work requests, results and control requests from
// one waitset, turns them into Scheduler calls, and answers. Every decision is stored before it is
// sent. A malformed or foreign message is answered with its reason and logged as an event; it never
// stops the service.
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "gait/status.h"
#include "idl/dds.h"
#include "idl/messages.h"
#include "server/agent_writers.h"
#include "server/model_worker.h"
#include "server/scheduler.h"
#include "server/single_server.h"
#include "storage/server_store.h"

namespace gaitopt::server {

struct ServiceOptions {
  std::string db_path;
  int domain_id = 0;
  std::string dds_config;
};

class Service {
 public:
  // How long a starting server listens for another server's presence before it serves.
  static constexpr std::chrono::milliseconds kPresenceWait{1500};

  // Locks and opens the database, joins the DDS domain, makes sure no other server serves it, and
  // rebuilds the studies. Fails with the reason (another server: FailedPrecondition naming it).
  static Result<std::unique_ptr<Service>> Start(const ServiceOptions& options);
  // Serves until *stop becomes true.
  void Run(const std::atomic<bool>& stop);

 private:
  Service(DatabaseLock lock, std::unique_ptr<storage::ServerStore> store, const ServiceOptions& options,
          wire::ServerPresenceMsg presence);
  // Announces this server and listens kPresenceWait for others; fails when one started earlier.
  Status ClaimDomain();
  // Warns once about each server that appears while this one serves (it refuses to start on its own).
  void OnServerPresence();
  template <typename Handler>
  void Guarded(const char* what, Handler&& handler);
  void OnAgentStatus();
  // True when `sender` (the agent whose partition a message's writer is in) is the agent_id the message
  // names; otherwise logs why and records a forged_agent_id event (once per sender and name).
  bool FromItsAgent(const char* what, const Result<std::string>& sender, const std::string& agent_id);
  // The acks and assignments decided in one round of the loop, sent once the round's group commit
  // (Scheduler::BeginGroup/EndGroup) holds: nothing is announced before it is durable.
  struct Outgoing {
    struct Ack {
      std::string partition;  // the agent whose partition it goes to (the sender, for a forged result)
      wire::ResultAckMsg msg;
      bool decided = true;    // the scheduler's decision, which holds only if the group commits
    };
    std::vector<Ack> acks;
    std::vector<wire::TrialAssignmentMsg> assignments;
  };
  void OnWorkRequests(Outgoing* out);
  void OnResults(Outgoing* out);
  // Sends what the round decided; when its commit failed, results are to be sent again (retry_later) and
  // trials are not handed out (wait), for nothing of them was stored.
  void Send(Outgoing* out, const Status& committed);
  void OnControl();
  // Answers one control request; admin says whether it came on the admin topic (else the query topic).
  void Answer(const wire::ControlRequestMsg& request, bool admin);
  static wire::TrialAssignmentMsg Assignment(const wire::WorkRequestMsg& request, const WorkDecision& decision);

  DatabaseLock lock_;
  std::unique_ptr<storage::ServerStore> store_;
  Scheduler scheduler_;
  wire::ServerPresenceMsg presence_;
  std::set<std::string> other_servers_;
  bool secured_ = false;  // this server's participant runs DDS Security
  static constexpr std::size_t kMaxForgeriesRecorded = 4096;
  static constexpr std::size_t kMaxReplyBytes = std::size_t{40} << 20;  // under the configs' 48 MiB samples
  std::set<std::string> forgeries_seen_;
  // The last reply to each of the most recent admin clients: a client that heard no reply (the reply writer
  // had not yet discovered its reader) sends the same request again, and a change is not made twice. Replies
  // larger than kMaxRememberedReplyBytes are not kept (admin replies are a study or less).
  struct RememberedReply {
    std::uint64_t request_id = 0;
    std::string verb;
    std::size_t body_hash = 0;  // of the request's body: a repeat is the same request, not just the same id
    wire::ControlReplyMsg reply;
  };
  static constexpr std::size_t kMaxRememberedClients = 64;
  static constexpr std::size_t kMaxRememberedReplyBytes = std::size_t{1} << 20;
  std::map<std::string, RememberedReply> remembered_;
  std::deque<std::string> remembered_order_;  // oldest first
  // Each connected agent's announced leg-speed limit, or why it was refused (AgentStatus).
  struct AnnouncedLimit {
    LegSpeedLimit limit;
    std::string invalid;  // non-empty: the agent announced an invalid limit and gets no work
  };
  std::map<std::string, AnnouncedLimit> limits_;
  wire::Participant participant_;
  wire::Writer<wire::ServerPresenceMsg> presence_writer_;
  wire::Reader<wire::ServerPresenceMsg> presence_reader_;
  wire::Reader<wire::AgentStatusMsg> status_reader_;
  wire::Reader<wire::WorkRequestMsg> work_reader_;
  wire::Reader<wire::TrialResultMsg> result_reader_;
  wire::Reader<wire::ControlRequestMsg> control_reader_;  // gaitopt/admin_request
  wire::Reader<wire::QueryRequestMsg> query_reader_;      // gaitopt/query_request
  AgentWriters<wire::TrialAssignmentMsg> assignment_writers_;  // per agent, in its partition
  AgentWriters<wire::ResultAckMsg> ack_writers_;
  wire::Writer<wire::ControlReplyMsg> reply_writer_;
  wire::WaitSet waitset_;
  // Refits and rebuilds, off the loop; it wakes the waitset when one is done. Last: it stops (and its
  // thread stops calling into waitset_) before anything above goes.
  ModelWorker model_worker_;
};

// Wall-clock time in unix milliseconds.
std::int64_t NowUnixMs();

}  // namespace gaitopt::server
