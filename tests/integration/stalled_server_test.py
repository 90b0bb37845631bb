"""A server that stops answering while still matched (SIGSTOP: its DDS reader stays matched but never
acknowledges, as a killed server's does until its liveliness runs out) never blocks an agent's result
writes: the agent goes on re-sending its 96 KB result at its resend interval, and once the server resumes
the result is accepted, not lost to a lease that ran out meanwhile."""

import signal
import time

from harness import run, study_file

RESEND_S, STALL_S = 0.3, 6.0


def sends(cluster):
    return cluster.log("sim-1").count("no acknowledgement yet")


def main(cluster):
    cluster.start_server()
    # 30 s at 100 Hz (96 KB a result), simulated in 2 s; a lease of 30 + 20 s outlasts the stall.
    cluster.create_study(study_file("stalled", budget=2, duration_s=30.0, grace_s=20.0))
    agent = cluster.start_sim("stalled", "sim-1", pace=15.0, extra=("--resend-interval", str(RESEND_S)))
    # Issued in the database is not yet sent (the assignment goes out after the commit): the agent has it
    # once it logs the gait it runs. Stopping the server in between would hold back the assignment itself.
    cluster.wait_for(lambda: cluster.query("SELECT COUNT(*) FROM trials WHERE state = 'issued'")[0][0] == 1, 60,
                     "a trial to be issued")
    cluster.wait_for(lambda: "trial 1: duty" in cluster.log("sim-1"), 60, "the agent to receive its trial")
    cluster.server.send_signal(signal.SIGSTOP)
    try:
        before = sends(cluster)
        time.sleep(STALL_S)
        during = sends(cluster) - before
    finally:
        cluster.server.send_signal(signal.SIGCONT)
    print(f"stalled server: {during} re-sends in {STALL_S} s (every {RESEND_S} s at most {STALL_S / RESEND_S:.0f})")
    # The trial ends about 2 s into the stall; re-sends every 0.3 s after that. A write blocking for its
    # reliable max_blocking_time (10 s under the old keep-all history) would allow at most one.
    assert during >= 6, f"only {during} re-sends while the server was stalled: the agent's writes blocked"
    assert agent.poll() is None, "the agent exited while the server was stalled"

    cluster.wait_for(lambda: cluster.study_progress("stalled")["completed"] == 2, 90, "the study to complete")
    assert agent.wait(timeout=30) == 0, "the agent did not finish cleanly"
    states = dict(cluster.query("SELECT state, COUNT(*) FROM trials GROUP BY state"))
    assert states == {"completed": 2}, f"trials ended as {states}"
    rejected = cluster.query("SELECT COUNT(*) FROM events WHERE kind = 'result_rejected'")[0][0]
    assert rejected == 0, f"{rejected} results were rejected"


if __name__ == "__main__":
    run(main)
