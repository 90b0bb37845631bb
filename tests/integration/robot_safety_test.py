"""Safety stops end to end, gaitopt-robot --auto against `gaitopt-sim emulate` on
loopback DDS: a corridor too short for the gait stops the trial and the server records it failed with
the corridor as the reason; SIGINT during a trial ramps the legs back to the stand, the trial is
reported aborted ("interrupted"), and the agent exits cleanly. The robot announces its leg-speed limit
with its status, and the server does not hand it a gait beyond it: a queued gait whose clock needs 56.8
rad/s (below the joints' 60, above the 54 the torque margin leaves) is recorded as not run, and the robot
runs the next one. A trial during which the emulator stalls (falls behind real time) is stored marked
"timing degraded" with the share of late feedback, and a timing_degraded event."""

import signal
import time

from emulator_record import robot_study, write_robot_config
from harness import run


def write_config(cluster, name, change):
    return write_robot_config(cluster, name, change=change)


def start_robot(cluster, study, config, agent_id, extra=()):
    return cluster._spawn(agent_id, [cluster.binary("robot-agent/gaitopt-robot"), "--study", study, "--config", config,
                                     "--auto", "--agent-id", agent_id, "--outbox", cluster.outbox_path(agent_id),
                                     *extra])


def trial_rows(cluster, study):
    return cluster.query("SELECT t.state, t.reason, t.agent_id FROM trials t JOIN studies s ON s.id = t.study_id "
                         "WHERE s.name = ?", (study,))


def main(cluster):
    cluster.start_server()
    emulator = cluster._spawn("emulator", [cluster.binary("sim-agent/gaitopt-sim"), "emulate", "--pose-noise-m", "0.001"])

    # A corridor that ends 3 cm ahead of the robot: the first gait walks out of it.
    short = robot_study()
    short["name"] = "robot-corridor"
    short["trial"]["duration_s"] = 8.0
    cluster.create_study(short)
    corridor = write_config(cluster, "corridor.json",
                            lambda c: c["safety"]["corridor"].update({"x_min_m": -0.5, "x_max_m": 0.03}))
    robot = start_robot(cluster, "robot-corridor", corridor, "robot-corridor", ["--max-trials", "1"])
    assert robot.wait(timeout=60) == 0, "gaitopt-robot --max-trials 1 did not exit cleanly"
    rows = trial_rows(cluster, "robot-corridor")
    assert len(rows) == 1, rows
    state, reason, _ = rows[-1]
    assert state == "failed", f"the corridor stop left the trial {state}"
    assert "left the corridor" in reason and "safety.corridor" in reason, reason
    assert "ramping to the stand" in cluster.log("robot-corridor")

    # SIGINT while the gait runs.
    long = robot_study()
    long["name"] = "robot-sigint"
    long["trial"]["duration_s"] = 30.0
    cluster.create_study(long)
    config = write_config(cluster, "robot.json", lambda c: None)
    robot = start_robot(cluster, "robot-sigint", config, "robot-sigint")
    cluster.wait_for(lambda: "standing at ground" in cluster.log("robot-sigint"), 30, "the robot to stand")
    time.sleep(2.0)  # the ramp to the start angles takes 1 s: 1 s into the gait
    robot.send_signal(signal.SIGINT)
    assert robot.wait(timeout=30) == 0, "gaitopt-robot did not exit cleanly after SIGINT"
    log = cluster.log("robot-sigint")
    assert "interrupted (SIGINT/SIGTERM)" in log, log[-2000:]
    rows = trial_rows(cluster, "robot-sigint")
    state, reason, _ = rows[-1]  # the trial SIGINT stopped
    # Aborted, not failed: the server gives the point out again.
    assert state == "abandoned", f"an interrupted trial is {state}: {reason}"
    assert "interrupted" in reason, reason

    # A gait beyond the robot's usable leg speed is never sent to it.
    limits = robot_study("robot-limits", 1, 4.0)
    limits["algorithm"] = {"name": "grid", "seed": 1}
    limits["space"] = [{"name": "duty", "lower": 0.4, "upper": 0.8, "steps": 2},
                       {"name": "sweep_rad", "lower": 0.6, "upper": 1.2, "steps": 2}]
    limits["gait"]["offset_rad"] = 0.0
    cluster.create_study(limits)
    cluster.cli("study", "enqueue", "robot-limits", "--gait", "duty=0.8,sweep_rad=0.6")  # 2 Hz: 56.8 rad/s
    robot = start_robot(cluster, "robot-limits", config, "robot-limits")
    assert robot.wait(timeout=90) == 0, "gaitopt-robot did not complete the limits study"
    rows = cluster.query("SELECT t.state, t.reason, t.parameters_json FROM trials t JOIN studies s ON s.id = t.study_id "
                         "WHERE s.name = 'robot-limits' ORDER BY t.id")
    assert [r[0] for r in rows] == ["failed", "completed"], rows
    assert rows[0][1].startswith("not run: the gait's clock needs 56.83 rad/s, above agent robot-limits's 54 rad/s"), rows[0]
    log = cluster.log("robot-limits")
    assert "gaits up to 54 rad/s" in log, log[-2000:]
    assert "duty 0.8," not in log, "the robot was handed the gait beyond its limit"
    events = cluster.cli_json("events", "robot-limits")
    assert any(e["kind"] == "gait_infeasible" for e in events["events"]), events
    assert emulator.poll() is None, "the emulator died"

    # An emulator that stalls 40 ms every 0.2 s: the robot's feedback is stale a tenth of the time (more
    # than trace.max_feedback_lag_s, 20 ms, old for 20 of every 200 ms), and the trial is marked.
    cluster.kill(emulator, signal.SIGTERM)
    stalled = cluster._spawn("emulator-stalled", [cluster.binary("sim-agent/gaitopt-sim"), "emulate",
                                                  "--stall-every-s", "0.2", "--stall-s", "0.04"])
    cluster.create_study(robot_study("robot-stalled", 1, 4.0))
    robot = start_robot(cluster, "robot-stalled", config, "robot-stalled")
    assert robot.wait(timeout=90) == 0, "gaitopt-robot did not complete the study beside a stalling emulator"
    rows = cluster.query("SELECT t.state, t.reason, t.late_feedback_fraction FROM trials t "
                         "JOIN studies s ON s.id = t.study_id WHERE s.name = 'robot-stalled'")
    # A stall can also leave a leg behind long enough for a following-error stop (as on a loaded host):
    # such a trial fails, with that reason, and the next one runs.
    for state, reason, _ in rows[:-1]:
        assert state == "failed" and "following error" in reason, (state, reason)
    state, reason, late = rows[-1]
    print(f"stalled emulator: {state}, late feedback {late}, reason: {reason}")
    assert state == "completed" and late is not None and late > 0.05, (state, late, reason)
    assert reason.startswith("timing degraded: "), reason
    events = cluster.cli_json("events", "robot-stalled")["events"]
    assert any(e["kind"] == "timing_degraded" for e in events), events
    assert "falling behind real time" in cluster.log("emulator-stalled"), "the emulator did not say it fell behind"


if __name__ == "__main__":
    run(main)
