"""Forged results (wrong lease token, unknown trial, NaN in the trace, wrong length, wrong sample rate,
another agent's trial, a result naming another agent than its sender) are rejected with a reason and change nothing stored; the trial then completes
normally and a duplicate of its result is acknowledged again without changing anything."""

import json
import subprocess

from harness import run, study_file

EXPECTED = {
    "wrong_lease_token": "wrong lease token",
    "unknown_trial": "unknown trial",
    "nan_in_trace": "z_m[",
    "wrong_length": "samples, expected",
    "wrong_sample_rate": "sample rate",
    "other_agents_trial": "belongs to agent forger",  # the owner named
    "forged_agent_id": "but was sent by agent forger",
}


def snapshot(cluster):
    """What a result could change: trials, traces and the studies' state."""
    return (cluster.query("SELECT * FROM trials ORDER BY id"), cluster.query("SELECT * FROM traces"),
            cluster.query("SELECT id, name, state, budget, completed_unix_ms FROM studies"))


def forge(cluster, agent_id, then_valid):
    argv = [cluster.binary("tests/integration/forge_agent"), "--study", "forged", "--agent-id", agent_id]
    forger = subprocess.run(argv + (["--then-valid"] if then_valid else []), env=cluster.env,
                            capture_output=True, text=True, timeout=120)
    assert forger.returncode == 0, forger.stderr
    steps = [json.loads(line) for line in forger.stdout.splitlines()]
    assert steps[0]["step"] == "assignment"
    return steps[0]["trial_id"], {s["step"]: s for s in steps[1:]}


def check_rejections(answers, skip=()):
    for step, fragment in EXPECTED.items():
        if step in skip:
            continue
        assert not answers[step]["accepted"], f"{step} was accepted"
        assert fragment in answers[step]["reason"], f"{step}: reason '{answers[step]['reason']}' lacks '{fragment}'"


def main(cluster):
    cluster.start_server()
    cluster.create_study(study_file("forged", budget=2, duration_s=2.0))

    # Forgeries on a trial that is issued change nothing stored: the trial stays issued, no trace appears.
    before = snapshot(cluster)
    trial_id, answers = forge(cluster, "forger", then_valid=False)
    check_rejections(answers)
    after = snapshot(cluster)
    new_rows = [row for row in after[0] if row not in before[0]]
    assert [row[0] for row in new_rows] == [trial_id], "only the forger's trial may have appeared"
    assert new_rows[0][4] == "issued" and new_rows[0][13] is None, "a forged result changed the trial's state"
    assert after[1] == before[1], "a forged result stored a trace"
    assert after[2] == before[2], "a forged result changed the study"
    rejected = cluster.query("SELECT detail FROM events WHERE kind = 'result_rejected'")
    assert len(rejected) == len(EXPECTED) - 1, f"{len(rejected)} rejection events for {len(EXPECTED) - 1} forgeries"
    forged_ids = cluster.query("SELECT agent_id, detail FROM events WHERE kind = 'forged_agent_id'")
    assert forged_ids == [("forger-impostor", "trial result: it names agent forger-impostor but was sent by agent "
                           "forger")], forged_ids

    # A second trial: the same forgeries, then a valid result that completes it, then its duplicate,
    # which is acknowledged again and changes nothing.
    trial_id, answers = forge(cluster, "forger-2", then_valid=True)
    check_rejections(answers, skip=("other_agents_trial",))
    assert not answers["other_agents_trial"]["accepted"]
    assert "belongs to agent forger-2" in answers["other_agents_trial"]["reason"]
    assert answers["valid"]["accepted"], answers["valid"]
    assert answers["duplicate"]["accepted"] and "duplicate" in answers["duplicate"]["reason"], answers["duplicate"]
    assert cluster.query("SELECT state FROM trials WHERE id = ?", (trial_id,))[0][0] == "completed"
    assert cluster.query("SELECT COUNT(*) FROM traces")[0][0] == 1, "exactly the valid result's trace is stored"
    assert cluster.query("SELECT COUNT(*) FROM events WHERE kind = 'result_duplicate'")[0][0] == 1
    assert cluster.cli("study", "list").returncode == 0, "the server did not survive the forgeries"
    assert cluster.server.poll() is None, "the server exited"
    assert cluster.query("PRAGMA integrity_check")[0][0] == "ok"


if __name__ == "__main__":
    run(main)
