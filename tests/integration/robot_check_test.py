"""gaitopt-robot --check against the real-time emulator over the ROS 2 topics: it passes on the example
config, and fails, naming the check, for a motion-capture topic nobody publishes, stale motion-capture
stamps, a joint name the joint states lack, and a DDS config asking for a socket receive buffer above
net.core.rmem_max. A robot agent whose check fails exits before it asks the server for a trial."""

import json
import os
import re
import signal
import subprocess

from emulator_record import robot_study, write_robot_config
from harness import run

ROBOT = "robot-agent/gaitopt-robot"


def check(cluster, config, env=None):
    result = subprocess.run([cluster.binary(ROBOT), "--check", "--config", config], env=env or cluster.env,
                            capture_output=True, text=True, timeout=60, cwd=cluster.dir)
    print(f"--- --check {os.path.basename(config)}: exit {result.returncode}\n{result.stdout}{result.stderr}")
    return result


def failed_checks(result):
    return set(re.findall(r"^check (\S+) FAILED", result.stdout + result.stderr, re.M))


def start_emulator(cluster, label, *extra):
    return cluster._spawn(label, [cluster.binary("sim-agent/gaitopt-sim"), "emulate", *extra])


def main(cluster):
    emulator = start_emulator(cluster, "emulator")
    good = write_robot_config(cluster)
    result = check(cluster, good)
    assert result.returncode == 0 and "the drivers are ready" in result.stdout, "the example config failed its check"
    for name in ["dds.socket_buffer", "motors.commands", "motors.joint_states", "motors.joint_names",
                 "motors.joint_state_rate", "motors.joint_state_stamps", "mocap.topic", "mocap.body", "mocap.rate",
                 "mocap.stamps"]:
        assert re.search(rf"^check {re.escape(name)} ok: ", result.stdout, re.M), f"no passing {name} in the report"

    # A topic nobody publishes.
    ghost = write_robot_config(cluster, "robot-ghost.json",
                               {"backend": "ros2-pose", "topic": "vrpn_mocap/ghost/pose", "rate_hz": 100})
    result = check(cluster, ghost)
    assert result.returncode == 1, "--check passed without the motion-capture topic"
    assert failed_checks(result) >= {"mocap.topic"}, "the missing topic is not named"
    assert "rt/vrpn_mocap/ghost/pose: no publisher matched" in result.stdout

    # A joint the driver does not publish.
    with open(good) as f:
        config = json.load(f)
    config["motors"]["joints"][2]["name"] = "rear_left_knee"
    wrong_joint = os.path.join(cluster.dir, "robot-wrong-joint.json")
    with open(wrong_joint, "w") as f:
        json.dump(config, f)
    result = check(cluster, wrong_joint)
    assert result.returncode == 1, "--check passed with a wrong joint name"
    assert "motors.joint_names" in failed_checks(result), "the wrong joint name is not named"
    assert '"rear_left_knee"' in result.stdout and '"rear_left_hip"' in result.stdout, \
        "the report does not say which joint is missing and which the driver publishes"

    # The robot agent refuses to run a trial after a failed check.
    cluster.start_server()
    cluster.create_study(robot_study("checked", 2, 4.0))
    robot = cluster._spawn("robot-refused", [cluster.binary(ROBOT), "--study", "checked", "--config", wrong_joint,
                                             "--auto", "--agent-id", "robot-refused", "--outbox",
                                             cluster.outbox_path("robot-refused")])
    assert robot.wait(timeout=60) == 1, "the robot agent ran on a failed health check"
    assert "health check failed (motors.joint_names" in cluster.log("robot-refused")
    assert cluster.query("SELECT COUNT(*) FROM trials")[0][0] == 0, "a trial was issued to a robot that failed its check"
    assert cluster.query("SELECT COUNT(*) FROM agents WHERE id = 'robot-refused'")[0][0] == 0, \
        "the robot joined the study before its check"

    # Stale motion-capture stamps (the bridge's clock half a second behind).
    cluster.kill(emulator, signal.SIGTERM)
    emulator = start_emulator(cluster, "emulator-stale", "--pose-stamp-offset-s", "-0.5")
    result = check(cluster, good)
    assert result.returncode == 1, "--check passed with stale stamps"
    assert failed_checks(result) == {"mocap.stamps"}, f"stale stamps failed {failed_checks(result)}"
    assert "stale: stamps 0.5" in result.stdout, "the report does not say how stale the stamps are"
    cluster.kill(emulator, signal.SIGTERM)
    emulator = start_emulator(cluster, "emulator-again")

    # A DDS config asking for more receive buffer than the kernel allows.
    with open("/proc/sys/net/core/rmem_max") as f:
        rmem_max = int(f.read())
    with open(os.path.join(cluster.srcdir, "deploy", "dds", "loopback.xml")) as f:
        xml = f.read()
    big = re.sub(r'<SocketReceiveBufferSize min="[^"]*"/>', f'<SocketReceiveBufferSize min="{2 * rmem_max}B"/>', xml)
    assert big != xml
    big_path = os.path.join(cluster.dir, "big-buffer.xml")
    with open(big_path, "w") as f:
        f.write(big)
    result = check(cluster, good, env=cluster.env_with_config(big_path))
    assert result.returncode != 0, "--check passed with a socket buffer above net.core.rmem_max"
    # Only the buffer fails: Cyclone started here anyway (as root), or refused and the check was printed first.
    assert failed_checks(result) == {"dds.socket_buffer"}, f"a large buffer failed {failed_checks(result)}"
    assert f"net.core.rmem_max = {rmem_max} B" in result.stdout + result.stderr
    cluster.kill(emulator, signal.SIGTERM)


if __name__ == "__main__":
    run(main)
