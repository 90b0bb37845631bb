// C++ forms of the wire messages (idl/gaitopt.idl) and typed writers/readers that convert between them
// and the structs idlc generates. Programs speak these types only; the C structs stay inside idl/.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gait/status.h"
#include "gait/trace.h"
#include "idl/dds.h"

namespace gaitopt::wire {

enum class AgentKind { kRobot = 0, kSim = 1 };
enum class AgentState { kIdle = 0, kRunning = 1, kDelivering = 2, kStopping = 3 };
enum class AssignmentStatus { kRun = 0, kWait = 1, kStudyComplete = 2, kRefused = 3 };

const char* AgentKindName(AgentKind kind);    // "robot" / "sim"
const char* AgentStateName(AgentState state);  // "idle" / "running" / "delivering" / "stopping"

struct AgentStatusMsg {
  std::string agent_id;
  AgentKind kind = AgentKind::kSim;
  AgentState state = AgentState::kIdle;
  std::string study;
  std::uint64_t trial_id = 0;
  std::string host;
  std::int32_t pid = 0;
  std::string version;
  std::string identity;  // the agent's DDS Security certificate subject; empty when unsecured
  std::int64_t identity_expires_unix_ms = 0;
  double max_joint_velocity_rad_s = 0.0;  // the gaits it can follow (LegSpeedLimit); 0 = any
  double torque_margin = 0.0;
};

struct ServerPresenceMsg {
  std::string server_id;
  std::string host;
  std::int32_t pid = 0;
  std::string db_path;
  std::uint64_t started_unix_ms = 0;
  std::string version;
};

struct WorkRequestMsg {
  std::string agent_id;
  std::string study;
  std::uint64_t request_seq = 0;
  AgentKind kind = AgentKind::kSim;
};

struct TrialAssignmentMsg {
  std::string agent_id;
  std::uint64_t request_seq = 0;
  AssignmentStatus status = AssignmentStatus::kRefused;
  std::string reason;
  std::string study;
  std::uint64_t trial_id = 0;
  std::uint64_t lease_token = 0;
  std::int64_t deadline_unix_ms = 0;
  double frequency_hz = 0.0;
  double duty = 0.0;
  double sweep_rad = 0.0;
  double offset_rad = 0.0;
  std::vector<double> leg_phase_rad;
  double duration_s = 0.0;
  double sample_rate_hz = 0.0;
  std::vector<std::string> parameter_names;
  std::vector<double> parameter_values;
  double settle_s = 0.0;  // the study's cost.settle_s
  std::string height_source;  // the study's cost.height_source
};

using TrialResultMsg = TrialResult;  // gait/trace.h: one description of a result

struct ResultAckMsg {
  std::string agent_id;
  std::uint64_t trial_id = 0;
  bool accepted = false;
  std::string reason;
  bool retry_later = false;  // the server could not store the result now (full disk): keep it, send it again
  std::optional<double> cost;  // a completed trial's cost as the server scored it
};

// A control verb for the server. Verbs that only read (IsQueryVerb) travel as QueryRequestMsg on
// gaitopt/query_request, the others (creating a study, storing a calibration) as ControlRequestMsg on
// gaitopt/admin_request, so that DDS Security permissions can let a viewer ask questions without letting
// it change anything. The server answers a query on either topic, a change only on the admin topic.
struct ControlRequestMsg {
  std::string client_id;
  std::uint64_t request_id = 0;
  std::string verb;
  std::string body_json;
};
struct QueryRequestMsg : ControlRequestMsg {};

// True for the verbs that only read the server's state: study.list, study.show, trials, best, posterior,
// regret, agents, events and ping.
bool IsQueryVerb(const std::string& verb);

struct ControlReplyMsg {
  std::string client_id;
  std::uint64_t request_id = 0;
  bool ok = false;
  std::string error;
  std::string error_code;  // StatusCodeName of the failure when !ok
  std::string body_json;
};

// The topic name, generated type and QoS of each message; specialised in messages.cc.
template <typename Msg>
struct Wire;

// A message as read: the data when valid_data, and whether its instance still has live writers.
template <typename Msg>
struct Received {
  bool valid_data = false;
  bool instance_alive = true;
  dds_instance_handle_t publication_handle = 0;  // the writer it came from (Reader::WriterPartitions)
  Msg msg;  // for an invalid sample only the key fields are filled
};

// The DDS partition an agent's own assignments and acks travel in, "agent/<agent id>": its readers see
// only its own, and DDS Security permissions can grant an identity only its own agents' partitions.
std::string AgentPartition(const std::string& agent_id);
// The agent an agent partition belongs to ("" for any other partition): the inverse of AgentPartition.
std::string AgentOfPartition(const std::string& partition);
// The pattern the server reads every agent's partition with.
inline constexpr const char* kEveryAgentPartition = "agent/*";

template <typename Msg>
class Writer {
 public:
  // partition: the DDS partition to publish in; empty for the default partition.
  explicit Writer(const Participant& participant, const std::string& partition = "");
  Status Write(const Msg& msg);
  // Unregisters the instance of msg's key, so readers see it lose its writer.
  Status Unregister(const Msg& msg);
  int MatchedReaders() const { return writer_.MatchedReaders(); }
  bool WaitForReaders(int count, std::chrono::milliseconds timeout) const {
    return writer_.WaitForReaders(count, timeout);
  }

 private:
  UntypedWriter writer_;
};

template <typename Msg>
class Reader {
 public:
  // partition: the DDS partition to read from; empty for the default partition.
  explicit Reader(const Participant& participant, const std::string& partition = "");
  // Takes every sample now available (up to `max`).
  Result<std::vector<Received<Msg>>> Take(int max = 64);
  dds_entity_t condition() const { return reader_.condition(); }
  int MatchedWriters() const { return reader_.MatchedWriters(); }
  // The partitions of the writer a sample came from; see UntypedReader::WriterPartitions.
  Result<std::vector<std::string>> WriterPartitions(const Received<Msg>& sample) {
    return reader_.WriterPartitions(sample.publication_handle);
  }

 private:
  UntypedReader reader_;
};

}  // namespace gaitopt::wire
