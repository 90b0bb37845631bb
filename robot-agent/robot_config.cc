#include "robot-agent/robot_config.h"
#include "gait/json_text.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

namespace gaitopt::robot {
namespace {

using nlohmann::json;

std::string Number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// Reads the fields of one JSON object, remembering the first problem; the path prefixes every message.
class Fields {
 public:
  Fields(const json& object, std::string path, std::string* error) : object_(object), path_(std::move(path)), error_(error) {
    if (!object_.is_object()) Fail(path_.empty() ? "the config must be a JSON object" : path_ + " must be an object");
  }

  void Number(const char* key, double lower, double upper, double* out) {
    const json* value = Find(key);
    if (value == nullptr) return;
    if (!value->is_number()) return Fail(Name(key) + " must be a number");
    const double number = value->get<double>();
    if (!std::isfinite(number) || number < lower || number > upper)
      return Fail(Name(key) + " must be in [" + gaitopt::robot::Number(lower) + ", " + gaitopt::robot::Number(upper) +
                  "], got " + gaitopt::robot::Number(number));
    *out = number;
  }
  void Integer(const char* key, int lower, int upper, int* out) {
    const json* value = Find(key);
    if (value == nullptr) return;
    if (!value->is_number_integer() || value->get<long long>() < lower || value->get<long long>() > upper)
      return Fail(Name(key) + " must be an integer in [" + std::to_string(lower) + ", " + std::to_string(upper) + "]");
    *out = value->get<int>();
  }
  void Text(const char* key, std::string* out) {
    const json* value = Find(key);
    if (value == nullptr) return;
    if (!value->is_string()) return Fail(Name(key) + " must be a string");
    *out = value->get<std::string>();
  }
  void Boolean(const char* key, bool* out) {
    const json* value = Find(key);
    if (value == nullptr) return;
    if (!value->is_boolean()) return Fail(Name(key) + " must be true or false");
    *out = value->get<bool>();
  }
  // The member `key` (nullptr when absent), and flags it as known.
  const json* Find(const char* key) {
    known_.insert(key);
    if (!ok() || !object_.is_object()) return nullptr;
    auto it = object_.find(key);
    return it == object_.end() ? nullptr : &*it;
  }
  // Fails on members no reader asked for: a misspelt key must not silently fall back to a default.
  void RejectUnknown() {
    if (!ok() || !object_.is_object()) return;
    for (auto it = object_.begin(); it != object_.end(); ++it)
      if (!known_.count(it.key())) return Fail("unknown field " + Name(it.key().c_str()));
  }
  std::string Name(const char* key) const { return path_.empty() ? key : path_ + "." + key; }
  void Fail(const std::string& message) {
    if (error_->empty()) *error_ = message;
  }
  bool ok() const { return error_->empty(); }

 private:
  const json& object_;
  std::string path_;
  std::string* error_;
  std::set<std::string> known_;
};

void ReadJoint(const json& object, const std::string& path, JointConfig* joint, std::string* error) {
  Fields f(object, path, error);
  f.Text("name", &joint->name);
  if (f.ok() && f.Find("name") == nullptr) f.Fail(path + ".name is required");
  if (f.ok() && joint->name.empty()) f.Fail(path + ".name must not be empty");
  f.Number("direction", -1.0, 1.0, &joint->direction);
  if (f.ok() && joint->direction != 1.0 && joint->direction != -1.0)
    f.Fail(path + ".direction must be +1 or -1, got " + Number(joint->direction));
  f.Number("zero_offset_rad", -100.0, 100.0, &joint->zero_offset_rad);
  f.Number("max_velocity_rad_s", 0.1, 1000.0, &joint->max_velocity_rad_s);
  f.RejectUnknown();
}

void ReadMotors(const json& object, MotorConfig* motors, std::string* error) {
  Fields f(object, "motors", error);
  std::string backend = MotorBackendName(motors->backend);
  f.Text("backend", &backend);
  if (f.ok() && backend != "ros2-control") f.Fail("motors.backend must be \"ros2-control\", got \"" + backend + "\"");
  f.Text("controller", &motors->controller);
  f.Text("joint_state_topic", &motors->joint_state_topic);
  f.Number("joint_state_rate_hz", 1.0, 10000.0, &motors->joint_state_rate_hz);
  const json* joints = f.Find("joints");
  if (f.ok() && joints == nullptr) f.Fail("motors.joints is required: 4 joints, one per leg");
  if (f.ok() && (!joints->is_array() || joints->size() != static_cast<std::size_t>(kLegCount)))
    f.Fail("motors.joints must be an array of 4 joints (front-left, front-right, rear-left, rear-right)");
  for (int leg = 0; f.ok() && leg < kLegCount; ++leg)
    ReadJoint((*joints)[leg], "motors.joints[" + std::to_string(leg) + "]", &motors->joints[leg], error);
  std::set<std::string> names;
  for (int leg = 0; f.ok() && leg < kLegCount; ++leg)
    if (!names.insert(motors->joints[leg].name).second)
      f.Fail("motors.joints[" + std::to_string(leg) + "].name \"" + motors->joints[leg].name + "\" is used twice");
  f.RejectUnknown();
}

constexpr MocapBackend kMocapBackends[] = {MocapBackend::kRos2Pose, MocapBackend::kRos2Transform,
                                           MocapBackend::kRos2Tf, MocapBackend::kRos2Odometry,
                                           MocapBackend::kRos2RigidBodies, MocapBackend::kCsv, MocapBackend::kNone};

void ReadMocap(const json& object, const std::string& base_dir, MocapConfig* mocap, std::string* error) {
  Fields f(object, "mocap", error);
  std::string backend = MocapBackendName(mocap->backend);
  f.Text("backend", &backend);
  std::string names;
  bool known = false;
  for (MocapBackend candidate : kMocapBackends) {
    names += std::string(names.empty() ? "" : ", ") + "\"" + MocapBackendName(candidate) + "\"";
    if (backend == MocapBackendName(candidate)) mocap->backend = candidate, known = true;
  }
  if (!known) f.Fail("mocap.backend must be one of " + names + ", got \"" + backend + "\"");
  mocap->topic = DefaultMocapTopic(mocap->backend);
  f.Text("topic", &mocap->topic);
  f.Boolean("reliable", &mocap->reliable);
  f.Text("frame_id", &mocap->frame_id);
  f.Text("child_frame_id", &mocap->child_frame_id);
  f.Text("rigid_body", &mocap->rigid_body);
  f.Text("csv_path", &mocap->csv_path);
  f.Number("rate_hz", 1.0, 10000.0, &mocap->rate_hz);
  const auto strip = [](std::string* frame) {
    if (!frame->empty() && frame->front() == '/') frame->erase(0, 1);
  };
  strip(&mocap->frame_id);
  strip(&mocap->child_frame_id);
  if (f.ok() && mocap->backend == MocapBackend::kRos2Tf && (mocap->frame_id.empty() || mocap->child_frame_id.empty()))
    f.Fail("mocap.frame_id and mocap.child_frame_id are required with mocap.backend \"ros2-tf\" (the parent "
           "frame, e.g. \"world\", and the robot body's frame)");
  if (f.ok() && mocap->backend == MocapBackend::kRos2RigidBodies && mocap->rigid_body.empty())
    f.Fail("mocap.rigid_body is required with mocap.backend \"ros2-rigid-bodies\" (the body's rigid_body_name)");
  if (f.ok() && mocap->backend != MocapBackend::kCsv && mocap->backend != MocapBackend::kNone && mocap->topic.empty())
    f.Fail("mocap.topic must not be empty");
  if (f.ok() && mocap->backend == MocapBackend::kCsv) {
    if (mocap->csv_path.empty()) f.Fail("mocap.csv_path is required with mocap.backend \"csv\"");
    else if (std::filesystem::path(mocap->csv_path).is_relative())
      mocap->csv_path = (std::filesystem::path(base_dir) / mocap->csv_path).string();
  }
  f.RejectUnknown();
}

void ReadStand(const json& object, StandConfig* stand, std::string* error) {
  Fields f(object, "stand", error);
  if (const json* angles = f.Find("angles_rad"); angles != nullptr) {
    if (!angles->is_array() || angles->size() != static_cast<std::size_t>(kLegCount))
      f.Fail("stand.angles_rad must be an array of 4 angles");
    for (int leg = 0; f.ok() && leg < kLegCount; ++leg) {
      const json& angle = (*angles)[leg];
      if (!angle.is_number() || !std::isfinite(angle.get<double>()) || std::abs(angle.get<double>()) > 2 * 3.15)
        f.Fail("stand.angles_rad[" + std::to_string(leg) + "] must be a number in [-2 pi, 2 pi]");
      else stand->angles_rad[leg] = angle.get<double>();
    }
  }
  f.Number("height_m", 0.0, 2.0, &stand->height_m);
  f.Number("ramp_s", 0.1, 30.0, &stand->ramp_s);
  f.Number("settle_s", 0.1, 30.0, &stand->settle_s);
  f.RejectUnknown();
}

void ReadSafety(const json& object, SafetyConfig* safety, std::string* error) {
  Fields f(object, "safety", error);
  f.Number("max_pitch_rad", 0.01, 3.1416, &safety->max_pitch_rad);
  f.Number("max_roll_rad", 0.01, 3.1416, &safety->max_roll_rad);
  if (const json* corridor = f.Find("corridor"); corridor != nullptr) {
    Fields c(*corridor, "safety.corridor", error);
    CorridorConfig& box = safety->corridor;
    c.Number("x_min_m", -1000.0, 1000.0, &box.x_min_m);
    c.Number("x_max_m", -1000.0, 1000.0, &box.x_max_m);
    c.Number("y_min_m", -1000.0, 1000.0, &box.y_min_m);
    c.Number("y_max_m", -1000.0, 1000.0, &box.y_max_m);
    c.RejectUnknown();
    if (c.ok() && !(box.x_min_m < box.x_max_m)) c.Fail("safety.corridor.x_min_m must be below x_max_m");
    if (c.ok() && !(box.y_min_m < box.y_max_m)) c.Fail("safety.corridor.y_min_m must be below y_max_m");
  }
  f.Number("mocap_timeout_s", 0.005, 5.0, &safety->mocap_timeout_s);
  f.Number("joint_timeout_s", 0.005, 5.0, &safety->joint_timeout_s);
  f.Number("max_following_error_rad", 0.01, 10.0, &safety->max_following_error_rad);
  f.Number("following_error_time_s", 0.0, 5.0, &safety->following_error_time_s);
  f.Number("startup_timeout_s", 0.1, 120.0, &safety->startup_timeout_s);
  f.Number("torque_margin", 0.0, 0.95, &safety->torque_margin);
  f.RejectUnknown();
}

}  // namespace

LegSpeedLimit LegSpeedLimitOf(const RobotConfig& config) {
  double slowest = config.motors.joints[0].max_velocity_rad_s;
  for (const JointConfig& joint : config.motors.joints) slowest = std::min(slowest, joint.max_velocity_rad_s);
  return {slowest, config.safety.torque_margin};
}

const char* MotorBackendName(MotorBackend) { return "ros2-control"; }

const char* EnergyBackendName(EnergyBackend backend) {
  return backend == EnergyBackend::kRos2Battery ? "ros2-battery" : "mechanical";
}

const char* ImuBackendName(ImuBackend backend) { return backend == ImuBackend::kRos2Imu ? "ros2-imu" : "none"; }

const char* MocapBackendName(MocapBackend backend) {
  switch (backend) {
    case MocapBackend::kRos2Pose: return "ros2-pose";
    case MocapBackend::kRos2Transform: return "ros2-transform";
    case MocapBackend::kRos2Tf: return "ros2-tf";
    case MocapBackend::kRos2Odometry: return "ros2-odometry";
    case MocapBackend::kRos2RigidBodies: return "ros2-rigid-bodies";
    case MocapBackend::kCsv: return "csv";
    case MocapBackend::kNone: return "none";
  }
  return "csv";
}

const char* DefaultMocapTopic(MocapBackend backend) {
  switch (backend) {
    case MocapBackend::kRos2Pose: return "vrpn_mocap/qrhex/pose";
    case MocapBackend::kRos2Transform: return "vicon/qrhex/qrhex";
    case MocapBackend::kRos2Tf: return "tf";
    case MocapBackend::kRos2Odometry: return "odom";
    case MocapBackend::kRos2RigidBodies: return "rigid_bodies";
    case MocapBackend::kCsv:
    case MocapBackend::kNone: return "";
  }
  return "";
}

Result<RobotConfig> ParseRobotConfig(const std::string& json_text, const std::string& base_dir) {
  Result<json> parsed = ParseJsonText(json_text);
  if (!parsed.ok()) return parsed.status();
  const json document = std::move(parsed).value();
  RobotConfig config;
  std::string error;
  Fields f(document, "", &error);
  f.Text("name", &config.name);
  f.Number("mass_kg", 0.01, 1000.0, &config.mass_kg);
  f.Number("control_rate_hz", 10.0, 10000.0, &config.control_rate_hz);
  f.Integer("ros_domain_id", -1, 232, &config.ros_domain_id);
  f.Text("ros_dds_config", &config.ros_dds_config);
  if (!config.ros_dds_config.empty() && config.ros_domain_id < 0)
    f.Fail("ros_dds_config needs a ros_domain_id of its own (one process configures a domain once)");
  if (const json* motors = f.Find("motors"); motors != nullptr) ReadMotors(*motors, &config.motors, &error);
  else f.Fail("motors is required");
  if (const json* mocap = f.Find("mocap"); mocap != nullptr) ReadMocap(*mocap, base_dir, &config.mocap, &error);
  if (const json* stand = f.Find("stand"); stand != nullptr) ReadStand(*stand, &config.stand, &error);
  if (const json* safety = f.Find("safety"); safety != nullptr) ReadSafety(*safety, &config.safety, &error);
  if (const json* trace = f.Find("trace"); trace != nullptr) {
    Fields t(*trace, "trace", &error);
    t.Number("max_gap_s", 0.0, 5.0, &config.trace.max_gap_s);
    t.Number("max_feedback_lag_s", 0.001, 5.0, &config.trace.max_feedback_lag_s);
    std::string speed_source = "track";
    t.Text("speed_source", &speed_source);
    if (speed_source == "operator") config.trace.operator_speed = true;
    else if (speed_source != "track")
      t.Fail("trace.speed_source must be \"track\" or \"operator\", got \"" + speed_source + "\"");
    t.RejectUnknown();
  }
  if (const json* energy = f.Find("energy"); energy != nullptr) {
    Fields e(*energy, "energy", &error);
    std::string backend = EnergyBackendName(config.energy.backend);
    e.Text("backend", &backend);
    if (backend == "ros2-battery") config.energy.backend = EnergyBackend::kRos2Battery;
    else if (backend != "mechanical") e.Fail("energy.backend must be \"mechanical\" or \"ros2-battery\", got \"" + backend + "\"");
    e.Text("topic", &config.energy.topic);
    e.Number("rate_hz", 0.1, 10000.0, &config.energy.rate_hz);
    e.Number("max_gap_s", 0.001, 10.0, &config.energy.max_gap_s);
    if (e.ok() && config.energy.backend == EnergyBackend::kRos2Battery && config.energy.topic.empty())
      e.Fail("energy.topic must not be empty");
    e.RejectUnknown();
  }
  if (const json* imu = f.Find("imu"); imu != nullptr) {
    Fields i(*imu, "imu", &error);
    std::string backend = ImuBackendName(config.imu.backend);
    i.Text("backend", &backend);
    if (backend == "ros2-imu") config.imu.backend = ImuBackend::kRos2Imu;
    else if (backend != "none") i.Fail("imu.backend must be \"none\" or \"ros2-imu\", got \"" + backend + "\"");
    i.Text("topic", &config.imu.topic);
    i.Boolean("reliable", &config.imu.reliable);
    i.Number("rate_hz", 50.0, 4000.0, &config.imu.rate_hz);
    i.Number("max_gap_s", 0.001, 1.0, &config.imu.max_gap_s);
    if (const json* arm = i.Find("lever_arm_m"); arm != nullptr) {
      if (!arm->is_array() || arm->size() != 3 || !std::all_of(arm->begin(), arm->end(), [](const json& v) {
            return v.is_number() && std::isfinite(v.get<double>()) && std::abs(v.get<double>()) <= 2.0;
          }))
        i.Fail("imu.lever_arm_m must be [x, y, z], each a number in [-2, 2] m (from the IMU to the body centre, "
               "in the IMU's frame)");
      else
        config.imu.lever_arm_m = {(*arm)[0].get<double>(), (*arm)[1].get<double>(), (*arm)[2].get<double>()};
    }
    if (i.ok() && config.imu.backend == ImuBackend::kRos2Imu && config.imu.topic.empty()) i.Fail("imu.topic must not be empty");
    i.RejectUnknown();
  }
  if (const json* check = f.Find("check"); check != nullptr) {
    Fields c(*check, "check", &error);
    c.Number("discovery_s", 0.1, 120.0, &config.check.discovery_s);
    c.Number("window_s", 0.1, 60.0, &config.check.window_s);
    c.Number("min_rate_fraction", 0.0, 1.0, &config.check.min_rate_fraction);
    c.Number("max_stamp_age_s", 0.001, 60.0, &config.check.max_stamp_age_s);
    c.RejectUnknown();
  }
  f.RejectUnknown();
  if (error.empty() && config.mocap.backend == MocapBackend::kNone &&
      (config.imu.backend == ImuBackend::kNone || !config.trace.operator_speed))
    error = "mocap.backend \"none\" needs imu.backend \"ros2-imu\" (the heights) and trace.speed_source \"operator\" "
            "(the speed): without a pose of the body a trial has neither";
  if (!error.empty()) return Status::InvalidArgument(error);
  return config;
}

Result<RobotConfig> LoadRobotConfig(const std::string& path) {
  Result<std::string> text = ReadTextFile(path, "robot config", kMaxJsonBytes);
  if (!text.ok()) return text.status();
  const std::string base_dir = std::filesystem::path(path).parent_path().string();
  Result<RobotConfig> config = ParseRobotConfig(*text, base_dir.empty() ? "." : base_dir);
  if (!config.ok()) return Status::InvalidArgument(path + ": " + config.message());
  return config;
}

}  // namespace gaitopt::robot
