"""Chaos: a 100-trial study on 4 agents while 20 SIGKILLs fall at random on the server and the agents, each
victim restarted a moment later under its own id (and outbox). Afterwards: exactly the budget is
completed, no point is counted twice, every result an agent was told was accepted is stored, every
abandoned trial is reissued before any fresh point, and the database passes integrity_check. Prints the
time from an agent's death to its trial's reissue and from a server's restart to its first answer.
GAITOPT_CHAOS_SEED picks another schedule of kills."""

import json
import os
import random
import signal
import statistics
import time

from harness import run, study_file

BUDGET, AGENTS, KILLS = 100, 4, 20
DURATION_S, GRACE_S = 2.0, 3.0


def now_ms():
    return int(time.time() * 1000)


def main(cluster):
    rng = random.Random(int(os.environ.get("GAITOPT_CHAOS_SEED", "1")))
    cluster.start_server()
    cluster.create_study(study_file("chaos", BUDGET, duration_s=DURATION_S, grace_s=GRACE_S))
    agents = {f"sim-{k}": cluster.start_sim("chaos", f"sim-{k}", pace=1.0) for k in range(1, AGENTS + 1)}

    agent_kills, serve_times, server_kills = [], [], 0
    for _ in range(KILLS):
        time.sleep(rng.uniform(0.8, 2.0))
        if cluster.study_progress("chaos")["completed"] >= BUDGET:
            raise AssertionError("the study completed before every kill fell; make it longer")
        if rng.random() < 0.3:
            cluster.kill(cluster.server)
            server_kills += 1
            time.sleep(0.5)
            restarted = time.time()
            cluster.start_server()  # returns once it answers
            serve_times.append(time.time() - restarted)
        else:
            agent_id = rng.choice(sorted(agents))
            held = [row[0] for row in cluster.query(
                "SELECT id FROM trials WHERE agent_id = ? AND state = 'issued'", (agent_id,))]
            cluster.kill(agents[agent_id])
            agent_kills.append((now_ms(), held))
            time.sleep(1.0)
            agents[agent_id] = cluster.start_sim("chaos", agent_id, pace=1.0)

    cluster.wait_for(lambda: cluster.study_progress("chaos")["completed"] == BUDGET, 240,
                     f"{BUDGET} completed trials")
    for agent_id, process in agents.items():
        assert process.wait(timeout=60) == 0, f"{agent_id} did not finish cleanly"

    trials = cluster.query("SELECT id, state, retry_of, issued_unix_ms, finished_unix_ms FROM trials")
    by_id = {row[0]: row for row in trials}
    completed = [row for row in trials if row[1] == "completed"]
    assert len(completed) == BUDGET, f"{len(completed)} trials completed, the budget is {BUDGET}"
    for trial_id, state, retry_of, _, _ in trials:
        if retry_of is not None:
            assert by_id[retry_of][1] != "completed", f"trial {trial_id} reran the completed trial {retry_of}"
    retried = {row[2]: row for row in trials if row[2] is not None}
    for trial_id, state, _, _, finished_ms in trials:
        if state != "abandoned":
            continue
        later = [row for row in trials if row[3] > finished_ms and row[2] is None]
        assert trial_id in retried or not later, \
            f"abandoned trial {trial_id} was never reissued, though {len(later)} fresh trials were issued after it"

    accepted = rejected = 0
    for agent_id in agents:
        for trial_id, ok in cluster.query("SELECT trial_id, accepted FROM outbox WHERE acked_unix_ms IS NOT NULL",
                                          path=cluster.outbox_path(agent_id)):
            if ok:
                accepted += 1
                assert by_id.get(trial_id, (0, ""))[1] == "completed", \
                    f"{agent_id}'s trial {trial_id} was acknowledged but is not stored as completed"
            else:
                rejected += 1
    assert cluster.query("PRAGMA integrity_check") == [("ok",)], "the database is damaged"

    reissue_s = []
    for killed_ms, held in agent_kills:
        for trial_id in held:
            if trial_id in retried:
                reissue_s.append((retried[trial_id][3] - killed_ms) / 1000.0)
    abandoned = sum(1 for row in trials if row[1] == "abandoned")
    print(f"chaos: {KILLS} kills ({server_kills} of the server, {len(agent_kills)} of agents); "
          f"{len(trials)} trials issued, {BUDGET} completed, {abandoned} abandoned and reissued; "
          f"{accepted} acknowledged results all stored, {rejected} stale results refused")
    if reissue_s:
        print(f"chaos: agent killed -> its trial reissued: median {statistics.median(reissue_s):.2f} s, "
              f"max {max(reissue_s):.2f} s over {len(reissue_s)} trials")
    if serve_times:
        print(f"chaos: server restarted -> answering: median {statistics.median(serve_times):.2f} s, "
              f"max {max(serve_times):.2f} s over {len(serve_times)} restarts")
    print(json.dumps({"kills": KILLS, "server_kills": server_kills, "trials_issued": len(trials),
                      "abandoned": abandoned, "reissue_s": reissue_s, "serve_s": serve_times}))


if __name__ == "__main__":
    run(main)
