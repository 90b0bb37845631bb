"""DDS Security end to end (deploy/pki): a lab made by make-lab-pki runs a study with a secured server,
sim agent and operator, and `gaitopt agents` shows the identity the agent was authenticated as. Then
every attack below is tried twice: against the secured server, where each must fail, change nothing
stored and leave the server serving; and against the same server unsecured, where each must succeed,
so that each refusal is known to be the security's doing and not an accident of the attempt:
- a participant with no certificate creates a study, lists studies;
- one whose identity comes from a rogue lab's CA creates a study, reads a study's trials;
- one with an expired identity lists studies;
- an identity revoked in the lab's CRL (deploy/pki/revoke) lists studies;
- a sim agent's identity creates a study (it has no permission on gaitopt/admin_request);
- a viewer creates a study (it may only query);
- a rogue, a viewer and a sim identity each store a forged calibration, sent straight on the admin topic;
- the robot identity overhears agent sim-1's assignments, both through its own permissions (its own
  access control refuses) and with permissions it signed itself granting everything (the server's
  access control refuses: the check does not depend on the intruder's own library)."""

import json
import os
import subprocess
import time

from harness import run, study_file


def pki(cluster, *args):
    subprocess.run([os.path.join(cluster.srcdir, "deploy", "pki", args[0]), *args[1:]], check=True,
                   capture_output=True, text=True, timeout=120)


def self_granted(cluster, lab, rogue):
    """A config with the lab's robot identity but permissions of the server role, signed by the rogue
    lab's permissions CA (which this config trusts, and the lab's server does not)."""
    out = os.path.join(cluster.dir, "self-granted")
    os.makedirs(out, exist_ok=True)
    permissions = subprocess.run([os.path.join(cluster.srcdir, "deploy", "pki", "write-permissions"), "server",
                                  "robot", "CN=robot,OU=robot,O=gaitopt-lab", "2020-01-01T00:00:00",
                                  "2099-01-01T00:00:00"], check=True, capture_output=True, text=True).stdout
    with open(os.path.join(out, "permissions.xml"), "w") as f:
        f.write(permissions)
    ca, key = os.path.join(rogue, "ca", "permissions_ca.pem"), os.path.join(rogue, "ca", "permissions_ca.key.pem")
    for name, source in (("permissions", os.path.join(out, "permissions.xml")),
                         ("governance", os.path.join(lab, "governance.xml"))):
        subprocess.run(["openssl", "smime", "-sign", "-in", source, "-text", "-out", os.path.join(out, f"{name}.p7s"),
                        "-signer", ca, "-inkey", key], check=True, capture_output=True)
    with open(os.path.join(lab, "robot.xml")) as f:
        config = f.read()
    config = config.replace(f"file:{lab}/ca/permissions_ca.pem", f"file:{ca}")
    config = config.replace(f"file:{lab}/governance.p7s", f"file:{out}/governance.p7s")
    config = config.replace(f"file:{lab}/robot/permissions.p7s", f"file:{out}/permissions.p7s")
    path = os.path.join(out, "robot.xml")
    with open(path, "w") as f:
        f.write(config)
    return path


def overhear(cluster, env, who, agent_env, study):
    """The snooper listens in sim-1's partition while a sim-1 agent runs `study`; its exit and output."""
    snoop = subprocess.Popen([cluster.binary("tests/integration/forge_agent"), "--snoop", "sim-1", "--timeout", "10"],
                             env=env[who], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)  # its reader, if it may have one, has matched by then
    agent = cluster.start_sim(study, "sim-1", env=agent_env)
    out, err = snoop.communicate(timeout=60)
    assert agent.wait(timeout=60) == 0, f"agent sim-1 did not finish {study}"
    return snoop.returncode, out, err


def attacks(cluster, env, intruder, calibration, run_study):
    """Each attack as (name, succeeded, what it said). `env` gives each attacker's environment."""
    results = []

    def command(name, who, *args):
        result = cluster.cli("--timeout", "4", *args, check=False, env=env[who])
        results.append((name, result.returncode == 0, result.stderr + result.stdout))

    command("no certificate creates a study", None, "study", "create", intruder("nocert"))
    command("no certificate lists studies", None, "study", "list")
    command("rogue CA creates a study", "rogue", "study", "create", intruder("rogue"))
    command("rogue CA reads trials", "rogue", "trials", "secure")
    command("expired identity lists studies", "expired", "study", "list")
    command("revoked identity lists studies", "revoked", "study", "list")
    command("sim identity creates a study", "sim", "study", "create", intruder("sim"))
    command("viewer creates a study", "viewer", "study", "create", intruder("viewer"))
    for who in ("rogue", "viewer", "sim"):
        forged = subprocess.run([cluster.binary("tests/integration/forge_agent"), "--control", "study.calibration.add",
                                 "--body-file", calibration, "--timeout", "4"], env=env[who], capture_output=True,
                                text=True, timeout=60)
        answered = forged.returncode == 0 and json.loads(forged.stdout.splitlines()[-1])["ok"]
        results.append((f"{who} stores a forged calibration", answered, forged.stderr + forged.stdout))
    for who in ("robot", "self-granted"):
        code, out, err = overhear(cluster, env, who, env["sim"], run_study(who))
        results.append((f"{who} overhears sim-1's assignments", code == 0 and "lease_token" in out, err + out))
    return results


def main(cluster):
    lab, rogue = os.path.join(cluster.dir, "lab"), os.path.join(cluster.dir, "rogue")
    pki(cluster, "make-lab-pki", lab)
    pki(cluster, "make-lab-pki", rogue)
    pki(cluster, "add-participant", lab, "operator", "expired", "--not-before", "20200101000000Z",
        "--not-after", "20210101000000Z")
    pki(cluster, "add-participant", lab, "operator", "retired")
    env = {name: cluster.env_with_config(os.path.join(lab, f"{name}.xml"))
           for name in ("server", "sim", "robot", "operator", "viewer", "expired", "retired")}
    env["rogue"] = cluster.env_with_config(os.path.join(rogue, "operator.xml"))
    env["self-granted"] = cluster.env_with_config(self_granted(cluster, lab, rogue))
    env[None] = cluster.env

    cluster.start_server(env=env["server"])
    cluster.create_study(study_file("secure", budget=4, duration_s=2.0), env=env["operator"])
    agent = cluster.start_sim("secure", "sim-1", env=env["sim"])
    cluster.wait_for(lambda: cluster.cli_json("study", "show", "secure", env=env["operator"])["study"]["progress"]
                     ["completed"] == 4, 60, "the secured study to complete")
    assert agent.wait(timeout=30) == 0, "the secured agent did not finish cleanly"
    # The agent is shown with the identity it was authenticated as, and when that identity expires.
    [shown] = cluster.cli_json("agents", "--all", env=env["viewer"])["agents"]
    assert shown["authenticated"] and shown["identity"] == "CN=sim,OU=sim,O=gaitopt-lab", shown
    expires = int(subprocess.run(["date", "-u", "-d", subprocess.run(
        ["openssl", "x509", "-noout", "-enddate", "-in", os.path.join(lab, "sim", "cert.pem")], check=True,
        capture_output=True, text=True).stdout.split("=", 1)[1].strip(), "+%s"], check=True, capture_output=True,
        text=True).stdout)
    assert shown["identity_expires_unix_ms"] == expires * 1000, shown
    assert "CN=sim,OU=sim,O=gaitopt-lab" in cluster.cli("agents", "--all", env=env["operator"]).stdout

    # The retired operator works until it is revoked; the server reads the CRL when it starts.
    assert cluster.cli("--timeout", "4", "study", "list", env=env["retired"]).returncode == 0
    # The revoked identity keeps the CRL it had (its own Cyclone would refuse it the new one): the server
    # must keep it out on its own.
    with open(os.path.join(lab, "retired.xml")) as f:
        retired = f.read().replace(f"file:{lab}/ca/crl.pem", f"file:{cluster.dir}/crl-before.pem")
    with open(os.path.join(lab, "ca", "crl.pem")) as f, open(os.path.join(cluster.dir, "crl-before.pem"), "w") as g:
        g.write(f.read())
    with open(os.path.join(cluster.dir, "revoked.xml"), "w") as f:
        f.write(retired)
    pki(cluster, "revoke", lab, "retired")
    env["revoked"] = cluster.env_with_config(os.path.join(cluster.dir, "revoked.xml"))
    cluster.kill(cluster.server)
    cluster.start_server(env=env["server"])

    intruders = {}

    def intruder(who):
        intruders[who] = cluster.write_study(study_file(f"intruder-{who}", budget=100000))
        return intruders[who]

    calibration = os.path.join(cluster.dir, "calibration.json")
    with open(calibration, "w") as f:
        f.write('{"name": "secure", "gamma": {"leg_stiffness_n_per_m": 1, "joint_damping_nms_per_rad": 1, '
                '"max_joint_torque_nm": 1, "leg_mass_kg": 1}, "sse": 0, "rms": 0, "samples": 1}')

    def run_study(who, operator):
        name = f"overheard-{who}"
        cluster.create_study(study_file(name, budget=3, duration_s=2.0), env=operator)
        return name

    def stored():
        return (cluster.query("SELECT id, name, config_json FROM studies WHERE name NOT LIKE 'overheard-%'"),
                cluster.query("SELECT COUNT(*) FROM trials t JOIN studies s ON s.id = t.study_id "
                              "WHERE s.name NOT LIKE 'overheard-%'"),
                cluster.query("SELECT COUNT(*) FROM calibrations"))

    before = stored()
    secured = attacks(cluster, env, intruder, calibration, lambda who: run_study(who, env["operator"]))
    for name, succeeded, said in secured:
        assert not succeeded, f"secured: '{name}' succeeded: {said[-400:]}"
    assert cluster.server.poll() is None, "the secured server died during the attacks"
    assert stored() == before, "an attack on the secured server changed what is stored"
    refusals = {name: said for name, _, said in secured}
    assert "no gaitopt-server answered" in refusals["no certificate creates a study"]
    assert "no gaitopt-server answered" in refusals["rogue CA reads trials"]
    assert "no gaitopt-server answered" in refusals["revoked identity lists studies"]
    assert "Not Allowed By Security" in refusals["sim identity creates a study"]  # not even the reply topic
    assert "cannot publish on gaitopt/admin_request" in refusals["viewer creates a study"]
    assert "Not Allowed By Security" in refusals["robot overhears sim-1's assignments"]
    assert "overheard no assignment" in refusals["self-granted overhears sim-1's assignments"]
    names = [s["name"] for s in cluster.cli_json("study", "list", env=env["viewer"])["studies"]]
    assert sorted(names) == ["overheard-robot", "overheard-self-granted", "secure"], f"the viewer sees {names}"

    # The same server unsecured: every participant is as good as any other, and every attack works.
    cluster.kill(cluster.server)
    cluster.start_server()
    plain = {who: cluster.env for who in env}
    unsecured = attacks(cluster, plain, lambda who: intruders[who], calibration,
                        lambda who: run_study(f"plain-{who}", cluster.env))
    for name, succeeded, said in unsecured:
        assert succeeded, f"unsecured: '{name}' failed, so its refusal proves nothing: {said[-400:]}"
    assert cluster.query("SELECT COUNT(*) FROM calibrations") == [(3,)]
    # Unsecured, the same agent has no authenticated identity to show.
    [shown] = [a for a in cluster.cli_json("agents", "--all")["agents"] if a["id"] == "sim-1"]
    assert not shown["authenticated"] and shown["identity"] == "", shown
    assert "unauthenticated" in cluster.cli("agents", "--all").stdout


if __name__ == "__main__":
    run(main)
