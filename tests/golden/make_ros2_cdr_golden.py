#!/usr/bin/python3
"""Writes tests/golden/ros2_cdr_golden.json: ROS 2 messages serialised as rmw_cyclonedds puts them on the
wire (XCDR1 plain CDR, little endian, with its 4-byte encapsulation header), written here field by field
from the messages' .msg definitions, independently of idlc's generated serialisers. tests/idl/cdr_test.cc
checks that gaitopt's EncodeSample gives these bytes and DecodeSample reads them back.

    /usr/bin/python3 tests/golden/make_ros2_cdr_golden.py           # writes the file
    /usr/bin/python3 tests/golden/make_ros2_cdr_golden.py --check   # fails when the committed file differs

Rules (OMG DDS-XTypes 1.3, 7.4.1, XCDR1): every primitive is aligned to its size (8 at most) counted from
the end of the encapsulation header; a string is a uint32 length including its NUL, its bytes and the NUL;
a sequence is a uint32 count then its elements; a fixed array is its elements only; structs have no
padding of their own."""

import json
import pathlib
import struct
import sys

OUTPUT = pathlib.Path(__file__).with_name("ros2_cdr_golden.json")


class Cdr:
    def __init__(self):
        self.body = bytearray()

    def align(self, n):
        while len(self.body) % n:
            self.body.append(0)

    def put(self, fmt, value):
        size = struct.calcsize(fmt)
        self.align(size)
        self.body += struct.pack("<" + fmt, value)

    def int8(self, v): self.put("b", v)
    def uint8(self, v): self.put("B", v)
    def boolean(self, v): self.put("?", v)
    def float32(self, v): self.put("f", v)
    def int32(self, v): self.put("i", v)
    def uint32(self, v): self.put("I", v)
    def double(self, v): self.put("d", v)

    def string(self, text):
        data = text.encode() + b"\0"
        self.uint32(len(data))
        self.body += data

    def sample(self):
        return (b"\x00\x01\x00\x00" + bytes(self.body)).hex()


def header(c, sec, nanosec, frame_id):  # std_msgs/Header: builtin_interfaces/Time stamp, string frame_id
    c.int32(sec)
    c.uint32(nanosec)
    c.string(frame_id)


def vector3(c, v):  # geometry_msgs/Vector3 and Point: float64 x, y, z
    for x in v:
        c.double(x)


def quaternion(c, q):  # geometry_msgs/Quaternion: float64 x, y, z, w
    for x in q:
        c.double(x)


def pose(c, position, orientation):  # geometry_msgs/Pose: Point position, Quaternion orientation
    vector3(c, position)
    quaternion(c, orientation)


def transform_stamped(c, t):  # Header header, string child_frame_id, Transform transform
    header(c, *t["header"])
    c.string(t["child_frame_id"])
    vector3(c, t["translation"])
    quaternion(c, t["rotation"])


TRANSFORM = {"header": (1797480000, 250000000, "vicon/world"), "child_frame_id": "qrhex",
             "translation": (1.25, -0.5, 0.1444), "rotation": (0.0, -0.0998334166, 0.0, 0.9950041653)}
OTHER = {"header": (1797480000, 250000000, "map"), "child_frame_id": "odom",
         "translation": (0.0, 0.0, 0.0), "rotation": (0.0, 0.0, 0.0, 1.0)}


def transform_stamped_sample():
    c = Cdr()
    transform_stamped(c, TRANSFORM)
    return c.sample()


def tf_message_sample():  # tf2_msgs/TFMessage: geometry_msgs/TransformStamped[] transforms
    c = Cdr()
    c.uint32(2)
    transform_stamped(c, OTHER)
    transform_stamped(c, TRANSFORM)
    return c.sample()


def odometry_sample():
    # nav_msgs/Odometry: Header header, string child_frame_id, PoseWithCovariance pose (Pose pose,
    # float64[36] covariance), TwistWithCovariance twist (Twist twist (Vector3 linear, angular), float64[36]).
    c = Cdr()
    header(c, 1797480001, 5, "odom")
    c.string("base_link")
    pose(c, (2.0, 0.25, 0.15), (0.0, 0.0, 0.38268343236, 0.92387953251))
    for k in range(36):
        c.double(0.01 * k)
    vector3(c, (0.8, 0.0, -0.01))
    vector3(c, (0.0, 0.1, 0.0))
    for k in range(36):
        c.double(-0.5 * k)
    return c.sample()


def rigid_bodies_sample():
    # mocap4r2_msgs/RigidBodies: Header header, uint32 frame_number, RigidBody[] rigidbodies;
    # RigidBody: string rigid_body_name, Marker[] markers, geometry_msgs/Pose pose;
    # Marker: int8 id_type, int32 marker_index, string marker_name, geometry_msgs/Point translation.
    c = Cdr()
    header(c, 1797480002, 999999999, "world")
    c.uint32(41)
    c.uint32(2)
    c.string("table")
    c.uint32(0)
    pose(c, (3.0, 3.0, 0.7), (0.0, 0.0, 0.0, 1.0))
    c.string("qrhex")
    c.uint32(2)
    for id_type, index, name, at in ((0, 0, "nose", (1.5, 0.0, 0.2)), (1, 7, "", (1.0, 0.1, 0.2))):
        c.int8(id_type)
        c.int32(index)
        c.string(name)
        vector3(c, at)
    pose(c, (1.25, 0.0, 0.1444), (0.0, -0.0998334166, 0.0, 0.9950041653))
    return c.sample()


def battery_state_sample():
    # sensor_msgs/BatteryState: Header header, float32 voltage, temperature, current, charge, capacity,
    # design_capacity, percentage, uint8 power_supply_status, power_supply_health, power_supply_technology,
    # bool present, float32[] cell_voltage, float32[] cell_temperature, string location, serial_number.
    c = Cdr()
    header(c, 1797480003, 125000000, "battery")
    for value in (16.25, float("nan"), -3.5, 4.75, 5.0, 5.2, 0.875):
        c.float32(value)
    c.uint8(2)  # POWER_SUPPLY_STATUS_DISCHARGING
    c.uint8(1)  # POWER_SUPPLY_HEALTH_GOOD
    c.uint8(3)  # POWER_SUPPLY_TECHNOLOGY_LIPO
    c.boolean(True)
    c.uint32(4)
    for value in (4.0625, 4.0625, 4.0625, 4.0625):
        c.float32(value)
    c.uint32(0)
    c.string("body")
    c.string("QRHEX-4S-0042")
    return c.sample()


def imu_sample():
    # sensor_msgs/Imu: Header header, geometry_msgs/Quaternion orientation (x, y, z, w), float64[9]
    # orientation_covariance, geometry_msgs/Vector3 angular_velocity, float64[9] angular_velocity_covariance,
    # geometry_msgs/Vector3 linear_acceleration, float64[9] linear_acceleration_covariance.
    c = Cdr()
    header(c, 1797480004, 2500000, "imu_link")
    quaternion(c, (0.0087265, -0.0261769, 0.0, 0.9996192))
    for k in range(9):
        c.double(1e-4 if k % 4 == 0 else 0.0)
    vector3(c, (0.01, -0.25, 0.002))
    c.double(-1.0)  # no angular velocity covariance: element 0 is -1
    for k in range(8):
        c.double(0.0)
    vector3(c, (0.51, -0.03, 9.91))
    for k in range(9):
        c.double(2.5e-3 * (k + 1))
    return c.sample()


def main():
    golden = {
        "source": "tests/golden/make_ros2_cdr_golden.py",
        "transform_stamped": transform_stamped_sample(),
        "tf_message": tf_message_sample(),
        "odometry": odometry_sample(),
        "rigid_bodies": rigid_bodies_sample(),
        "battery_state": battery_state_sample(),
        "imu": imu_sample(),
    }
    text = json.dumps(golden, indent=1) + "\n"
    if "--check" in sys.argv[1:]:
        if not OUTPUT.exists() or OUTPUT.read_text() != text:
            sys.exit(f"{OUTPUT} differs from what {pathlib.Path(__file__).name} makes; rerun it and commit")
        print(f"{OUTPUT.name} matches its generator")
        return
    OUTPUT.write_text(text)


if __name__ == "__main__":
    main()
