// load_agents: many canned-result agents in one process, for the server's ingest and round-trip
// benchmarks (tests/bench/server_load.py). Each agent speaks in its own partition, as a real one does:
// it asks for work, answers each assignment at once with a canned result (a 30 s x 100 Hz trace, 96 KB on
// the wire, the trial's own length and rate), waits for the ack and asks again. One thread drives every
// agent from one waitset.
//
// Modes:
//   ingest      every agent answers; prints trials/s and the result -> ack latency (p50, p99)
//   round_trip  --hold agents each take one trial and keep it (trials in flight), the others answer as
//               in ingest; prints the work request -> assignment latency (p50, p99) of the answering ones
// The first trial of each agent is a warm-up (the server's per-agent writers match then); the figures are
// over the --seconds that follow. JSON on stdout.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "idl/dds.h"
#include "idl/messages.h"
#include "program/program.h"

namespace {

using namespace gaitopt;
using Clock = std::chrono::steady_clock;

double MillisecondsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// One canned agent: its four DDS entities in its partition and where it is in ask / deliver.
struct Agent {
  Agent(const wire::Participant& participant, std::string agent_id, bool holds)
      : id(std::move(agent_id)),
        hold(holds),
        requests(participant, wire::AgentPartition(id)),
        results(participant, wire::AgentPartition(id)),
        assignments(participant, wire::AgentPartition(id)),
        acks(participant, wire::AgentPartition(id)) {}
  std::string id;
  bool hold = false;  // keeps the first trial it gets
  wire::Writer<wire::WorkRequestMsg> requests;
  wire::Writer<wire::TrialResultMsg> results;
  wire::Reader<wire::TrialAssignmentMsg> assignments;
  wire::Reader<wire::ResultAckMsg> acks;
  enum class State { kAsking, kDelivering, kHolding, kDone } state = State::kAsking;
  std::uint64_t request_seq = 0;
  bool request_out = false;     // the request of request_seq was sent
  std::uint64_t trial_id = 0;
  Clock::time_point sent;       // of the last request or result
  Clock::time_point next_send;  // when to send the request (again)
  int completed = 0;
};

// A trace the server scores as a steady walk: the trial's own duration and rate.
TrialOutcome CannedOutcome(const wire::TrialAssignmentMsg& assignment) {
  TrialOutcome outcome;
  outcome.kind = OutcomeKind::kCompleted;
  outcome.trace.sample_rate_hz = assignment.sample_rate_hz;
  const int samples = static_cast<int>(std::lround(assignment.duration_s * assignment.sample_rate_hz));
  for (int i = 0; i < samples; ++i) {
    const double t = i / assignment.sample_rate_hz;
    outcome.trace.t_s.push_back(t);
    outcome.trace.z_m.push_back(0.12 + 0.01 * std::sin(2.0 * std::numbers::pi * assignment.frequency_hz * t));
    outcome.trace.x_m.push_back(0.3 * t);
    outcome.trace.y_m.push_back(0.0);
  }
  return outcome;
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const auto index = static_cast<std::size_t>(std::min<double>(values.size() - 1, std::floor(p * values.size())));
  return values[index];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"load_agents: canned-result agents driving a gaitopt-server, timing ingest and round trips (JSON)"};
  program::ProgramOptions program_options;
  program::AddProgramOptions(app, &program_options);
  std::string study, mode = "ingest", prefix = "load";
  int agent_count = 1, hold = 0;
  double seconds = 10.0, timeout_s = 120.0;
  app.add_option("--study", study, "the study to work on")->required();
  app.add_option("--mode", mode, "ingest or round_trip")->check(CLI::IsMember({"ingest", "round_trip"}));
  app.add_option("--agents", agent_count, "answering agents")->check(CLI::Range(1, 1024));
  app.add_option("--hold", hold, "round_trip: agents that each keep one trial in flight")->check(CLI::Range(0, 64));
  app.add_option("--seconds", seconds, "measured time after every agent's warm-up trial")->check(CLI::PositiveNumber);
  app.add_option("--timeout", timeout_s, "give up when the warm-up takes longer than this, s")->check(CLI::PositiveNumber);
  app.add_option("--prefix", prefix, "agent ids are PREFIX-1, PREFIX-2, ...");
  int stop_after = 0;
  app.add_option("--stop-after", stop_after, "stop once this many results are acknowledged in all (0: run --seconds)")
      ->check(CLI::NonNegativeNumber);
  if (const int exit = program::ParseCommandLine(app, argc, argv); exit >= 0) return exit;

  std::unique_ptr<wire::Participant> participant;
  try {
    participant = std::make_unique<wire::Participant>(program_options.domain_id, program_options.dds_config);
  } catch (const wire::DdsError& error) {
    std::cerr << "load_agents: " << error.what() << "\n";
    return 1;
  }
  std::vector<std::unique_ptr<Agent>> agents;
  for (int i = 0; i < agent_count + hold; ++i)
    agents.push_back(std::make_unique<Agent>(*participant, prefix + "-" + std::to_string(i + 1), i >= agent_count));
  wire::WaitSet waitset(*participant);
  for (const auto& agent : agents) {
    waitset.Attach(agent->assignments.condition());
    waitset.Attach(agent->acks.condition());
  }

  const Clock::time_point start = Clock::now();
  std::optional<Clock::time_point> measuring_since;
  std::vector<double> result_to_ack_ms, request_to_assignment_ms;
  int measured_trials = 0, rejected = 0, retry_later = 0;
  std::uint64_t seq_base = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
  for (auto& agent : agents) agent->request_seq = seq_base;

  while (true) {
    const Clock::time_point now = Clock::now();
    if (measuring_since && MillisecondsBetween(*measuring_since, now) >= seconds * 1000.0) break;
    int acknowledged = 0;
    for (const auto& agent : agents) acknowledged += agent->completed;
    if (stop_after > 0 && acknowledged >= stop_after) break;
    // A study that completed (its budget spent) ends the run early.
    if (std::all_of(agents.begin(), agents.end(), [](const auto& a) {
          return a->state == Agent::State::kDone || a->state == Agent::State::kHolding;
        }))
      break;
    if (!measuring_since && MillisecondsBetween(start, now) > timeout_s * 1000.0) {
      std::cerr << "load_agents: the warm-up did not finish in " << timeout_s << " s\n";
      return 1;
    }
    for (auto& agent : agents) {
      if (agent->state == Agent::State::kAsking && now >= agent->next_send) {
        if (!agent->request_out) agent->sent = now;  // the round trip starts at the first send
        agent->request_out = true;
        (void)agent->requests.Write({agent->id, study, agent->request_seq, wire::AgentKind::kSim});
        // Requests are volatile: one lost before matching is sent again after a second.
        agent->next_send = now + std::chrono::seconds(1);
      }
    }
    waitset.Wait(std::chrono::milliseconds(20));
    for (auto& agent : agents) {
      Result<std::vector<wire::Received<wire::TrialAssignmentMsg>>> assignments = agent->assignments.Take();
      if (assignments.ok()) {
        for (const auto& sample : *assignments) {
          const wire::TrialAssignmentMsg& assignment = sample.msg;
          if (!sample.valid_data || agent->state != Agent::State::kAsking || assignment.request_seq != agent->request_seq)
            continue;
          const Clock::time_point at = Clock::now();
          if (assignment.status == wire::AssignmentStatus::kWait) {
            agent->next_send = at + std::chrono::milliseconds(50);
            ++agent->request_seq;
            agent->request_out = false;
            continue;
          }
          if (assignment.status != wire::AssignmentStatus::kRun) {
            agent->state = Agent::State::kDone;
            agent->completed = std::max(agent->completed, 1);
            if (assignment.status != wire::AssignmentStatus::kStudyComplete)
              std::cerr << "load_agents: " << agent->id << ": " << assignment.reason << "\n";
            continue;
          }
          if (measuring_since && !agent->hold) request_to_assignment_ms.push_back(MillisecondsBetween(agent->sent, at));
          if (agent->hold) {
            agent->state = Agent::State::kHolding;
            agent->completed = 1;
            continue;
          }
          wire::TrialResultMsg result{agent->id, assignment.trial_id, assignment.lease_token, study,
                                      CannedOutcome(assignment)};
          agent->trial_id = assignment.trial_id;
          agent->state = Agent::State::kDelivering;
          agent->sent = Clock::now();
          (void)agent->results.Write(result);
        }
      }
      Result<std::vector<wire::Received<wire::ResultAckMsg>>> acks = agent->acks.Take();
      if (acks.ok()) {
        for (const auto& sample : *acks) {
          if (!sample.valid_data || agent->state != Agent::State::kDelivering || sample.msg.trial_id != agent->trial_id)
            continue;
          if (sample.msg.retry_later) {
            ++retry_later;
            continue;
          }
          const Clock::time_point at = Clock::now();
          if (measuring_since) {
            result_to_ack_ms.push_back(MillisecondsBetween(agent->sent, at));
            ++measured_trials;
            if (!sample.msg.accepted) ++rejected;
          }
          ++agent->completed;
          agent->state = Agent::State::kAsking;
          ++agent->request_seq;
          agent->request_out = false;
          agent->next_send = at;
        }
      }
    }
    if (!measuring_since &&
        std::all_of(agents.begin(), agents.end(), [](const auto& a) { return a->completed >= 1; }))
      measuring_since = Clock::now();
  }
  if (!measuring_since && stop_after > 0) measuring_since = Clock::now();
  if (!measuring_since) {
    std::cerr << "load_agents: the study completed during the warm-up\n";
    return 1;
  }
  const double measured_s = MillisecondsBetween(*measuring_since, Clock::now()) / 1000.0;
  nlohmann::json report = {
      {"mode", mode},
      {"agents", agent_count},
      {"held_trials", hold},
      {"seconds", measured_s},
      {"trials", measured_trials},
      {"trials_per_s", measured_trials / measured_s},
      {"rejected", rejected},
      {"retry_later", retry_later},
      {"result_to_ack_ms", {{"p50", Percentile(result_to_ack_ms, 0.5)}, {"p99", Percentile(result_to_ack_ms, 0.99)}}},
      {"request_to_assignment_ms",
       {{"p50", Percentile(request_to_assignment_ms, 0.5)}, {"p99", Percentile(request_to_assignment_ms, 0.99)},
        {"samples", request_to_assignment_ms.size()}}}};
  std::cout << report.dump() << "\n";
  return 0;
}
