"""The paper's workflow over DDS: simulation agents fill a grid prior study, then a ucl study seeded by it
runs on two reality-gap simulation agents at once. Every proposal is an arm of the study's grid, trials
running at the same time are at different arms, `gaitopt posterior` lists every arm with its mean, sd and
UCL index and the hyper-parameters (the same over DDS and from the file), and `gaitopt best` reports the
arm with the best posterior mean."""

import json
import math

from harness import run, study_file

BUDGET = 8


def grid_values(parameter):
    step = (parameter["upper"] - parameter["lower"]) / (parameter["steps"] - 1)
    return [parameter["lower"] + i * step for i in range(parameter["steps"])]


def main(cluster):
    cluster.start_server()

    prior = study_file("prior", budget=0, duration_s=8.0, algorithm="grid")
    prior.pop("budget")
    for parameter, steps in zip(prior["space"], (4, 3, 3)):
        parameter["steps"] = steps
    cluster.create_study(prior)
    filler = cluster._spawn("prior-fill", [cluster.binary("sim-agent/gaitopt-sim"), "--study", "prior", "--agent-id",
                                           "fill", "--jobs", "2", "--state-dir", cluster.dir, "--pace", "0"])
    cluster.wait_for(lambda: cluster.cli_json("study", "show", "prior")["study"]["state"] == "completed", 120,
                     "the prior grid")
    assert filler.wait(timeout=30) == 0, "the prior's agents did not exit cleanly"
    assert cluster.query("SELECT COUNT(*) FROM trials t JOIN studies s ON s.id = t.study_id "
                         "WHERE s.name = 'prior' AND t.state = 'completed'")[0][0] == 36

    ucl = study_file("ucl", budget=BUDGET, duration_s=8.0, algorithm="ucl")
    for parameter, steps in zip(ucl["space"], (7, 5, 5)):
        parameter["steps"] = steps
    ucl["prior"] = {"study": "prior"}
    cluster.create_study(ucl)
    # Paced (0.8 s a trial) so that the two agents' trials overlap, each asking while the other's runs, and
    # neither can finish the budget alone on a loaded machine.
    robots = cluster._spawn("robots", [cluster.binary("sim-agent/gaitopt-sim"), "--study", "ucl", "--agent-id",
                                       "robot", "--jobs", "2", "--reality-gap", "7", "--state-dir", cluster.dir,
                                       "--pace", "10"])
    cluster.wait_for(lambda: cluster.study_progress("ucl")["completed"] == BUDGET, 120, "the ucl budget")
    assert robots.wait(timeout=30) == 0, "the reality-gap agents did not exit cleanly"

    arms = {tuple(round(v, 9) for v in point)
            for point in [(d, s, o) for d in grid_values(ucl["space"][0]) for s in grid_values(ucl["space"][1])
                          for o in grid_values(ucl["space"][2])]}
    rows = cluster.query("SELECT t.parameters_json, t.issued_unix_ms, t.finished_unix_ms, t.state, t.agent_id "
                         "FROM trials t JOIN studies s ON s.id = t.study_id WHERE s.name = 'ucl' ORDER BY t.seq")
    completed = [r for r in rows if r[3] == "completed"]
    assert len(completed) == BUDGET, f"{len(completed)} completed ucl trials"
    assert {r[4] for r in completed} == {"robot-1", "robot-2"}, "both agents should have run trials"
    points = [tuple(round(v, 9) for v in json.loads(r[0])) for r in rows]
    for point in points:
        assert point in arms, f"proposal {point} is not an arm of the grid"
    overlapping = 0
    for i in range(len(rows)):
        for j in range(i + 1, len(rows)):
            if rows[j][1] < (rows[i][2] or math.inf) and rows[i][1] < (rows[j][2] or math.inf):
                overlapping += 1
                assert points[i] != points[j], f"trials {i} and {j} ran at the same arm {points[i]} at once"
    assert overlapping >= 1, "no two trials overlapped, so the pending-arm rule was not exercised"

    posterior = cluster.cli_json("posterior", "ucl", "--all")
    assert posterior["study"] == "ucl"
    assert posterior["arms_total"] == len(arms) == len(posterior["arms"])
    assert posterior["trial_count"] == BUDGET
    hyper = posterior["hyperparameters"]
    assert set(hyper["length_scales"]) == {"duty", "sweep_rad", "offset_rad"}
    assert hyper["prior"]["arms"] == 36, hyper["prior"]
    for arm in posterior["arms"]:
        for key in ("mean_reward", "sd_reward", "ucl_reward", "mean_cost"):
            assert math.isfinite(arm[key]), f"arm {arm['arm']} {key} = {arm[key]}"
        assert arm["sd_reward"] >= 0
    ranked = [arm["ucl_reward"] for arm in posterior["arms"]]
    assert ranked == sorted(ranked, reverse=True), "arms are not in ucl_reward order"
    assert sum(arm["observations"] for arm in posterior["arms"]) == BUDGET
    assert cluster.cli_json("posterior", "ucl", "--all", db=True) == posterior, "--db and the server disagree"

    best = cluster.cli_json("best", "ucl")
    assert best["basis"] == "posterior_mean", best
    # The recommendation: the best posterior mean among the arms the study ran.
    best_run = max((arm for arm in posterior["arms"] if arm["observations"] > 0), key=lambda arm: arm["mean_reward"])
    assert best["posterior_best"]["arm"] == best_run["arm"], (best["posterior_best"], best_run)
    assert best["posterior_best"]["observed"]["trials"] >= 1
    assert "posterior mean" in cluster.cli("best", "ucl").stdout


if __name__ == "__main__":
    run(main)
