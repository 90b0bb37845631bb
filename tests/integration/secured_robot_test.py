"""A robot agent secured on gaitopt's domain with its ROS 2 drivers unsecured on a domain of their own
(the robot config's ros_domain_id and ros_dds_config): the server, the robot agent and the operator run
the lab identities of deploy/pki/make-lab-pki, `gaitopt-sim emulate` plays the drivers and motion
capture with the plain loopback config, and the study completes through the ROS 2 topics. The agent is
shown as authenticated with the robot identity, and the drivers' domain stays open to plain nodes."""

import json
import os
import signal
import subprocess

from harness import run
from emulator_record import robot_study

BUDGET = 2
ROS_DOMAIN = 126  # this test's own, beside its gaitopt domain


def main(cluster):
    lab = os.path.join(cluster.dir, "lab")
    subprocess.run([os.path.join(cluster.srcdir, "deploy", "pki", "make-lab-pki"), lab], check=True,
                   capture_output=True, timeout=120)
    env = {name: cluster.env_with_config(os.path.join(lab, f"{name}.xml")) for name in ("server", "robot", "operator")}
    cluster.start_server(env=env["server"])
    study = robot_study()
    study["name"], study["budget"] = "secured-robot", BUDGET
    cluster.create_study(study, env=env["operator"])

    plain = os.path.join(cluster.srcdir, "deploy", "dds", "loopback.xml")
    emulator = cluster._spawn("emulator", [cluster.binary("sim-agent/gaitopt-sim"), "emulate", "--domain",
                                           str(ROS_DOMAIN), "--seed", "7"])
    with open(os.path.join(cluster.srcdir, "deploy", "robots", "qrhex.json")) as f:
        robot_config = json.load(f)
    robot_config["safety"].update({"joint_timeout_s": 0.5, "mocap_timeout_s": 0.5, "max_pitch_rad": 1.2})
    robot_config.update({"ros_domain_id": ROS_DOMAIN, "ros_dds_config": f"file://{plain}"})
    config = os.path.join(cluster.dir, "robot.json")
    with open(config, "w") as f:
        json.dump(robot_config, f)
    robot = cluster._spawn("robot", [cluster.binary("robot-agent/gaitopt-robot"), "--study", "secured-robot",
                                     "--config", config, "--auto", "--agent-id", "robot-1", "--outbox",
                                     cluster.outbox_path("robot-1")], env=env["robot"])
    cluster.wait_for(lambda: cluster.cli_json("study", "show", "secured-robot", env=env["operator"])["study"]
                     ["progress"]["completed"] == BUDGET, 150, f"{BUDGET} completed trials")
    assert robot.wait(timeout=30) == 0, "gaitopt-robot did not exit cleanly when the study completed"
    cluster.kill(emulator, signal.SIGTERM)
    assert emulator.returncode == 0, "the emulator did not stop cleanly"

    [agent] = cluster.cli_json("agents", "--all", env=env["operator"])["agents"]
    assert agent["id"] == "robot-1" and agent["authenticated"], agent
    assert agent["identity"] == "CN=robot,OU=robot,O=gaitopt-lab", agent
    rows = cluster.query("SELECT COUNT(*) FROM traces tr JOIN trials t ON t.id = tr.trial_id WHERE t.state = 'completed'")
    assert rows == [(BUDGET,)], f"{rows} traces for {BUDGET} completed trials"


if __name__ == "__main__":
    run(main)
