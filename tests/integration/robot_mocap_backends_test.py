"""Each motion-capture back end end to end, over the ROS 2 topics its bridge publishes: for
geometry_msgs/TransformStamped (vicon_bridge), tf2_msgs/TFMessage on /tf (one frame pair among others),
nav_msgs/Odometry and mocap4r2_msgs/RigidBodies (one body among others), `gaitopt-sim emulate
--mocap-message` publishes the body pose that way, gaitopt-robot reads it with the matching back end and
completes a study's trials, and the height and track the server stores match the emulator's noise-free
record within the motion-capture noise. A robot configured with a frame pair the topic does not carry
fails its health check and is issued no trial."""

import os
import signal

from emulator_record import check_traces, robot_study, write_robot_config
from harness import run

NOISE_M = 0.002
BUDGET = 1
DURATION_S = 4.0

# (emulator --mocap-message, its topic, the robot's mocap section)
CASES = [
    ("transform", "vicon/qrhex/qrhex",
     {"backend": "ros2-transform", "topic": "vicon/qrhex/qrhex", "child_frame_id": "qrhex"}),
    ("tf", "tf",
     {"backend": "ros2-tf", "topic": "tf", "frame_id": "world", "child_frame_id": "/qrhex"}),
    ("odometry", "odom",
     {"backend": "ros2-odometry", "topic": "odom"}),
    ("rigid-bodies", "rigid_bodies",
     {"backend": "ros2-rigid-bodies", "topic": "rigid_bodies", "rigid_body": "qrhex"}),
]


def run_case(cluster, message, topic, mocap):
    study = f"mocap-{message}"
    cluster.create_study(robot_study(study, BUDGET, DURATION_S))
    record_path = os.path.join(cluster.dir, f"emulator-{message}.csv")
    emulator = cluster._spawn(f"emulator-{message}", [
        cluster.binary("sim-agent/gaitopt-sim"), "emulate", "--record", record_path, "--pose-noise-m", str(NOISE_M),
        "--seed", "7", "--mocap-message", message, "--pose-topic", topic])
    config = write_robot_config(cluster, f"robot-{message}.json", mocap)
    robot_label = f"robot-{message}"
    robot = cluster._spawn(robot_label, [cluster.binary("robot-agent/gaitopt-robot"), "--study", study, "--config",
                                         config, "--auto", "--agent-id", robot_label, "--outbox",
                                         cluster.outbox_path(robot_label)])
    cluster.wait_for(lambda: cluster.study_progress(study)["completed"] == BUDGET, 100,
                     f"{study}: {BUDGET} completed trial(s) (robot log: {cluster.dir}/{robot_label}.log)")
    assert robot.wait(timeout=30) == 0, f"{study}: gaitopt-robot did not exit cleanly when the study completed"
    cluster.kill(emulator, signal.SIGTERM)
    assert emulator.returncode == 0, f"{study}: the emulator did not stop cleanly"
    check_traces(cluster, study, record_path, robot_label, BUDGET, DURATION_S, NOISE_M)
    log = cluster.log(robot_label)
    assert mocap["backend"] in log, f"{study}: the robot's log does not name its back end {mocap['backend']}"


def run_wrong_frame(cluster):
    """A /tf pair the topic does not carry: the robot's health check fails on it and no trial is issued."""
    study = "mocap-wrong-frame"
    cluster.create_study(robot_study(study, BUDGET, DURATION_S))
    emulator = cluster._spawn("emulator-wrong", [cluster.binary("sim-agent/gaitopt-sim"), "emulate",
                                                 "--mocap-message", "tf", "--pose-topic", "tf"])
    config = write_robot_config(cluster, "robot-wrong.json",
                                {"backend": "ros2-tf", "topic": "tf", "frame_id": "world", "child_frame_id": "other"})
    robot = cluster._spawn("robot-wrong", [cluster.binary("robot-agent/gaitopt-robot"), "--study", study, "--config",
                                           config, "--auto", "--agent-id", "robot-wrong", "--outbox",
                                           cluster.outbox_path("robot-wrong")])
    code = robot.wait(timeout=60)
    cluster.kill(emulator, signal.SIGTERM)
    log = cluster.log("robot-wrong")
    assert code == 1, f"a robot without its motion-capture frames exited {code}"
    assert "check mocap.body FAILED" in log and "world -> other" in log, \
        f"the robot's check does not name the frame pair it lacks:\n{log[-2000:]}"
    issued = cluster.query("SELECT COUNT(*) FROM trials t JOIN studies s ON s.id = t.study_id WHERE s.name = ?", (study,))
    assert issued[0][0] == 0, "a trial was issued to a robot without motion capture"


def main(cluster):
    cluster.start_server()
    for message, topic, mocap in CASES:
        run_case(cluster, message, topic, mocap)
    run_wrong_frame(cluster)


if __name__ == "__main__":
    run(main)
