"""DDS Security end to end (deploy/pki): a lab made by make-lab-pki runs a study with a secured server,
sim agent and operator; then each outsider is kept out and each role held to its permissions, and after
every attempt nothing stored has changed and the server still serves:
- a participant with no certificate (the plain loopback config) finds no server;
- one whose identity comes from a rogue lab's CA finds no server;
- one with an expired identity cannot even join;
- a sim agent's identity cannot create a study (no permission on gaitopt/admin_request);
- a viewer can list studies but cannot create one;
- an agent identity cannot read another agent's assignments (they travel in that agent's partition).
The same attempts without security succeed (the unsecured server at the end), so each refusal is the
security's doing."""

import os
import subprocess

from harness import run, study_file


def pki(cluster, *args):
    subprocess.run([os.path.join(cluster.srcdir, "deploy", "pki", args[0]), *args[1:]], check=True,
                   capture_output=True, text=True, timeout=120)


def main(cluster):
    lab, rogue = os.path.join(cluster.dir, "lab"), os.path.join(cluster.dir, "rogue")
    pki(cluster, "make-lab-pki", lab)
    pki(cluster, "make-lab-pki", rogue)
    pki(cluster, "add-participant", lab, "operator", "expired", "--not-before", "20200101000000Z",
        "--not-after", "20210101000000Z")
    env = {name: cluster.env_with_config(os.path.join(lab, f"{name}.xml"))
           for name in ("server", "sim", "robot", "operator", "viewer", "expired")}
    env["rogue"] = cluster.env_with_config(os.path.join(rogue, "operator.xml"))

    cluster.start_server(env=env["server"])
    cluster.create_study(study_file("secure", budget=4, duration_s=2.0), env=env["operator"])
    agent = cluster.start_sim("secure", "sim-1", env=env["sim"])
    cluster.wait_for(lambda: cluster.cli_json("study", "show", "secure", env=env["operator"])["study"]["progress"]
                     ["completed"] == 4, 60, "the secured study to complete")
    assert agent.wait(timeout=30) == 0, "the secured agent did not finish cleanly"
    stored = cluster.query("SELECT id, name, config_json FROM studies")
    trials = cluster.query("SELECT COUNT(*) FROM trials")

    intruder = cluster.write_study(study_file("intruder", budget=100000))

    def refused(who, expect, *args):
        result = cluster.cli("--timeout", "4", *args, check=False, env=env[who] if who else cluster.env)
        assert result.returncode != 0, f"{who or 'no certificate'}: '{' '.join(args)}' succeeded: {result.stdout}"
        assert expect in result.stderr, f"{who or 'no certificate'}: '{expect}' not in: {result.stderr}"
        assert cluster.server.poll() is None, f"the server died after {who or 'no certificate'} tried {args}"
        assert cluster.query("SELECT id, name, config_json FROM studies") == stored, f"{who} changed the studies"
        assert cluster.query("SELECT COUNT(*) FROM trials") == trials, f"{who} changed the trials"

    refused(None, "no gaitopt-server answered", "study", "create", intruder)
    refused(None, "no gaitopt-server answered", "study", "list")
    refused("rogue", "no gaitopt-server answered", "study", "create", intruder)
    refused("rogue", "no gaitopt-server answered", "trials", "secure")
    refused("expired", "", "study", "list")
    refused("sim", "Not Allowed By Security", "study", "create", intruder)  # not even the reply topic
    refused("viewer", "cannot publish on gaitopt/admin_request", "study", "create", intruder)
    # A forged calibration sent straight on the admin topic, by identities that may not.
    body = os.path.join(cluster.dir, "calibration.json")
    with open(body, "w") as f:
        f.write('{"name": "secure", "gamma": {"leg_stiffness_n_per_m": 1, "joint_damping_nms_per_rad": 1, '
                '"max_joint_torque_nm": 1, "leg_mass_kg": 1}, "sse": 0, "rms": 0, "samples": 1}')
    for who in ("rogue", "viewer", "sim"):
        forged = subprocess.run([cluster.binary("tests/integration/forge_agent"), "--control", "study.calibration.add",
                                 "--body-file", body, "--timeout", "4"], env=env[who], capture_output=True, text=True,
                                timeout=60)
        assert forged.returncode != 0, f"{who}: a forged calibration was answered: {forged.stdout}"
        assert cluster.query("SELECT COUNT(*) FROM calibrations") == [(0,)], f"{who} stored a calibration"
    # The robot identity posing as the sim identity's agent sim-1: it may not read sim-1's partition.
    posing = subprocess.run([cluster.binary("tests/integration/forge_agent"), "--study", "secure", "--agent-id",
                             "sim-1", "--timeout", "4"], env=env["robot"], capture_output=True, text=True, timeout=60)
    assert posing.returncode != 0 and "Not Allowed By Security" in posing.stderr, \
        f"the robot identity read sim-1's assignments ({posing.returncode}): {posing.stderr[-500:]}"
    names = [s["name"] for s in cluster.cli_json("study", "list", env=env["viewer"])["studies"]]
    assert names == ["secure"], f"the viewer sees {names}"

    # Without security, the same outsider commands work: the refusals above were the security's doing.
    cluster.kill(cluster.server)
    cluster.start_server()
    created = cluster.cli("study", "create", intruder, check=False)
    assert created.returncode == 0, f"an unsecured create failed: {created.stderr}"


if __name__ == "__main__":
    run(main)
