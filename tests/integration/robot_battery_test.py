"""Battery energy end to end over the ROS 2 topics: `gaitopt-sim emulate` publishes sensor_msgs/BatteryState
for the model's motors (a pack behind an internal resistance), gaitopt-robot with energy.backend
ros2-battery integrates -voltage * current over each gait, and the server stores that as the trial's
energy_j with energy_source "battery". It matches the motor energy the emulator's record books over the
same window. A robot whose battery topic nobody publishes fails its health check by name."""

import os
import signal

from emulator_record import column_at, load_record, robot_study, write_robot_config
from harness import run

BUDGET = 2
DURATION_S = 4.0


def energy_at(record, times, t_unix):
    return column_at(record, times, t_unix, 4)


def main(cluster):
    cluster.start_server()
    cluster.create_study(robot_study("battery", BUDGET, DURATION_S))
    record_path = os.path.join(cluster.dir, "emulator-record.csv")
    emulator = cluster._spawn("emulator", [cluster.binary("sim-agent/gaitopt-sim"), "emulate", "--record", record_path,
                                           "--battery-topic", "power/battery", "--battery-rate-hz", "50"])
    config = write_robot_config(cluster, "robot-battery.json", change=lambda c: c.update(
        {"energy": {"backend": "ros2-battery", "topic": "power/battery", "rate_hz": 50}}))
    robot = cluster._spawn("robot", [cluster.binary("robot-agent/gaitopt-robot"), "--study", "battery", "--config",
                                     config, "--auto", "--agent-id", "robot-battery", "--outbox",
                                     cluster.outbox_path("robot-battery")])
    cluster.wait_for(lambda: cluster.study_progress("battery")["completed"] == BUDGET, 150, f"{BUDGET} completed trials")
    assert robot.wait(timeout=30) == 0, "gaitopt-robot did not exit cleanly when the study completed"
    log = cluster.log("robot")
    assert "check battery.topic ok: rt/power/battery" in log and "check battery.rate ok" in log, log[-3000:]

    # The same config against a topic nobody publishes: the check names it, and no trial runs.
    ghost = write_robot_config(cluster, "robot-ghost-battery.json", change=lambda c: c.update(
        {"energy": {"backend": "ros2-battery", "topic": "power/ghost", "rate_hz": 50}}))
    checked = cluster._spawn("check", [cluster.binary("robot-agent/gaitopt-robot"), "--check", "--config", ghost])
    assert checked.wait(timeout=60) == 1, "--check passed without the battery topic"
    assert "check battery.topic FAILED: rt/power/ghost: no publisher matched" in cluster.log("check")
    cluster.kill(emulator, signal.SIGTERM)

    starts = {}
    for line in log.splitlines():
        if ": gait started at " in line:
            trial = int(line.split("trial ")[1].split(":")[0])
            starts[trial] = float(line.rsplit(" at ", 1)[1].split()[0])
    record = load_record(record_path)
    times = [row[0] for row in record]
    rows = cluster.query("SELECT t.id, t.energy_j, t.energy_source, t.specific_resistance FROM trials t "
                         "JOIN studies s ON s.id = t.study_id WHERE s.name = 'battery' AND t.state = 'completed'")
    assert len(rows) == BUDGET, rows
    for trial_id, energy_j, source, specific_resistance in rows:
        start = starts[trial_id]
        booked = energy_at(record, times, start + DURATION_S) - energy_at(record, times, start)
        print(f"trial {trial_id}: battery energy {energy_j:.3f} J, the model booked {booked:.3f} J over the gait; "
              f"specific resistance {specific_resistance:.3f}")
        assert source == "battery", f"trial {trial_id}: energy from '{source}'"
        assert booked > 1.0, f"trial {trial_id}: the model used {booked} J: nothing to compare"
        # Readings are the mean power of each 20 ms, stamped at its end: over 4 s the integral is off by
        # at most a reading's worth at each end of the window.
        assert abs(energy_j - booked) < 0.03 * booked, f"trial {trial_id}: {energy_j} J against {booked} J"
        assert specific_resistance is not None and specific_resistance > 0


if __name__ == "__main__":
    run(main)
