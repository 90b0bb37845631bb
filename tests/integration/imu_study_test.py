"""A study scored from an IMU (cost.height_source "imu"): simulation agents run with --imu-rate 500 report
each trial as a robot without motion capture does (the planar track, no heights, and a simulated
on-board IMU's vertical acceleration). The server scores S from the acceleration, stores it with the
trial and its source, and the command line shows both. A motion-capture agent hands its first trial back
unrun and leaves the study, naming the source it lacks (the server's refusal of a result from the other
source is SchedulerTest.AStudyRefusesATrialWhoseHeightSourceIsNotItsOwn)."""

import math
import os

from harness import run, study_file


def main(cluster):
    cluster.start_server()
    study = study_file("imu", budget=4, duration_s=10.0, grace_s=5.0)
    study["cost"]["height_source"] = "imu"
    cluster.create_study(study)

    # A motion-capture agent first: it learns the study's source from its first assignment, hands the trial
    # back unrun and leaves.
    mocap = cluster.start_sim("imu", "sim-mocap")
    assert mocap.wait(timeout=60) == 1, "a motion-capture agent stayed on an IMU study"
    log = cluster.log("sim-mocap")
    assert "the study scores S from an IMU (cost.height_source imu): run gaitopt-sim with --imu-rate" in log, log[-2000:]
    states = cluster.query("SELECT t.state, t.reason FROM trials t JOIN studies s ON s.id = t.study_id WHERE s.name = 'imu'")
    assert len(states) == 1 and states[0][0] == "abandoned" and "cannot run the study's trials" in states[0][1], states
    assert cluster.study_progress("imu")["completed"] == 0

    sims = [cluster.start_sim("imu", f"sim-imu-{n}", extra=["--imu-rate", "500"]) for n in (1, 2)]
    cluster.wait_for(lambda: cluster.study_progress("imu")["completed"] == 4, 120, "4 completed trials")
    for sim in sims:
        assert sim.wait(timeout=30) == 0, "an IMU agent did not exit cleanly when the study completed"

    rows = cluster.query("SELECT t.id, t.cost, t.harmonic_score, t.speed_mps, t.height_source, tr.samples, "
                         "length(tr.z_m), it.samples, it.sample_rate_hz FROM trials t JOIN traces tr ON tr.trial_id = t.id "
                         "JOIN imu_traces it ON it.trial_id = t.id WHERE t.state = 'completed'")
    assert len(rows) == 4, f"expected 4 completed IMU trials, found {len(rows)}"
    for trial_id, cost, score, speed, source, samples, z_bytes, imu_samples, imu_rate in rows:
        assert source == "imu", f"trial {trial_id} is stored as {source}"
        assert math.isfinite(cost) and score > 1.0 and speed >= 0.0, f"trial {trial_id}: {cost} {score} {speed}"
        assert samples == 1000 and z_bytes == 0, f"trial {trial_id}: {samples} track samples, {z_bytes} bytes of heights"
        assert imu_samples == 5000 and imu_rate == 500, f"trial {trial_id}: {imu_samples} IMU samples at {imu_rate} Hz"

    listed = cluster.cli_json("trials", "imu")
    completed = [t for t in listed["trials"] if t["state"] == "completed"]
    assert len(completed) == 4 and all(t["height_source"] == "imu" for t in completed), completed
    first = rows[0][0]
    trace = cluster.cli_json("trace", str(first))
    assert trace["trace"]["z_m"] == [] and len(trace["imu"]["accel_z_mps2"]) == 5000
    csv = cluster.cli("trace", str(first), "--imu").stdout.splitlines()
    assert csv[0] == "t_s,accel_z_mps2" and len(csv) == 5001, csv[:2]
    track = cluster.cli("trace", str(first)).stdout.splitlines()
    assert track[0] == "t_s,z_m,x_m,y_m" and track[1].split(",")[1] == "", track[:2]
    svg = os.path.join(cluster.dir, "fft.svg")
    cluster.cli("plot", "fft", str(first), "-o", svg)
    assert open(svg).read().startswith("<svg") or "<svg" in open(svg).read()[:200]
    assert cluster.query("PRAGMA integrity_check")[0][0] == "ok"


if __name__ == "__main__":
    run(main)
