// gaitopt-robot: the agent on the robot's computer (DESIGN §8). Joins a study on a running
// gaitopt-server and runs each trial it is handed on the physical robot: ROS 2 ros2_control motors,
// motion capture (a ROS 2 bridge's messages or a csv replay) and optionally an IMU as the robot config
// file says, a real-time control loop, safety stops, and operator prompts around each trial unless --auto.
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>

#include "program/program.h"
#include "agent/agent_runtime.h"
#include "robot-agent/csv_mocap.h"
#include "robot-agent/health_check.h"
#include "robot-agent/operator_console.h"
#include "robot-agent/robot_body.h"
#include "robot-agent/ros2_backends.h"

namespace {

using namespace gaitopt;

struct RobotOptions {
  agent::AgentOptions agent;
  std::string config_path;
  std::string state_dir = "var/agents";
  bool auto_mode = false;
  bool check_config = false;
  bool check = false;
  int rt_priority = 0;
};

// SCHED_FIFO at the given priority and locked memory, so that page faults and other processes do not
// delay the control loop. Needs CAP_SYS_NICE / a memlock limit (see deploy/systemd/gaitopt-robot.service).
void MakeRealTime(int priority) {
  if (priority <= 0) return;
  sched_param param{};
  param.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &param) != 0)
    spdlog::warn("cannot run at SCHED_FIFO priority {}: {} (the loop runs, with more jitter)", priority,
                 std::strerror(errno));
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) spdlog::warn("cannot lock memory: {}", std::strerror(errno));
}

// The capture a csv motion-capture backend replays; null for any other backend.
Result<std::unique_ptr<robot::MocapRecording>> LoadRecording(const robot::RobotConfig& config) {
  if (config.mocap.backend != robot::MocapBackend::kCsv) return std::unique_ptr<robot::MocapRecording>();
  Result<robot::MocapRecording> loaded = robot::LoadViconCsv(config.mocap.csv_path);
  if (!loaded.ok()) return loaded.status();
  return std::make_unique<robot::MocapRecording>(std::move(loaded).value());
}

// Fills in what the command line left to defaults and the program options: the agent id, the DDS
// domain and configuration, and the outbox file in the state folder, which is created if need be.
Status CompleteAgentOptions(const program::ProgramOptions& program, RobotOptions* run) {
  agent::AgentOptions& options = run->agent;
  if (options.agent_id.empty()) options.agent_id = agent::DefaultAgentId(options.kind);
  options.domain_id = program.domain_id;
  options.dds_config = program.dds_config;
  if (options.outbox_path.empty()) {
    std::error_code error;
    std::filesystem::create_directories(run->state_dir, error);
    if (error) return Status::IOError("cannot create " + run->state_dir + ": " + error.message());
    options.outbox_path = (std::filesystem::path(run->state_dir) / (options.agent_id + ".outbox.db")).string();
  }
  return Status::Ok();
}

// Runs the agent on body until the study is complete, --max-trials or a stop signal; returns the exit
// status. The control loop runs at --rt-priority from the moment the agent has joined.
int RunAgent(const RobotOptions& run, agent::Body* body, std::shared_ptr<wire::Participant> participant) {
  const agent::AgentOptions& options = run.agent;
  Result<std::unique_ptr<agent::AgentRuntime>> runtime = agent::AgentRuntime::Create(options, body, participant);
  if (!runtime.ok()) {
    std::cerr << "gaitopt-robot: " << runtime.message() << "\n";
    return 1;
  }
  MakeRealTime(run.rt_priority);
  spdlog::info("agent {} on study {} ({} mode, outbox {}); gaits up to {:.3g} rad/s ({} rad/s less torque margin {})",
               options.agent_id, options.study, run.auto_mode ? "unattended" : "operator", options.outbox_path,
               options.leg_speed_limit.usable_rad_s(), options.leg_speed_limit.max_velocity_rad_s,
               options.leg_speed_limit.torque_margin);
  Result<agent::AgentSummary> summary = (*runtime)->Run(program::StopRequested());
  if (!summary.ok()) {
    std::cerr << "gaitopt-robot: " << summary.message() << "\n";
    return 1;
  }
  spdlog::info("agent {} ran {} trial(s): {}", options.agent_id, summary->trials_run, summary->Describe());
  return 0;
}

// dds.socket_buffer: the receive buffer each DDS config the agent uses asks for, against net.core.rmem_max.
robot::CheckResult SocketBufferCheck(const robot::RobotConfig& config, const program::ProgramOptions& program) {
  Result<long long> rmem_max = robot::ReadRmemMax();
  if (!rmem_max.ok()) return {"dds.socket_buffer", true, rmem_max.message() + " (not checked)"};
  std::optional<long long> largest;
  for (const std::string& dds_config : {program.dds_config, config.ros_dds_config}) {
    Result<std::optional<long long>> requested = robot::RequestedReceiveBufferBytes(dds_config);
    if (!requested.ok()) return {"dds.socket_buffer", false, requested.message()};
    if (*requested && (!largest || **requested > *largest)) largest = *requested;
  }
  return robot::CheckSocketBuffer(largest, *rmem_max);
}

// The drivers' health check (health_check.h), with the socket buffer's first; logged, and printed to out.
robot::HealthReport CheckHealth(const robot::RobotConfig& config, const robot::CheckResult& socket_buffer,
                                robot::MotorBus* motors, robot::MocapSource* mocap, robot::PowerSource* battery,
                                robot::ImuSource* imu, std::ostream& out) {
  spdlog::info("checking the drivers: {}; {}{}{} (at most {} s for discovery, {} s measuring)", motors->Describe(),
               mocap != nullptr ? mocap->Describe() : "no motion capture", battery != nullptr ? "; " + battery->Describe() : "",
               imu != nullptr ? "; " + imu->Describe() : "", config.check.discovery_s, config.check.window_s);
  robot::HealthReport report = robot::CheckDrivers(motors, mocap, battery, imu, config, program::StopRequested());
  report.checks.insert(report.checks.begin(), socket_buffer);
  out << report.Format() << std::flush;
  return report;
}

// Connects to the robot's drivers (on the config's ROS domain when it has its own), builds the robot's
// body, behind the operator's prompts unless --auto, and runs the agent on it; returns the exit status.
int RunOnRobot(const RobotOptions& run, const robot::RobotConfig& config,
               std::unique_ptr<robot::MocapRecording> recording, const program::ProgramOptions& program) {
  // Before DDS, which may refuse to start on a buffer the kernel caps.
  const robot::CheckResult socket_buffer = SocketBufferCheck(config, program);
  try {
    auto participant = std::make_shared<wire::Participant>(program.domain_id, program.dds_config);
    std::shared_ptr<wire::Participant> drivers = participant;
    if (!config.ros_dds_config.empty() && config.ros_domain_id == program.domain_id) {
      std::cerr << "gaitopt-robot: the robot config's ros_dds_config needs a ros_domain_id other than --domain "
                << program.domain_id << "\n";
      return 2;
    }
    if (config.ros_domain_id >= 0 && config.ros_domain_id != program.domain_id)
      drivers = std::make_shared<wire::Participant>(
          config.ros_domain_id, config.ros_dds_config.empty() ? program.dds_config : config.ros_dds_config);
    robot::Ros2ControlBus motors(*drivers, config.motors);
    std::unique_ptr<robot::MocapSource> mocap;
    if (recording) mocap = std::make_unique<robot::CsvReplaySource>(std::move(*recording), config.mocap.csv_path);
    else if (config.mocap.backend != robot::MocapBackend::kNone) mocap = robot::MakeRos2MocapSource(*drivers, config.mocap);
    std::unique_ptr<robot::PowerSource> battery;
    if (config.energy.backend == robot::EnergyBackend::kRos2Battery)
      battery = robot::MakeRos2PowerSource(*drivers, config.energy);
    std::unique_ptr<robot::ImuSource> imu;
    if (config.imu.backend == robot::ImuBackend::kRos2Imu) imu = robot::MakeRos2ImuSource(*drivers, config.imu);
    spdlog::info("robot {}: {}; {}; energy from {}; heights from {}; control loop at {} Hz", config.name,
                 motors.Describe(), mocap ? mocap->Describe() : "no motion capture (speed from the operator)", battery ? battery->Describe() : "the joints (mechanical)",
                 imu ? imu->Describe() + " (IMU trials, height_source imu)" : "motion capture", config.control_rate_hz);
    robot::HealthReport health = CheckHealth(config, socket_buffer, &motors, mocap.get(), battery.get(), imu.get(),
                                             run.check ? std::cout : std::cerr);
    if (run.check) {
      std::cout << (health.ok() ? "the drivers are ready\n" : "failed: " + health.Failures() + "\n");
      return health.ok() ? 0 : 1;
    }
    if (!health.ok()) {
      std::cerr << "gaitopt-robot: the drivers' health check failed (" << health.Failures()
                << "); no trial is run until it passes (gaitopt-robot --check re-runs it)\n";
      return 1;
    }
    robot::RobotBody robot_body(config, &motors, mocap.get(), battery.get(), imu.get());
    robot::FdLineSource stdin_lines(STDIN_FILENO);
    robot::OperatorConsole console(&stdin_lines, &std::cerr);
    robot::OperatorBody operator_body(&robot_body, &console, &program::StopRequested(), config.trace.operator_speed);
    agent::Body* body = run.auto_mode ? static_cast<agent::Body*>(&robot_body) : &operator_body;
    return RunAgent(run, body, participant);
  } catch (const wire::DdsError& error) {
    if (!socket_buffer.ok) std::cerr << robot::HealthReport{{socket_buffer}}.Format();
    std::cerr << "gaitopt-robot: " << error.what() << "\n";
    return 1;
  }
}

// Loads the robot config (and its csv capture); with --check-config reports on it, otherwise runs the
// agent on the robot. Returns the exit status.
int Run(RobotOptions run, const program::ProgramOptions& program) {
  Result<robot::RobotConfig> config = robot::LoadRobotConfig(run.config_path);
  if (!config.ok()) {
    std::cerr << "gaitopt-robot: " << config.message() << "\n";
    return 1;
  }
  Result<std::unique_ptr<robot::MocapRecording>> recording = LoadRecording(*config);
  if (!recording.ok()) {
    std::cerr << "gaitopt-robot: " << recording.message() << "\n";
    return 1;
  }
  if (run.check_config) {
    std::cout << run.config_path << ": ok (" << config->name << ", " << robot::MotorBackendName(config->motors.backend)
              << " motors, " << robot::MocapBackendName(config->mocap.backend) << " motion capture"
              << (config->imu.backend == robot::ImuBackend::kNone ? "" : ", ros2-imu IMU (heights from the IMU)") << ")\n";
    return 0;
  }
  if (run.check) return RunOnRobot(run, *config, std::move(recording).value(), program);
  if (run.auto_mode && config->trace.operator_speed) {
    std::cerr << "gaitopt-robot: the robot config's trace.speed_source is operator, which needs an operator to "
                 "measure each trial's distance: run without --auto\n";
    return 2;
  }
  run.agent.leg_speed_limit = robot::LegSpeedLimitOf(*config);
  if (Status status = CompleteAgentOptions(program, &run); !status.ok()) {
    std::cerr << "gaitopt-robot: " << status.message() << "\n";
    return 1;
  }
  return RunOnRobot(run, *config, std::move(recording).value(), program);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gaitopt-robot: the robot agent; runs a study's trials on the physical robot through its ROS 2 "
               "drivers (ros2_control motors, motion capture), with safety stops and operator prompts"};
  program::ProgramOptions program;
  RobotOptions run;
  run.agent.kind = wire::AgentKind::kRobot;
  app.add_option("--study", run.agent.study, "study to work on");
  app.add_option("--config", run.config_path, "robot config file (JSON; example deploy/robots/qrhex.json)")->required();
  app.add_flag("--auto", run.auto_mode, "run unattended: no operator prompts before and after each trial");
  app.add_flag("--check-config", run.check_config, "validate the config (and a csv capture) and exit");
  app.add_flag("--check", run.check,
               "check the drivers and exit (0 when all pass): topics matched and arriving at their rates with fresh "
               "stamps, joint names, the DDS socket buffer against net.core.rmem_max; the same check runs before "
               "the first trial, which is not started when it fails");
  app.add_option("--agent-id", run.agent.agent_id, "agent id (default robot-<host>-<pid>)");
  app.add_option("--outbox", run.agent.outbox_path, "outbox SQLite file (default <state-dir>/<agent-id>.outbox.db)");
  app.add_option("--state-dir", run.state_dir, "folder for the default outbox file")->capture_default_str();
  app.add_option("--max-trials", run.agent.max_trials, "stop after this many trials (0 = until the study is complete)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--resend-interval", run.agent.resend_interval_s, "seconds between re-sends of an unacknowledged result")
      ->check(CLI::PositiveNumber);
  app.add_option("--rt-priority", run.rt_priority, "run the process at this SCHED_FIFO priority (0 = normal scheduling)")
      ->check(CLI::Range(0, 99))->capture_default_str();
  program::AddProgramOptions(app, &program);
  if (int status = program::ParseCommandLine(app, argc, argv); status >= 0) return status;
  program::SetupLogging("gaitopt-robot", program.log_level);
  program::InstallStopSignals();
  if (run.agent.study.empty() && !run.check_config && !run.check) {
    std::cerr << "gaitopt-robot: --study is required\n" << app.help();
    return 2;
  }
  return Run(run, program);
}
