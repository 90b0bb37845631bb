// forge_agent: a test tool that speaks the wire contract like an agent, to check how the server treats
// results it must reject. It asks for one trial on a study, then sends forged results for it (wrong
// lease token, unknown trial, NaN in the trace, wrong length, wrong sample rate, another agent's trial
// sent by that other agent, a result naming another agent than the one sending it) and, when asked, a
// valid result and its duplicate. Prints one JSON line per step on stdout.
// With --control VERB --body-file FILE it instead sends one control request with the file's bytes as its
// body, as a hostile client could, and prints the server's reply. With --snoop AGENT it instead listens in
// AGENT's partition, as an eavesdropper on another agent's work would, and prints the first assignment
// it overhears.
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <limits>
#include <numbers>
#include <thread>

#include <unistd.h>

#include "idl/messages.h"
#include "program/program.h"

namespace {

namespace wire = gaitopt::wire;
using nlohmann::json;

struct Forger {
  // Speaks as agent_id, the agent it poses as, in its partition, and as a second agent, its impostor
  // "<agent_id>-impostor", in that one's.
  Forger(int domain, const std::string& config, const std::string& agent_id)
      : participant(domain, config),
        requests(participant, wire::AgentPartition(agent_id)),
        results(participant, wire::AgentPartition(agent_id)),
        impostor_results(participant, wire::AgentPartition(agent_id + "-impostor")),
        assignments(participant, wire::AgentPartition(agent_id)),
        acks(participant, wire::AgentPartition(agent_id)),
        impostor_acks(participant, wire::AgentPartition(agent_id + "-impostor")),
        waitset(participant) {
    waitset.Attach(assignments.condition());
    waitset.Attach(acks.condition());
    waitset.Attach(impostor_acks.condition());
  }
  wire::Participant participant;
  wire::Writer<wire::WorkRequestMsg> requests;
  wire::Writer<wire::TrialResultMsg> results;
  wire::Writer<wire::TrialResultMsg> impostor_results;
  wire::Reader<wire::TrialAssignmentMsg> assignments;
  wire::Reader<wire::ResultAckMsg> acks;
  wire::Reader<wire::ResultAckMsg> impostor_acks;
  wire::WaitSet waitset;
};

bool RequestTrial(Forger& forger, const std::string& agent_id, const std::string& study, double timeout_s,
                  wire::TrialAssignmentMsg* out) {
  wire::WorkRequestMsg request{agent_id, study, 1, wire::AgentKind::kSim};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  auto next_send = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() < deadline) {
    if (std::chrono::steady_clock::now() >= next_send) {
      (void)forger.requests.Write(request);
      next_send += std::chrono::milliseconds(500);
    }
    forger.waitset.Wait(std::chrono::milliseconds(100));
    auto samples = forger.assignments.Take();
    if (!samples.ok()) return false;
    for (const auto& sample : *samples)
      if (sample.valid_data && sample.msg.agent_id == agent_id && sample.msg.request_seq == 1) {
        *out = sample.msg;
        return true;
      }
  }
  return false;
}

// A well-formed result for the assignment: every sample finite, the expected count and rate.
wire::TrialResultMsg ValidResult(const std::string& agent_id, const wire::TrialAssignmentMsg& assignment) {
  wire::TrialResultMsg result;
  result.agent_id = agent_id;
  result.trial_id = assignment.trial_id;
  result.lease_token = assignment.lease_token;
  result.study = assignment.study;
  gaitopt::TrialOutcome& outcome = result.outcome;
  outcome.kind = gaitopt::OutcomeKind::kCompleted;
  outcome.trace.sample_rate_hz = assignment.sample_rate_hz;
  const auto samples = static_cast<std::size_t>(std::llround(assignment.duration_s * assignment.sample_rate_hz));
  for (std::size_t i = 0; i < samples; ++i) {
    const double t = static_cast<double>(i) / assignment.sample_rate_hz;
    outcome.trace.t_s.push_back(t);
    outcome.trace.z_m.push_back(0.14 + 0.01 * std::sin(2.0 * std::numbers::pi * assignment.frequency_hz * t));
    outcome.trace.x_m.push_back(0.5 * t);
    outcome.trace.y_m.push_back(0.0);
  }
  outcome.energy_j = 100.0;
  outcome.mass_kg = 4.225;
  return result;
}

// Sends result from the agent's own writer, or from the impostor's when by_impostor.
bool SendAndAwaitAck(Forger& forger, const wire::TrialResultMsg& result, bool by_impostor, double timeout_s,
                     wire::ResultAckMsg* ack) {
  if (!(by_impostor ? forger.impostor_results : forger.results).Write(result).ok()) return false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    forger.waitset.Wait(std::chrono::milliseconds(100));
    auto samples = forger.acks.Take();
    auto impostors = forger.impostor_acks.Take();
    if (!samples.ok() || !impostors.ok()) return false;
    samples->insert(samples->end(), impostors->begin(), impostors->end());
    for (const auto& sample : *samples)
      if (sample.valid_data && sample.msg.agent_id == result.agent_id && sample.msg.trial_id == result.trial_id) {
        *ack = sample.msg;
        return true;
      }
  }
  return false;
}

// Sends one control request whose body is `body` as it is (not necessarily JSON) and prints the reply.
int SendControl(const gaitopt::program::ProgramOptions& program, const std::string& verb, const std::string& body,
                double timeout_s, int repeat) {
  wire::Participant participant(program.domain_id, program.dds_config);
  wire::Writer<wire::ControlRequestMsg> requests(participant);
  wire::Reader<wire::ControlReplyMsg> replies(participant);
  wire::WaitSet waitset(participant);
  waitset.Attach(replies.condition());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (requests.MatchedReaders() < 1 || replies.MatchedWriters() < 1) {
    if (std::chrono::steady_clock::now() >= deadline) {
      std::cerr << "forge_agent: no server matched\n";
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // Its own id per process: the server takes a request with the last one's client id, id, verb and body for
  // a repeat of it.
  const std::string client_id = "forger-control-" + std::to_string(getpid());
  // With --repeat the same request (same id) goes `repeat` times, as a client that heard no reply sends it.
  int answered = 0;
  for (int sent = 0; sent < repeat; ++sent) {
    if (!requests.Write(wire::ControlRequestMsg{client_id, 1, verb, body}).ok()) return 1;
    while (answered <= sent && std::chrono::steady_clock::now() < deadline) {
      waitset.Wait(std::chrono::milliseconds(100));
      auto samples = replies.Take();
      if (!samples.ok()) return 1;
      for (const auto& sample : *samples)
        if (sample.valid_data && sample.msg.client_id == client_id) {
          ++answered;
          std::cout << json{{"step", "control"}, {"ok", sample.msg.ok}, {"error", sample.msg.error},
                            {"error_code", sample.msg.error_code}, {"body", sample.msg.body_json}}
                           .dump()
                    << std::endl;
        }
    }
  }
  if (answered >= repeat) return 0;
  std::cerr << "forge_agent: no reply to " << verb << "\n";
  return 1;
}

// Listens for assignments to agent_id; 0 after printing the first one, 1 when none came in time.
int Snoop(const gaitopt::program::ProgramOptions& program, const std::string& agent_id, double timeout_s) {
  wire::Participant participant(program.domain_id, program.dds_config);
  wire::Reader<wire::TrialAssignmentMsg> assignments(participant, wire::AgentPartition(agent_id));
  wire::WaitSet waitset(participant);
  waitset.Attach(assignments.condition());
  std::cout << json{{"step", "listening"}}.dump() << std::endl;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    waitset.Wait(std::chrono::milliseconds(100));
    auto samples = assignments.Take();
    if (!samples.ok()) return 1;
    for (const auto& sample : *samples)
      if (sample.valid_data && sample.msg.status == wire::AssignmentStatus::kRun) {
        std::cout << json{{"step", "overheard"}, {"trial_id", sample.msg.trial_id},
                          {"lease_token", sample.msg.lease_token}}
                         .dump()
                  << std::endl;
        return 0;
      }
  }
  std::cerr << "forge_agent: overheard no assignment of " << agent_id << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"forge_agent: sends forged trial results to a gaitopt-server (test tool)"};
  gaitopt::program::ProgramOptions program;
  std::string study, agent_id = "forger";
  bool then_valid = false;
  double timeout_s = 20.0;
  int repeat = 1;
  std::string control_verb, body_file, snoop;
  app.add_option("--study", study, "study to ask a trial of");
  app.add_option("--control", control_verb, "send one control request of this verb instead (with --body-file)");
  app.add_option("--body-file", body_file, "the control request's body, sent byte for byte");
  app.add_option("--repeat", repeat, "send the control request this many times with the same request id")
      ->check(CLI::Range(1, 100));
  app.add_option("--agent-id", agent_id, "the agent id to pose as");
  app.add_option("--snoop", snoop, "listen for this agent's assignments instead, and print the first");
  app.add_flag("--then-valid", then_valid, "after the forgeries, send a valid result and then the same again");
  app.add_option("--timeout", timeout_s, "seconds to wait for each answer");
  gaitopt::program::AddProgramOptions(app, &program);
  if (int status = gaitopt::program::ParseCommandLine(app, argc, argv); status >= 0) return status;
  if (!snoop.empty()) return Snoop(program, snoop, timeout_s);
  if (!control_verb.empty()) {
    std::ifstream file(body_file, std::ios::binary);
    std::stringstream body;
    body << file.rdbuf();
    return SendControl(program, control_verb, body.str(), timeout_s, repeat);
  }
  if (study.empty()) {
    std::cerr << "forge_agent: --study is required\n";
    return 2;
  }

  Forger forger(program.domain_id, program.dds_config, agent_id);
  wire::TrialAssignmentMsg assignment;
  if (!RequestTrial(forger, agent_id, study, timeout_s, &assignment) ||
      assignment.status != wire::AssignmentStatus::kRun) {
    std::cerr << "forge_agent: got no trial to run on study " << study << "\n";
    return 1;
  }
  std::cout << json{{"step", "assignment"}, {"trial_id", assignment.trial_id}}.dump() << std::endl;
  (void)forger.acks.Take();  // discard any stale acks

  struct Step {
    std::string name;
    wire::TrialResultMsg result;
    bool by_impostor = false;
  };
  std::vector<Step> steps;
  const wire::TrialResultMsg valid = ValidResult(agent_id, assignment);
  wire::TrialResultMsg forged = valid;
  forged.lease_token ^= 0x5a5a5a5aULL;
  steps.push_back({"wrong_lease_token", forged});
  forged = valid;
  forged.trial_id = assignment.trial_id + 1000000;
  steps.push_back({"unknown_trial", forged});
  forged = valid;
  forged.outcome.trace.z_m[forged.outcome.trace.z_m.size() / 2] = std::numeric_limits<double>::quiet_NaN();
  steps.push_back({"nan_in_trace", forged});
  forged = valid;
  gaitopt::Trace& trace = forged.outcome.trace;
  for (auto* values : {&trace.t_s, &trace.z_m, &trace.x_m, &trace.y_m}) values->resize(values->size() / 2);
  steps.push_back({"wrong_length", forged});
  forged = valid;
  forged.outcome.trace.sample_rate_hz *= 2.0;
  steps.push_back({"wrong_sample_rate", forged});
  forged = valid;
  forged.agent_id = agent_id + "-impostor";
  steps.push_back({"other_agents_trial", forged, /*by_impostor=*/true});  // the impostor learnt the lease
  steps.push_back({"forged_agent_id", forged});  // the agent names the impostor as the sender
  if (then_valid) {
    steps.push_back({"valid", valid});
    steps.push_back({"duplicate", valid});
  }
  for (const auto& [name, result, by_impostor] : steps) {
    wire::ResultAckMsg ack;
    if (!SendAndAwaitAck(forger, result, by_impostor, timeout_s, &ack)) {
      std::cerr << "forge_agent: no acknowledgement for " << name << "\n";
      return 1;
    }
    std::cout << json{{"step", name}, {"accepted", ack.accepted}, {"reason", ack.reason}}.dump() << std::endl;
  }
  return 0;
}
