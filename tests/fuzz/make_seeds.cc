// Writes the fuzz targets' seed corpus (tests/fuzz/corpus/<target>/): the shipped study, model and robot
// files, a motion-capture export, each control verb with a body it accepts, and one serialised sample of
// every wire message, valid trial results among them. The committed corpus is this program's output:
//   make_fuzz_seeds SOURCE_DIR OUT_DIR
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

#include "idl/cdr.h"
#include "idl/messages.h"
#include "idl/ros2_messages.h"
#include "tests/fuzz/fuzz_server.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace gaitopt;

void Write(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << bytes;
}

void CopyAll(const fs::path& from, const fs::path& to) {
  for (const fs::directory_entry& entry : fs::directory_iterator(from)) {
    std::ifstream in(entry.path(), std::ios::binary);
    Write(to, entry.path().filename().string(), std::string(std::istreambuf_iterator<char>(in), {}));
  }
}

// A 2 s trace at 50 Hz from t = 0 (what FuzzServer's studies ask for): bouncing at 6 Hz, walking 0.2 m/s.
Trace FuzzTrace() {
  Trace trace;
  trace.sample_rate_hz = 50.0;
  for (int i = 0; i < 100; ++i) {
    const double t = i / 50.0;
    trace.t_s.push_back(t);
    trace.z_m.push_back(0.15 + 0.01 * std::sin(2.0 * std::numbers::pi * 6.0 * t));
    trace.x_m.push_back(0.2 * t);
    trace.y_m.push_back(0.0);
  }
  return trace;
}

void TrialResultSeeds(const fs::path& dir) {
  TrialResult good;  // empty agent id: takes the identity of a trial just issued
  good.outcome.kind = OutcomeKind::kCompleted;
  good.outcome.trace = FuzzTrace();
  good.outcome.energy_j = 40.0;
  good.outcome.mass_kg = 7.0;
  Write(dir, "completed", wire::EncodeSample(good));
  TrialResult nan = good;
  nan.outcome.trace.z_m[50] = std::nan("");
  Write(dir, "nan-height", wire::EncodeSample(nan));
  TrialResult wall_clock = good;
  for (double& t : wall_clock.outcome.trace.t_s) t += 1.8e9;
  Write(dir, "wall-clock", wire::EncodeSample(wall_clock));
  // Scored from an IMU: the track without heights and 2 s of vertical acceleration at 200 Hz.
  TrialResult imu = good;
  imu.outcome.trace.z_m.clear();
  imu.outcome.height_source = "imu";
  imu.outcome.imu.sample_rate_hz = 200.0;
  for (int i = 0; i < 400; ++i) {
    const double t = i / 200.0, w = 2.0 * std::numbers::pi * 6.0;
    imu.outcome.imu.t_s.push_back(t);
    imu.outcome.imu.accel_z_mps2.push_back(-0.01 * w * w * std::sin(w * t));
  }
  Write(dir, "imu", wire::EncodeSample(imu));
  TrialResult imu_nan = imu;
  imu_nan.outcome.imu.accel_z_mps2[123] = std::nan("");
  Write(dir, "imu-nan", wire::EncodeSample(imu_nan));
  // Finite accelerations near the largest double overflow the spectrum (found by this target).
  TrialResult imu_overflow = imu;
  for (std::size_t k = 0; k < imu_overflow.outcome.imu.accel_z_mps2.size(); k += 2) imu_overflow.outcome.imu.accel_z_mps2[k] = 1e308;
  Write(dir, "imu-overflow", wire::EncodeSample(imu_overflow));
  // The speed an operator measured on the floor, and one that is not a distance.
  TrialResult floor = good;
  floor.outcome.speed_source = "operator";
  floor.outcome.operator_distance_m = 1.5;
  Write(dir, "operator", wire::EncodeSample(floor));
  floor.outcome.operator_distance_m = -std::numeric_limits<double>::infinity();
  Write(dir, "operator-infinite", wire::EncodeSample(floor));
  TrialResult failed;
  failed.outcome.kind = OutcomeKind::kFailed;
  failed.outcome.reason = "motor fault";
  Write(dir, "failed", wire::EncodeSample(failed));
  TrialResult forged = good;
  forged.agent_id = "intruder";
  forged.trial_id = 1;
  forged.study = "fuzz-1";
  Write(dir, "forged", wire::EncodeSample(forged));
}

void WireSeeds(const fs::path& dir) {
  const auto put = [&](int type, const std::string& name, const std::string& bytes) {
    Write(dir, name, std::string(1, static_cast<char>(type)) + bytes);
  };
  put(0, "agent-status", wire::EncodeSample(wire::AgentStatusMsg{"sim-1", wire::AgentKind::kSim, wire::AgentState::kRunning,
                                                                 "qrhex", 7, "host", 123, "0.1.0",
                                                                 "CN=sim,OU=sim,O=gaitopt-lab", 1798761600000}));
  put(1, "server-presence", wire::EncodeSample(wire::ServerPresenceMsg{"server-1", "host", 99, "/var/gaitopt.db", 1, "0.1.0"}));
  put(2, "work-request", wire::EncodeSample(wire::WorkRequestMsg{"sim-1", "qrhex", 3, wire::AgentKind::kSim}));
  wire::TrialAssignmentMsg assignment;
  assignment.agent_id = "sim-1";
  assignment.status = wire::AssignmentStatus::kRun;
  assignment.study = "qrhex";
  assignment.leg_phase_rad = {0.0, 0.0, 3.14, 3.14};
  assignment.parameter_names = {"duty", "sweep_rad"};
  assignment.parameter_values = {0.5, 1.2};
  put(3, "assignment", wire::EncodeSample(assignment));
  TrialResult result;
  result.agent_id = "sim-1";
  result.outcome.trace = FuzzTrace();
  put(4, "trial-result", wire::EncodeSample(result));
  put(5, "result-ack", wire::EncodeSample(wire::ResultAckMsg{"sim-1", 7, true, "", false, -23.5}));
  put(6, "control-request", wire::EncodeSample(wire::ControlRequestMsg{"cli-1", 1, "trials", R"({"name": "qrhex"})"}));
  put(7, "control-reply", wire::EncodeSample(wire::ControlReplyMsg{"cli-1", 1, true, "", "", "{}"}));
  wire::ros2::Float64MultiArray command;
  command.data = {1.0, 2.0, 3.0, 4.0};
  put(8, "ros2-float64-multi-array", wire::ros2::EncodeSample(command));
  wire::ros2::JointState joints;
  joints.name = {"fl", "fr", "rl", "rr"};
  joints.position = {0.1, 0.2, 0.3, 0.4};
  put(9, "ros2-joint-state", wire::ros2::EncodeSample(joints));
  wire::ros2::PoseStamped pose;
  pose.header.frame_id = "world";
  pose.pose.position = {1.0, 0.0, 0.15};
  put(10, "ros2-pose-stamped", wire::ros2::EncodeSample(pose));
}

void ControlSeeds(const fs::path& dir) {
  const auto put = [&](int verb, const std::string& name, const std::string& body) {
    Write(dir, name, std::string(1, static_cast<char>(verb)) + body);
  };
  put(0, "study-create", json{{"study", json::parse(fuzz::FuzzStudyJson("created"))}}.dump());
  put(1, "study-list", "");
  put(2, "study-show", R"({"name": "fuzz-1"})");
  put(3, "trials", R"({"name": "fuzz-1"})");
  put(4, "best", R"({"name": "fuzz-1"})");
  put(5, "posterior", R"({"name": "fuzz-1"})");
  put(6, "regret", R"({"name": "fuzz-1"})");
  put(7, "agents", "{}");
  put(8, "events", R"({"name": "fuzz-1"})");
  put(9, "calibration-add", json{{"name", "fuzz-1"},
                                 {"gamma", {{"leg_stiffness_n_per_m", 1.0}, {"joint_damping_nms_per_rad", 1.0},
                                            {"max_joint_torque_nm", 1.0}, {"leg_mass_kg", 1.0}}},
                                 {"sse", 1.0}, {"rms", 0.5}, {"samples", 3}}.dump());
  put(10, "ping", "");
  put(11, "study-enqueue", R"({"name": "fuzz-1", "gait": {"duty": 0.5, "sweep_rad": 1.2}})");
  put(12, "study-tell", R"({"name": "fuzz-1", "gait": {"duty": 0.45, "sweep_rad": 0.9}, "cost": -3.5, "speed_mps": 0.4})");
  put(13, "trace", R"({"trial_id": 1})");
  put(14, "trial", R"({"trial_id": 1})");
  put(15, "study-stop", R"({"name": "fuzz-1"})");
  put(16, "study-resume", R"({"name": "fuzz-1"})");
  put(17, "study-extend", R"({"name": "fuzz-1", "budget": 50})");
  put(18, "study-clone", R"({"name": "fuzz-1", "new_name": "fuzz-clone", "set": {"budget": 3}})");
  put(19, "study-archive", R"({"name": "fuzz-1"})");
  Write(dir, "raw-verb", std::string(1, '\xff') + "study.delete\n{\"name\": \"fuzz-1\"}");
}

// A study of each algorithm with its settings, beside the shipped files.
void StudySeeds(const fs::path& dir) {
  json base = json::parse(fuzz::FuzzStudyJson("seed"));
  base["budget"] = 20;
  json nelder_mead = base;
  nelder_mead["algorithm"] = {{"name", "nelder-mead"}, {"xatol", 1e-3}, {"initial_simplex", {{0.3, 0.5}, {0.7, 0.5}, {0.5, 2.0}}}};
  Write(dir, "nelder-mead.json", nelder_mead.dump(2));
  json annealing = base;
  annealing["algorithm"] = {{"name", "annealing"}, {"t0", 2.0}, {"t_min", 0.1}, {"cooling", 0.9}, {"initial", "random"}};
  Write(dir, "annealing.json", annealing.dump(2));
  json ucl = base;
  ucl["algorithm"] = {{"name", "ucl"}, {"policy", "softmax"}, {"temperature", 0.2}, {"refit_every", 2}};
  ucl["cost"] = {{"alpha", 0.3}, {"harmonics", 5}, {"window_hz", 0.5}, {"noise_sd", 1.0}};
  ucl["prior"] = {{"study", "fuzz-1"}};
  Write(dir, "ucl.json", ucl.dump(2));
  json grid = base;
  grid.erase("budget");
  grid["algorithm"] = {{"name", "grid"}, {"repeats", 2}};
  grid["space"].push_back({{"name", "frequency_hz"}, {"lower", 1.0}, {"upper", 4.0}, {"steps", 4}});
  grid["gait"] = {{"offset_rad", 0.1}, {"leg_phase_rad", {0, 3.14159, 3.14159, 0}}};
  Write(dir, "grid.json", grid.dump(2));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 || std::string(argv[1]) == "--help") {
    std::fprintf(stderr, "usage: make_fuzz_seeds SOURCE_DIR OUT_DIR\nwrites the fuzz targets' seed corpus\n");
    return argc == 2 ? 0 : 2;
  }
  const fs::path source = argv[1], out = argv[2];
  CopyAll(source / "deploy/studies", out / "study_file");
  StudySeeds(out / "study_file");
  CopyAll(source / "deploy/models", out / "model_file");
  CopyAll(source / "deploy/robots", out / "robot_config");
  Write(out / "mocap_csv", "objects.csv",
        "Objects\n100\n,,qrhex,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n,,deg,deg,deg,mm,mm,mm\n"
        "10,0,0,0,0,1000,-20,150\n11,0,0,11.4591559,0,1005,-20,151\n12,0,,,,,,\n13,0,0,0,0,1015,-20,149\n");
  Write(out / "mocap_csv", "metres.csv", "200\nFrame,Sub Frame,TX,TY,TZ,RX,RY,RZ\n,,m,m,m,rad,rad,rad\n1,0,0.5,0,0.2,0,0,0.3\n");
  ControlSeeds(out / "control_verb");
  TrialResultSeeds(out / "trial_result");
  WireSeeds(out / "wire_sample");
  std::printf("seeds written to %s\n", out.c_str());
  return 0;
}
