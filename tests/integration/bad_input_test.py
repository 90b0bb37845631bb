"""Bad input gets a clear error that names the problem, a non-zero exit, and loses nothing stored:
malformed study files, unknown studies, usage errors, an agent for a study that does not exist, and a
server asked to open a database it cannot."""

import json
import os
import subprocess

from harness import run, study_file


def expect_failure(result, fragment, status=1):
    assert result.returncode == status, f"exit {result.returncode}, expected {status}: {result.stderr}"
    assert fragment in result.stderr, f"stderr lacks '{fragment}': {result.stderr}"


def main(cluster):
    cluster.start_server()
    cluster.create_study(study_file("good", budget=3, duration_s=2.0))
    before = cluster.query("SELECT * FROM studies")

    bad = os.path.join(cluster.dir, "bad.json")
    for mutate, fragment in [
        (lambda s: s["space"][1].update(upper=0.2), "space[1].upper: must be greater than lower"),
        (lambda s: s.update(budgt=3), "budgt: unknown key"),
        (lambda s: s["trial"].update(duration_s=-1), "trial.duration_s: must be in (0, 600]"),
        (lambda s: s["space"][0].update(name="speed"), "space[0].name: must be one of"),
        (lambda s: s["cost"].update(window_hz=5.0), "cost.window_hz"),
        (lambda s: s.update(name="good"), "already exists"),
    ]:
        study = study_file("other", budget=3)
        mutate(study)
        with open(bad, "w") as f:
            json.dump(study, f)
        expect_failure(cluster.cli("study", "create", bad, check=False), fragment)
    with open(bad, "w") as f:
        f.write("{not json")
    expect_failure(cluster.cli("study", "create", bad, check=False), "not valid JSON")
    expect_failure(cluster.cli("study", "create", "/nonexistent.json", check=False), "cannot read")

    # 100 000 nested arrays (200 KB): refused by the command line, and by the server when a hostile client
    # sends them as a control request's body, without either program crashing.
    nested = os.path.join(cluster.dir, "nested.json")
    with open(nested, "w") as f:
        f.write('{"name": "deep", "budget": ' + "[" * 100000 + "]" * 100000 + "}")
    expect_failure(cluster.cli("study", "create", nested, check=False), "nested deeper than 64 levels")
    for verb, body in (("study.create", '{"study": ' + "[" * 100000 + "]" * 100000 + "}"),
                       ("trials", "[" * 100000), ("study.calibration.add", "{" * 50000)):
        with open(nested, "w") as f:
            f.write(body)
        forged = subprocess.run([cluster.binary("tests/integration/forge_agent"), "--control", verb, "--body-file",
                                 nested], env=cluster.env, capture_output=True, text=True, timeout=60)
        assert forged.returncode == 0, f"no reply to a nested {verb}: {forged.stderr}"
        reply = json.loads(forged.stdout.splitlines()[-1])
        assert not reply["ok"] and "nested deeper than 64 levels" in reply["error"], reply
        assert reply["error_code"] == "invalid argument", reply
        assert cluster.server.poll() is None, f"the server died of a nested {verb}"
    # A client that heard no reply sends its request again with the same id: the change is made once and
    # every copy gets its reply.
    repeated = os.path.join(cluster.dir, "repeated.json")
    with open(repeated, "w") as f:
        json.dump({"study": study_file("repeated", budget=3)}, f)
    forged = subprocess.run([cluster.binary("tests/integration/forge_agent"), "--control", "study.create", "--body-file",
                             repeated, "--repeat", "3"], env=cluster.env, capture_output=True, text=True, timeout=60)
    assert forged.returncode == 0, f"a repeated study.create was not answered each time: {forged.stderr}"
    replies = [json.loads(line) for line in forged.stdout.splitlines() if line.startswith("{")]
    assert len(replies) == 3 and all(reply["ok"] for reply in replies), replies
    assert len({reply["body"] for reply in replies}) == 1, "the copies got different answers"
    names = [study["name"] for study in cluster.cli_json("study", "list")["studies"]]
    assert names.count("repeated") == 1, names
    before = cluster.query("SELECT * FROM studies")
    # Size: a 17 MB study file is refused by the command line before it is read, a 17 MB control body by the
    # server before it is parsed, and a 50 MB one (over the DDS configs' MaxSampleSize) never arrives.
    big = os.path.join(cluster.dir, "big.json")
    with open(big, "w") as f:
        f.write('{"name": "big", "pad": "' + "x" * (17 << 20) + '"}')
    expect_failure(cluster.cli("study", "create", big, check=False), "bytes, more than the 16777216-byte limit")
    forged = subprocess.run([cluster.binary("tests/integration/forge_agent"), "--control", "study.create",
                             "--body-file", big], env=cluster.env, capture_output=True, text=True, timeout=60)
    assert forged.returncode == 0, f"no reply to a 17 MB study.create: {forged.stderr}"
    reply = json.loads(forged.stdout.splitlines()[-1])
    assert not reply["ok"] and "more than the 16777216-byte limit" in reply["error"], reply
    with open(big, "w") as f:
        f.write("x" * (50 << 20))
    forged = subprocess.run([cluster.binary("tests/integration/forge_agent"), "--control", "trials",
                             "--body-file", big, "--timeout", "3"], env=cluster.env, capture_output=True, text=True,
                            timeout=60)
    assert forged.returncode != 0, f"a 50 MB control request was answered: {forged.stdout[-300:]}"
    assert cluster.server.poll() is None, "the server died of a 50 MB control request"
    assert cluster.cli_json("study", "list")["studies"][0]["name"] == "good", "no answer after a 50 MB request"
    os.remove(big)
    expect_failure(cluster.cli("study", "show", "missing", check=False), "no study named 'missing'")
    expect_failure(cluster.cli("--db", cluster.db_path, "trials", "missing", check=False), "no study named")
    expect_failure(cluster.cli("study", "frobnicate", check=False), "", status=2)
    expect_failure(cluster.cli("--db", os.path.join(cluster.dir, "absent.db"), "study", "list", check=False),
                   "cannot open database")

    agent = subprocess.run([cluster.binary("sim-agent/gaitopt-sim"), "--study", "missing", "--outbox",
                            os.path.join(cluster.dir, "a.db")], env=cluster.env, capture_output=True, text=True,
                           timeout=60)
    expect_failure(agent, "no study named 'missing'")
    server = subprocess.run([cluster.binary("server/gaitopt-server"), "--db", "/nonexistent/dir/x.db"],
                            env=cluster.env, capture_output=True, text=True, timeout=60)
    expect_failure(server, "cannot open database")
    for binary in ("server/gaitopt-server", "server/gaitopt", "sim-agent/gaitopt-sim"):
        shown = subprocess.run([cluster.binary(binary), "--help"], capture_output=True, text=True, timeout=30)
        assert shown.returncode == 0 and "--domain" in shown.stdout, f"{binary} --help"

    assert cluster.query("SELECT * FROM studies") == before, "a rejected study file changed the studies"
    assert cluster.server.poll() is None, "the server died of bad input"
    assert cluster.cli_json("study", "list")["studies"][0]["name"] == "good"


if __name__ == "__main__":
    run(main)
