"""Managing studies from the command line against a running server, and the command line's manners: `study validate` checks a file
offline with the server's own messages; `study stop` keeps a running agent waiting without new trials
and `study resume` lets it finish; `study extend` runs a completed study again; `study clone --set` makes
a changed copy; `study archive` hides a study from `study list` (`--all` shows it); `study delete` wants
--yes and then removes the study and its data. Each is recorded in the audit log with who asked.
`study tell` enters a result measured by hand and `study enqueue` queues a gait to run next, both marked as
such in `trials`. `trials` filters and sorts; `agents` lists connected agents (`--all` those gone too); a mistyped command,
flag or study name gets what was probably meant; a bare `gaitopt` lists the commands; `--version` names
the program, version, commit and Cyclone DDS."""

import json
import os
import time

from harness import run, study_file


def main(cluster):
    # Offline: no server runs yet.
    good = cluster.write_study(study_file("managed", budget=4, duration_s=2.0))
    checked = cluster.cli("study", "validate", good)
    assert "a valid study 'managed': random, budget 4" in checked.stdout, checked.stdout
    broken = study_file("broken", budget=4)
    broken["trial"]["duration_s"] = -1
    broken_path = cluster.write_study(broken)
    refused = cluster.cli("study", "validate", broken_path, check=False)
    assert refused.returncode == 1 and "trial.duration_s" in refused.stderr, refused.stderr

    cluster.start_server()
    # The server refuses the broken file with the same message.
    created = cluster.cli("study", "create", broken_path, check=False)
    assert created.returncode == 1
    assert refused.stderr.split(": ", 2)[-1].strip() in created.stderr, (refused.stderr, created.stderr)

    cluster.create_study(study_file("managed", budget=4, duration_s=2.0))
    cluster.cli("study", "stop", "managed")
    assert "state: stopped" in cluster.cli("study", "show", "managed").stdout
    agent = cluster.start_sim("managed", "sim-1")
    time.sleep(3)
    assert cluster.study_progress("managed")["completed"] == 0, "a stopped study handed out trials"
    assert agent.poll() is None, "the agent gave up on a stopped study"
    view = cluster.cli("watch", "managed", "--once").stdout
    assert "study managed (random): stopped, 0/4 completed" in view and "running: none" in view, view
    cluster.cli("study", "resume", "managed")
    cluster.wait_for(lambda: cluster.study_progress("managed")["completed"] == 4, 60, "the resumed study to complete")
    assert agent.wait(timeout=30) == 0

    cluster.cli("study", "extend", "managed", "--budget", "8")
    # A result measured by hand, and a hand-tuned gait queued to run next.
    told = cluster.cli("study", "tell", "managed", "--gait", "duty=0.5,sweep_rad=1.4,offset_rad=0", "--cost", "-100",
                       "--speed", "0.41").stdout
    assert "(measured by hand) and told the optimiser" in told and "progress: 5/8 completed" in told, told
    queued = cluster.cli("study", "enqueue", "managed", "--gait", "sweep_rad=1.2,duty=0.45,offset_rad=0.2").stdout
    assert "queued gaits (run next, oldest first):" in queued and "duty=0.45 sweep_rad=1.2 offset_rad=0.2" in queued, queued
    for args, expect in (((), "--gait duty: 'duty' is not NAME=VALUE"),
                         (("--gait", "duty=0.5,sweep=1,offset_rad=0"), "did you mean 'sweep_rad'?"),
                         (("--gait", "duty=0.95,sweep_rad=1,offset_rad=0"), "duty = 0.95 is outside the study's range [0.2, 0.8]"),
                         (("--gait", "duty=x,sweep_rad=1,offset_rad=0"), "duty = 'x' is not a finite number")):
        refused = cluster.cli("study", "enqueue", "managed", *(args or ("--gait", "duty")), check=False)
        assert refused.returncode == 1 and expect in refused.stderr, (args, refused.stderr)
    no_cost = cluster.cli("study", "tell", "managed", "--gait", "duty=0.5,sweep_rad=1.4,offset_rad=0", check=False)
    assert no_cost.returncode != 0 and "--cost" in no_cost.stderr, no_cost.stderr
    agent = cluster.start_sim("managed", "sim-1", pace=2.0)  # 1 s per 2 s trial: watch sees them run
    # watch redraws until the study completes, then exits 0.
    watched = cluster.cli("watch", "managed", "--interval", "0.2", timeout=90).stdout
    frames = watched.split("\n\n")
    assert "running:\n  trial " in watched and "s elapsed, deadline in " in watched, watched[-2000:]
    assert "completed, 8/8 completed" in frames[-1] and "best so far: trial " in frames[-1], frames[-1]
    cluster.wait_for(lambda: cluster.study_progress("managed")["completed"] == 8, 60, "the extended study to complete")
    assert agent.wait(timeout=30) == 0
    sources = [(t["source"], t["agent_id"]) for t in cluster.cli_json("trials", "managed")["trials"]]
    assert sources[4] == ("manual", "") and sources[5] == ("enqueued", "sim-1"), sources
    assert [s for s, _ in sources].count("optimizer") == 6, sources
    enqueued = cluster.cli_json("trials", "managed")["trials"][5]
    assert enqueued["parameters"] == {"duty": 0.45, "sweep_rad": 1.2, "offset_rad": 0.2}, enqueued
    assert cluster.cli_json("best", "managed")["best"]["source"] == "manual"  # -100 beats every simulated gait

    # trials: filters, sort and limit, against what is stored.
    stored = cluster.query("SELECT t.id, t.cost FROM trials t JOIN studies s ON s.id = t.study_id "
                           "WHERE s.name = 'managed' AND t.state = 'completed' ORDER BY t.cost LIMIT 2")
    cheapest = cluster.cli_json("trials", "managed", "--state", "completed", "--sort", "cost", "--limit", "2")["trials"]
    assert [(t["id"], t["cost"]) for t in cheapest] == stored, (cheapest, stored)
    assert len(cluster.cli_json("trials", "managed", "--agent", "sim-1", "--since", "1h")["trials"]) == 7
    assert cluster.cli_json("trials", "managed", "--agent", "nobody")["trials"] == []
    assert cluster.cli_json("trials", "managed", "--since", "2999-01-01T00:00:00Z")["trials"] == []
    bad_since = cluster.cli("trials", "managed", "--since", "yesterday", check=False)
    assert bad_since.returncode == 1 and "--since yesterday: expected" in bad_since.stderr
    # agents: the agent has gone (its process ended), so only --all lists it.
    cluster.wait_for(lambda: cluster.cli_json("agents")["agents"] == [], 20, "the finished agent to be gone")
    assert [a["id"] for a in cluster.cli_json("agents", "--all")["agents"]] == ["sim-1"]
    # Mistakes get what was meant.
    for args, expect in ((("trial", "managed"), "'trial' is not a command; did you mean 'trials'?"),
                         (("trials", "managed", "--cvs"), "did you mean '--csv'?"),
                         (("study", "lst"), "'lst' is not a command of 'study'; did you mean 'list'?"),
                         (("study", "show", "manged"), "no study named 'manged'; did you mean 'managed'?")):
        result = cluster.cli(*args, check=False)
        assert result.returncode in (1, 2) and expect in result.stderr, (args, result.returncode, result.stderr)
    assert cluster.cli("trial", check=False).returncode == 2
    bare = cluster.cli(check=False)
    assert bare.returncode == 2 and "Subcommands:" in bare.stderr and "trials" in bare.stderr, bare.stderr
    version = cluster.cli("--version").stdout
    assert version.startswith("gaitopt 0.1.0 (git ") and "Cyclone DDS 0.10" in version, version

    clone = cluster.cli_json("study", "clone", "managed", "managed-long", "--set", "budget=2", "--set",
                             "trial.duration_s=3")["study"]
    assert clone["budget"] == 2 and clone["config"]["trial"]["duration_s"] == 3.0, clone
    bad_set = cluster.cli("study", "clone", "managed", "x", "--set", "budget", check=False)
    assert bad_set.returncode == 1 and "expected KEY=VALUE" in bad_set.stderr

    cluster.cli("study", "archive", "managed-long")
    listed = cluster.cli("study", "list").stdout
    assert "managed-long" not in listed and "managed" in listed, listed
    everything = cluster.cli("study", "list", "--all").stdout
    assert "managed-long" in everything and "(archived)" in everything, everything

    unconfirmed = cluster.cli("study", "delete", "managed", check=False)
    assert unconfirmed.returncode == 1 and "--yes" in unconfirmed.stderr
    assert cluster.query("SELECT COUNT(*) FROM trials")[0][0] == 8
    assert cluster.cli("study", "delete", "managed", "--yes").stdout.strip() == "study 'managed' deleted"
    assert cluster.query("SELECT COUNT(*) FROM trials")[0][0] == 0
    assert cluster.query("SELECT COUNT(*) FROM traces")[0][0] == 0
    missing = cluster.cli("study", "show", "managed", check=False)
    assert missing.returncode == 1 and "no study named 'managed'" in missing.stderr

    events = cluster.cli_json("events")["events"]
    kinds = [e["kind"] for e in events]
    for kind in ("study_stopped", "study_resumed", "study_extended", "study_cloned", "study_archived", "study_deleted",
                 "gait_enqueued", "result_told"):
        assert kind in kinds, f"no {kind} event: {kinds}"
    for event in events:
        if event["kind"] in ("study_stopped", "study_deleted", "gait_enqueued", "result_told"):
            assert "by cli-" in event["detail"], event
    assert cluster.query("PRAGMA integrity_check")[0][0] == "ok"


if __name__ == "__main__":
    run(main)
