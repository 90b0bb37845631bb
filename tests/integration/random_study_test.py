"""Server + 2 simulation agents complete a 20-trial random study: every trial is in the database with
its trace and a finite cost, `gaitopt trials NAME --json` lists them, and --db reads the same."""

import math

from harness import run, study_file


def main(cluster):
    cluster.start_server()
    cluster.create_study(study_file("random20", budget=20))
    # Paced at 60x real time (0.5 s a trial) so that both agents are matched before the budget is spent.
    sims = [cluster.start_sim("random20", f"sim-{n}", pace=60.0) for n in (1, 2)]
    cluster.wait_for(lambda: cluster.study_progress("random20")["completed"] == 20, 120, "20 completed trials")
    for sim in sims:
        assert sim.wait(timeout=30) == 0, "a simulation agent did not exit cleanly when the study completed"

    rows = cluster.query("SELECT t.id, t.state, t.cost, t.agent_id, tr.samples, tr.sample_rate_hz "
                         "FROM trials t LEFT JOIN traces tr ON tr.trial_id = t.id")
    assert len(rows) == 20, f"expected 20 trials, found {len(rows)}"
    for trial_id, state, cost, agent, samples, rate in rows:
        assert state == "completed", f"trial {trial_id} is {state}"
        assert cost is not None and math.isfinite(cost), f"trial {trial_id} has cost {cost}"
        assert samples == 3000 and rate == 100, f"trial {trial_id} trace has {samples} samples at {rate} Hz"
    agents = {row[3] for row in rows}
    assert agents == {"sim-1", "sim-2"}, f"both agents should have completed trials, got {agents}"

    listed = cluster.cli_json("trials", "random20")
    assert listed["study"] == "random20"
    assert listed["parameters"] == ["duty", "sweep_rad", "offset_rad"]
    assert len(listed["trials"]) == 20
    assert all(t["state"] == "completed" and math.isfinite(t["cost"]) for t in listed["trials"])
    assert sorted(t["id"] for t in listed["trials"]) == sorted(r[0] for r in rows)

    # The same document from the file, without asking the server.
    from_file = cluster.cli_json("trials", "random20", db=True)
    assert from_file == listed, "--db and the server disagree on `trials --json`"

    best = cluster.cli_json("best", "random20")["best"]
    assert best["cost"] == min(t["cost"] for t in listed["trials"])
    show = cluster.cli_json("study", "show", "random20")["study"]
    assert show["state"] == "completed" and show["progress"]["completed"] == 20

    csv = cluster.cli("trials", "random20", "--csv").stdout.splitlines()
    assert csv[0].startswith("seq,id,state,agent_id,duty,sweep_rad,offset_rad,cost"), csv[0]
    assert len(csv) == 21
    assert csv[0].endswith(",reason,deadline_unix_ms,retry_of,timing_jitter_s,source,energy_source,"
                           "late_feedback_fraction,height_source,speed_source,operator_distance_m"), csv[0]
    # Simulated trials: the motor model's electrical energy, no feedback timing.
    assert all(row.endswith(",optimizer,model-electrical,,mocap,mocap,") for row in csv[1:]), csv[1]
    assert cluster.query("PRAGMA integrity_check")[0][0] == "ok"

    # SIGTERM stops the server cleanly.
    cluster.server.terminate()
    assert cluster.server.wait(timeout=20) == 0, "gaitopt-server did not exit 0 on SIGTERM"
    assert "stopping" in cluster.log("server")


if __name__ == "__main__":
    run(main)
