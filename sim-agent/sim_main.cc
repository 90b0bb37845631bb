// gaitopt-sim: a simulation agent. Joins a study on a running gaitopt-server and runs the trials it is
// handed in the planar QRHex model, as a robot agent would on the real robot. With --jobs N it runs N
// agents in one process (one thread, model and outbox each), sharing one DDS participant. --model loads
// the model's parameters from a JSON file (sim-agent/model_file.h); --reality-gap SEED makes each agent a
// simulated "physical" robot (sim-agent/reality_gap.h) that can stand in for the real one.
//
// Subcommands (sim-agent/commands.h): `gaitopt-sim calibrate` fits the model to a physical study (eq. 1),
// `gaitopt-sim emulate` serves a real robot's driver topics. Without one, it runs as an agent.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <optional>
#include <thread>

#include "program/program.h"
#include "agent/agent_runtime.h"
#include "sim-agent/commands.h"
#include "sim-agent/model_file.h"
#include "sim-agent/sim_body.h"

namespace {

struct RunOptions {
  gaitopt::agent::AgentOptions agent;
  std::string state_dir = "var/agents";
  double pace = 0.0;
  int jobs = 1;
  std::string model_file;                       // empty: the compiled defaults (= deploy/models/qrhex.json)
  std::optional<std::uint64_t> reality_gap_seed;  // set: every agent is a perturbed "physical" robot
  double imu_rate_hz = 0.0;                       // > 0: trials reported from a simulated IMU (SimImu)
  bool imu_noise_free = false;
};

// Runs one agent to the end; returns its exit status.
int RunAgent(const gaitopt::agent::AgentOptions& options, gaitopt::agent::Body* body,
             std::shared_ptr<gaitopt::wire::Participant> participant) {
  gaitopt::Result<std::unique_ptr<gaitopt::agent::AgentRuntime>> runtime =
      gaitopt::agent::AgentRuntime::Create(options, body, std::move(participant));
  if (!runtime.ok()) {
    std::cerr << "gaitopt-sim: " << options.agent_id << ": " << runtime.message() << "\n";
    return 1;
  }
  spdlog::info("agent {} on study {} (outbox {})", options.agent_id, options.study, options.outbox_path);
  gaitopt::Result<gaitopt::agent::AgentSummary> summary = (*runtime)->Run(gaitopt::program::StopRequested());
  if (!summary.ok()) {
    std::cerr << "gaitopt-sim: " << options.agent_id << ": " << summary.message() << "\n";
    return 1;
  }
  spdlog::info("agent {} ran {} trial(s): {}", options.agent_id, summary->trials_run, summary->Describe());
  return 0;
}

// The model parameters of --model, or the compiled defaults without it. Fails when the file cannot be
// loaded or the parameters are out of range.
gaitopt::Result<gaitopt::sim::ModelParams> LoadModelParams(const RunOptions& run) {
  gaitopt::sim::ModelParams params;
  if (!run.model_file.empty()) {
    gaitopt::Result<gaitopt::sim::ModelParams> loaded = gaitopt::sim::LoadModelFile(run.model_file);
    if (!loaded.ok()) return loaded.status();
    params = *loaded;
  }
  std::string why;
  if (!params.Valid(&why)) return gaitopt::Status::InvalidArgument("model parameters: " + why);
  return params;
}

// The agents of --jobs, each with its own id, outbox and simulated robot.
struct Agents {
  std::vector<gaitopt::agent::AgentOptions> options;
  std::vector<std::unique_ptr<gaitopt::sim::SimBody>> bodies;
};

// One agent per job from options: with --jobs N > 1, the ids get -1 ... -N appended; an outbox not
// given goes in the state folder; with --reality-gap, agent k's robot is seeded with SEED + k - 1.
Agents MakeAgents(const RunOptions& run, const gaitopt::agent::AgentOptions& options,
                  const gaitopt::sim::ModelParams& params) {
  Agents agents;
  for (int job = 1; job <= run.jobs; ++job) {
    gaitopt::agent::AgentOptions agent = options;
    if (run.jobs > 1) agent.agent_id += "-" + std::to_string(job);
    if (agent.outbox_path.empty())
      agent.outbox_path = (std::filesystem::path(run.state_dir) / (agent.agent_id + ".outbox.db")).string();
    agents.options.push_back(agent);
    // Each agent of --jobs is its own robot: its own random stream and motor temperatures.
    std::optional<gaitopt::sim::RealityGapOptions> gap;
    if (run.reality_gap_seed) {
      gap.emplace();
      gap->seed = *run.reality_gap_seed + static_cast<std::uint64_t>(job - 1);
    }
    std::optional<gaitopt::sim::SimImu> imu;
    if (run.imu_rate_hz > 0.0) {
      imu.emplace();
      imu->rate_hz = run.imu_rate_hz;
      if (run.imu_noise_free) imu->noise = gaitopt::sim::ImuNoise{0, 0, 0, 0, 0, 0, 0, 0};
      imu->seed = (run.reality_gap_seed.value_or(0) + static_cast<std::uint64_t>(job)) * 1000003ULL;
    }
    agents.bodies.push_back(std::make_unique<gaitopt::sim::SimBody>(params, run.pace, gap, imu));
  }
  return agents;
}

// Runs the agents in a thread each, sharing one DDS participant; returns the largest exit status.
int RunAgentThreads(const Agents& agents, const gaitopt::agent::AgentOptions& options) {
  std::shared_ptr<gaitopt::wire::Participant> participant;
  try {
    participant = std::make_shared<gaitopt::wire::Participant>(options.domain_id, options.dds_config);
  } catch (const std::exception& failure) {
    std::cerr << "gaitopt-sim: " << failure.what() << "\n";
    return 1;
  }
  std::vector<int> statuses(agents.options.size(), 0);
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < agents.options.size(); ++i)
    threads.emplace_back([&, i] { statuses[i] = RunAgent(agents.options[i], agents.bodies[i].get(), participant); });
  for (std::thread& thread : threads) thread.join();
  return *std::max_element(statuses.begin(), statuses.end());
}

// Runs the agents of --jobs to the end; returns the exit status: 2 for --outbox with more than one
// job, otherwise the largest of the agents'.
int RunAgents(RunOptions run, const gaitopt::program::ProgramOptions& program) {
  gaitopt::agent::AgentOptions& options = run.agent;
  if (options.agent_id.empty()) options.agent_id = gaitopt::agent::DefaultAgentId(options.kind);
  options.domain_id = program.domain_id;
  options.dds_config = program.dds_config;
  if (!options.outbox_path.empty() && run.jobs > 1) {
    std::cerr << "gaitopt-sim: --outbox names one file; with --jobs each agent needs its own (use --state-dir)\n";
    return 2;
  }
  std::error_code error;
  std::filesystem::create_directories(run.state_dir, error);
  if (error) {
    std::cerr << "gaitopt-sim: cannot create " << run.state_dir << ": " << error.message() << "\n";
    return 1;
  }
  gaitopt::Result<gaitopt::sim::ModelParams> params = LoadModelParams(run);
  if (!params.ok()) {
    std::cerr << "gaitopt-sim: " << params.message() << "\n";
    return 1;
  }
  Agents agents = MakeAgents(run, options, *params);
  spdlog::info("model {}{}", run.model_file.empty() ? "compiled defaults" : run.model_file,
               run.reality_gap_seed ? ", reality gap seed " + std::to_string(*run.reality_gap_seed) : "");
  if (run.jobs == 1) return RunAgent(agents.options.front(), agents.bodies.front().get(), nullptr);
  return RunAgentThreads(agents, options);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gaitopt-sim: a simulation agent that runs a study's trials in the planar QRHex model"};
  gaitopt::program::ProgramOptions program;
  RunOptions run;
  run.agent.kind = gaitopt::wire::AgentKind::kSim;
  app.add_option("--study", run.agent.study, "study to work on (runs as an agent)");
  app.add_option("--agent-id", run.agent.agent_id, "agent id (default sim-<host>-<pid>; with --jobs, -1, -2, ... appended)");
  app.add_option("--outbox", run.agent.outbox_path, "outbox SQLite file (default <state-dir>/<agent-id>.outbox.db)");
  app.add_option("--state-dir", run.state_dir, "folder for the default outbox files");
  app.add_option("--jobs", run.jobs, "agents (trials at once) in this process")->check(CLI::Range(1, 64));
  app.add_option("--pace", run.pace, "simulated seconds per wall-clock second; 0 = as fast as possible, 1 = real time")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--max-trials", run.agent.max_trials, "stop after this many trials (0 = until the study is complete)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--resend-interval", run.agent.resend_interval_s, "seconds between re-sends of an unacknowledged result")
      ->check(CLI::PositiveNumber);
  app.add_option("--model", run.model_file,
                 "model JSON file (sim-agent/model_file.h; keys left out keep their defaults, which are "
                 "deploy/models/qrhex.json's)")
      ->check(CLI::ExistingFile);
  app.add_option("--reality-gap", run.reality_gap_seed,
                 "run a perturbed \"physical\" robot seeded with SEED (battery shift, motor heating, friction, "
                 "leg-angle jitter, motion-capture noise); with --jobs, agent k uses SEED + k - 1")
      ->type_name("SEED");
  app.add_option("--imu-rate", run.imu_rate_hz,
                 "report each trial as a robot without motion capture does, for a study with cost.height_source "
                 "\"imu\": the planar track and a simulated on-board IMU's vertical acceleration at this rate, Hz (a "
                 "whole multiple of the trial's sample rate; 0 = heights, as motion capture)")
      ->check(CLI::Range(0.0, 4000.0));
  app.add_flag("--imu-noise-free", run.imu_noise_free, "with --imu-rate: the IMU's true readings (no noise, bias or attitude error)");
  gaitopt::program::AddProgramOptions(app, &program);
  // The subcommands take the program options too, so they may come before or after the subcommand.
  const gaitopt::sim::Subcommand calibrate = gaitopt::sim::AddCalibrateCommand(app, program);
  const gaitopt::sim::Subcommand emulate = gaitopt::sim::AddEmulateCommand(app, program);
  for (CLI::App* sub : {calibrate.app, emulate.app}) gaitopt::program::AddProgramOptions(*sub, &program);
  app.require_subcommand(0, 1);
  if (int status = gaitopt::program::ParseCommandLine(app, argc, argv); status >= 0) return status;
  gaitopt::program::SetupLogging("gaitopt-sim", program.log_level);
  for (const gaitopt::sim::Subcommand* sub : {&calibrate, &emulate})
    if (sub->app->parsed()) return sub->run();
  gaitopt::program::InstallStopSignals();
  if (run.agent.study.empty()) {
    std::cerr << "gaitopt-sim: --study is required\n" << app.help();
    return 2;
  }
  return RunAgents(run, program);
}
