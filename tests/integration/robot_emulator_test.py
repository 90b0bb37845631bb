"""End to end through the ROS 2 topics: gaitopt-robot --auto, configured by the example
deploy/robots/qrhex.json, drives `gaitopt-sim emulate` (the QRHex model in real time behind
ros2_control's Float64MultiArray commands, JointState feedback and a motion-capture PoseStamped) on
loopback DDS and completes the trials of a study on the server. The height trace the server stores for
each trial matches the emulator's own noise-free record of the body height within the motion-capture
noise, the planar track matches its forward motion, and the control loop's jitter is stored."""

import os
import signal

from emulator_record import check_traces, robot_study, write_robot_config
from harness import run

NOISE_M = 0.002  # sd of the emulator's motion-capture noise
BUDGET = 3
DURATION_S = 4.0


def main(cluster):
    cluster.start_server()
    cluster.create_study(robot_study("robot-e2e", BUDGET, DURATION_S))
    record_path = os.path.join(cluster.dir, "emulator-record.csv")
    emulator = cluster._spawn("emulator", [cluster.binary("sim-agent/gaitopt-sim"), "emulate", "--record", record_path,
                                           "--pose-noise-m", str(NOISE_M), "--seed", "7"])
    config = write_robot_config(cluster)
    robot = cluster._spawn("robot", [cluster.binary("robot-agent/gaitopt-robot"), "--study", "robot-e2e", "--config",
                                     config, "--auto", "--agent-id", "robot-1", "--outbox",
                                     cluster.outbox_path("robot-1")])
    cluster.wait_for(lambda: cluster.study_progress("robot-e2e")["completed"] == BUDGET, 150,
                     f"{BUDGET} completed trials")
    assert robot.wait(timeout=30) == 0, "gaitopt-robot did not exit cleanly when the study completed"
    cluster.kill(emulator, signal.SIGTERM)
    assert emulator.returncode == 0, "the emulator did not stop cleanly"
    check_traces(cluster, "robot-e2e", record_path, "robot", BUDGET, DURATION_S, NOISE_M)


if __name__ == "__main__":
    run(main)
