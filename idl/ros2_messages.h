// ROS 2 interoperability without a ROS installation: C++ forms of the ROS 2 messages gaitopt exchanges
// with a robot's drivers, and typed writers/readers on ROS 2 topics. The messages travel as the DDS
// types of idl/ros2/*.idl, which carry ROS 2's DDS type names ("std_msgs::msg::dds_::Float64MultiArray_")
// and field layout, on ROS 2's DDS topic names ("rt/" + the ROS name), so a ROS 2 node on Cyclone DDS
// (rmw_cyclonedds_cpp) publishes to and subscribes from these writers and readers directly:
//
//   ros2::Ros2Writer<ros2::Float64MultiArray> commands(participant, "forward_position_controller/commands");
//   ros2::Ros2Reader<ros2::JointState> joints(participant, "joint_states");
//
// Used by the robot agent's ros2-control and ros2-pose back ends and by `gaitopt-sim emulate`.
//
// Errors: as in idl/dds.h, creating an entity throws DdsError (also for an invalid ROS topic name);
// writing and taking return a Status. Each writer and reader is used from one thread.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "gait/status.h"
#include "idl/dds.h"
#include "idl/qos.h"

namespace gaitopt::wire::ros2 {

// --- names ---

// The DDS topic name of a ROS 2 topic, as rmw_cyclonedds makes it: "rt/" + the fully qualified ROS name
// without its leading '/'. A relative name ("joint_states") is taken in the root namespace (no node
// namespace applies here). Fails unless the name is a valid ROS 2 topic name: non-empty, made of
// [A-Za-z0-9_/], no empty tokens ("//", a trailing '/'), no token starting with a digit; '~' and
// "{...}" substitutions are not supported.
Result<std::string> DdsTopicName(const std::string& ros_topic);

// --- builtin_interfaces and std_msgs ---

// builtin_interfaces/msg/Time. ROS 2 stamps are wall-clock (Unix) time unless a node uses sim time.
struct Time {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;  // [0, 1e9)
};
// Splits nanoseconds since the epoch (negative allowed) into sec and nanosec in [0, 1e9).
Time TimeFromNanoseconds(std::int64_t nanoseconds);
std::int64_t ToNanoseconds(const Time& time);
double ToSeconds(const Time& time);
// The time of a system_clock instant, as a ROS 2 node stamps its messages.
Time TimeFromSystemClock(std::chrono::system_clock::time_point instant);

// std_msgs/msg/Header.
struct Header {
  Time stamp;
  std::string frame_id;
};

// std_msgs/msg/MultiArrayDimension and MultiArrayLayout.
struct MultiArrayDimension {
  std::string label;
  std::uint32_t size = 0;
  std::uint32_t stride = 0;
};
struct MultiArrayLayout {
  std::vector<MultiArrayDimension> dim;
  std::uint32_t data_offset = 0;
};

// std_msgs/msg/Float64MultiArray: what a ros2_control forward command controller takes on
// <controller>/commands, one value per joint in the controller's joint order (layout left empty).
struct Float64MultiArray {
  MultiArrayLayout layout;
  std::vector<double> data;
};

// --- sensor_msgs ---

// sensor_msgs/msg/JointState: per name its position (rad), velocity (rad/s) and effort (N m).
struct JointState {
  Header header;
  std::vector<std::string> name;
  std::vector<double> position;
  std::vector<double> velocity;
  std::vector<double> effort;
};

// sensor_msgs/msg/BatteryState: what a battery driver reports; NaN where it does not measure.
struct BatteryState {
  Header header;
  float voltage = 0.0f;      // V
  float temperature = 0.0f;  // degrees Celsius
  float current = 0.0f;      // A, negative when discharging
  float charge = 0.0f;       // Ah
  float capacity = 0.0f;     // Ah
  float design_capacity = 0.0f;
  float percentage = 0.0f;   // 0-1
  std::uint8_t power_supply_status = 0;  // POWER_SUPPLY_STATUS_* (2 = discharging)
  std::uint8_t power_supply_health = 0;
  std::uint8_t power_supply_technology = 0;
  bool present = true;
  std::vector<float> cell_voltage;
  std::vector<float> cell_temperature;
  std::string location;
  std::string serial_number;
};

// --- geometry_msgs ---

struct Point {  // geometry_msgs/msg/Point, metres
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};
struct Quaternion {  // geometry_msgs/msg/Quaternion, identity by default as in ROS 2
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  double w = 1.0;
};
struct Pose {  // geometry_msgs/msg/Pose
  Point position;
  Quaternion orientation;
};
// geometry_msgs/msg/PoseStamped: what vrpn_mocap publishes per tracked rigid body.
struct PoseStamped {
  Header header;
  Pose pose;
};
struct Vector3 {  // geometry_msgs/msg/Vector3
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};
struct Transform {  // geometry_msgs/msg/Transform: the child frame's origin and axes in the parent's
  Vector3 translation;
  Quaternion rotation;
};
// geometry_msgs/msg/TransformStamped: header.frame_id is the parent frame. What vicon_bridge publishes
// per segment, and the element of tf2_msgs/TFMessage.
struct TransformStamped {
  Header header;
  std::string child_frame_id;
  Transform transform;
};
struct Twist {  // geometry_msgs/msg/Twist
  Vector3 linear;
  Vector3 angular;
};
using Covariance6 = std::array<double, 36>;  // row-major over x, y, z and the rotations about x, y, z
struct PoseWithCovariance {  // geometry_msgs/msg/PoseWithCovariance
  Pose pose;
  Covariance6 covariance{};
};
struct TwistWithCovariance {  // geometry_msgs/msg/TwistWithCovariance
  Twist twist;
  Covariance6 covariance{};
};

// --- nav_msgs, tf2_msgs, mocap4r2_msgs ---

// nav_msgs/msg/Odometry: the pose of child_frame_id in header.frame_id; the twist in child_frame_id.
struct Odometry {
  Header header;
  std::string child_frame_id;
  PoseWithCovariance pose;
  TwistWithCovariance twist;
};
// sensor_msgs/msg/Imu: the IMU frame's orientation in a z-up world frame, its angular velocity (rad/s) and
// linear acceleration (m/s^2, specific force: +g on z at rest and level) in its own frame; covariances
// row-major, element 0 = -1 where the driver does not provide the quantity.
struct Imu {
  Header header;
  Quaternion orientation;
  std::array<double, 9> orientation_covariance{};
  Vector3 angular_velocity;
  std::array<double, 9> angular_velocity_covariance{};
  Vector3 linear_acceleration;
  std::array<double, 9> linear_acceleration_covariance{};
};
// tf2_msgs/msg/TFMessage, on /tf (DDS "rt/tf").
struct TFMessage {
  std::vector<TransformStamped> transforms;
};
// mocap4r2_msgs/msg/Marker, RigidBody and RigidBodies: what the MOCAP4ROS2 drivers publish per frame.
struct Marker {
  std::int8_t id_type = 0;  // 0 use the name, 1 use the index, 2 both
  std::int32_t marker_index = 0;
  std::string marker_name;
  Point translation;
};
struct RigidBody {
  std::string rigid_body_name;
  std::vector<Marker> markers;
  Pose pose;
};
struct RigidBodies {
  Header header;
  std::uint32_t frame_number = 0;
  std::vector<RigidBody> rigidbodies;
};

// --- QoS ---

// The ROS 2 QoS profiles gaitopt uses. Default is rmw_qos_profile_default (reliable, volatile, keep-last
// 10), SensorData is rmw_qos_profile_sensor_data (best effort, volatile, keep-last 5). DDS matches a
// reliable writer with readers of either kind but a best-effort writer only with best-effort readers.
struct Ros2QosProfile {
  bool reliable = true;
  int depth = 10;  // keep-last depth, [1, 10000]
  static Ros2QosProfile Default() { return {true, 10}; }
  static Ros2QosProfile SensorData() { return {false, 5}; }
};

// --- one sample as bytes (idl/cdr.h says how) ---

// The ROS 2 message in one serialised sample, decoded as a Cyclone reader decodes it, or InvalidArgument.
template <typename Msg>
Result<Msg> DecodeSample(std::string_view bytes);
// The message as plain little-endian CDR with its header, as rmw_cyclonedds sends it.
template <typename Msg>
std::string EncodeSample(const Msg& msg);

// --- typed writers and readers ---

// The DDS type name each message registers with (ROS 2's), e.g. "sensor_msgs::msg::dds_::JointState_".
template <typename Msg>
const char* DdsTypeName();

template <typename Msg>
class Ros2Writer {
 public:
  // Creates the topic "rt/<ros_topic>" and a writer on it. Writers send plain CDR (XCDR1), which is
  // what rmw_cyclonedds speaks. Throws DdsError for an invalid name or when DDS refuses an entity.
  Ros2Writer(const Participant& participant, const std::string& ros_topic,
             const Ros2QosProfile& profile = Ros2QosProfile::Default());
  // Fails with the DDS reason; the sample is then not sent.
  Status Write(const Msg& msg);
  int MatchedReaders() const { return writer_.MatchedReaders(); }
  bool WaitForReaders(int count, std::chrono::milliseconds timeout) const {
    return writer_.WaitForReaders(count, timeout);
  }
  const std::string& dds_topic() const { return writer_.topic_name(); }
  dds_entity_t get() const { return writer_.get(); }

 private:
  UntypedWriter writer_;
};

// A sample as taken, with the DDS source timestamp its writer gave it (ns since the Unix epoch, the
// writer's clock).
template <typename Msg>
struct Timed {
  Msg msg;
  std::int64_t source_timestamp_ns = 0;
};

template <typename Msg>
class Ros2Reader {
 public:
  // Creates the topic "rt/<ros_topic>" and a reader on it (accepting XCDR1 and XCDR2). Throws DdsError
  // for an invalid name or when DDS refuses an entity.
  Ros2Reader(const Participant& participant, const std::string& ros_topic,
             const Ros2QosProfile& profile = Ros2QosProfile::Default());
  // Takes every sample now available (up to `max`), oldest first; samples without data (a writer
  // leaving) are dropped.
  Result<std::vector<Msg>> Take(int max = 64);
  // As Take, with each sample's source timestamp.
  Result<std::vector<Timed<Msg>>> TakeTimed(int max = 64);
  // The condition a WaitSet waits on.
  dds_entity_t condition() const { return reader_.condition(); }
  int MatchedWriters() const { return reader_.MatchedWriters(); }
  const std::string& dds_topic() const { return dds_topic_; }
  dds_entity_t get() const { return reader_.get(); }

 private:
  std::string dds_topic_;
  UntypedReader reader_;
};

}  // namespace gaitopt::wire::ros2
