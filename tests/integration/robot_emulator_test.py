"""End to end through the ROS 2 topics: gaitopt-robot --auto, configured by the example
deploy/robots/qrhex.json, drives `gaitopt-sim emulate` (the QRHex model in real time behind
ros2_control's Float64MultiArray commands, JointState feedback and a motion-capture PoseStamped) on
loopback DDS and completes the trials of a study on the server. The height trace the server stores for
each trial matches the emulator's own noise-free record of the body height within the motion-capture
noise, the planar track matches its forward motion, and the control loop's jitter is stored."""

import bisect
import json
import math
import os
import re
import signal
import struct

from harness import run, study_file

NOISE_M = 0.002  # sd of the emulator's motion-capture noise
BUDGET = 3
DURATION_S = 4.0


def robot_study():
    study = study_file("robot-e2e", budget=BUDGET, duration_s=DURATION_S)
    # Gaits the emulated motors can follow (torque-limited legs fall behind the faster clocks, which the
    # robot agent rightly stops as a following error).
    study["space"] = [
        {"name": "duty", "lower": 0.4, "upper": 0.6, "steps": 5},
        {"name": "sweep_rad", "lower": 0.6, "upper": 1.2, "steps": 4},
        {"name": "offset_rad", "lower": -0.3, "upper": 0.3, "steps": 4},
    ]
    study["gait"]["frequency_hz"] = 2.0
    return study


def doubles(blob, n):
    return struct.unpack(f"<{n}d", blob)


def load_record(path):
    rows = []
    with open(path) as f:
        next(f)  # t_s,x_m,z_m,pitch_rad
        for line in f:
            if line.strip():
                rows.append(tuple(float(v) for v in line.split(",")))
    return rows


def record_at(record, times, t_unix):
    k = bisect.bisect(times, t_unix)
    if k == 0 or k >= len(record):
        return None
    a, b = record[k - 1], record[k]
    w = (t_unix - a[0]) / (b[0] - a[0])
    return a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])


def main(cluster):
    cluster.start_server()
    cluster.create_study(robot_study())
    record_path = os.path.join(cluster.dir, "emulator-record.csv")
    emulator = cluster._spawn("emulator", [cluster.binary("sim-agent/gaitopt-sim"), "emulate", "--record", record_path,
                                           "--pose-noise-m", str(NOISE_M), "--seed", "7"])
    # The example config, with feedback timeouts that tolerate the stalls of a test host shared with builds
    # and a pitch limit for the emulated QRHex, which pitches further than a real one when it bounds.
    with open(os.path.join(cluster.srcdir, "deploy", "robots", "qrhex.json")) as f:
        robot_config = json.load(f)
    robot_config["safety"].update({"joint_timeout_s": 0.5, "mocap_timeout_s": 0.5,
                            "max_pitch_rad": 1.2})
    config = os.path.join(cluster.dir, "robot.json")
    with open(config, "w") as f:
        json.dump(robot_config, f)
    robot = cluster._spawn("robot", [cluster.binary("robot-agent/gaitopt-robot"), "--study", "robot-e2e", "--config",
                                     config, "--auto", "--agent-id", "robot-1", "--outbox",
                                     cluster.outbox_path("robot-1")])
    cluster.wait_for(lambda: cluster.study_progress("robot-e2e")["completed"] == BUDGET, 150,
                     f"{BUDGET} completed trials")
    assert robot.wait(timeout=30) == 0, "gaitopt-robot did not exit cleanly when the study completed"
    cluster.kill(emulator, signal.SIGTERM)
    assert emulator.returncode == 0, "the emulator did not stop cleanly"

    log = cluster.log("robot")
    starts = {int(m.group(1)): float(m.group(2)) for m in re.finditer(r"trial (\d+): gait started at ([0-9.]+)", log)}
    record = load_record(record_path)
    times = [row[0] for row in record]
    rows = cluster.query("SELECT t.id, t.timing_jitter_s, tr.samples, tr.sample_rate_hz, tr.t_s, tr.z_m, tr.x_m "
                         "FROM trials t JOIN traces tr ON tr.trial_id = t.id WHERE t.state = 'completed'")
    assert len(rows) == BUDGET, f"expected {BUDGET} completed trials with traces, found {len(rows)}"
    for trial_id, jitter_s, n, rate, t_blob, z_blob, x_blob in rows:
        assert n == round(DURATION_S * 100) and rate == 100, f"trial {trial_id}: {n} samples at {rate} Hz"
        assert jitter_s is not None and 0.0 < jitter_s < 0.01, f"trial {trial_id}: loop jitter {jitter_s} s"
        t, z, x = doubles(t_blob, n), doubles(z_blob, n), doubles(x_blob, n)
        start = starts[trial_id]
        truth = [record_at(record, times, start + ti) for ti in t]
        assert all(v is not None for v in truth), f"trial {trial_id}: the record does not cover the trial"
        dz = [zi - v[1] for zi, v in zip(z, truth)]
        # The track is relative to where the trial started; that origin is one noisy frame, so the
        # comparison takes out the mean offset instead of the first sample's (whose noise alone reached
        # 5.5 mm = 2.8 sigma in one run).
        offsets = [xi - v[0] for xi, v in zip(x, truth)]
        mean_offset = sum(offsets) / n
        dx = [d - mean_offset for d in offsets]
        rms_z = math.sqrt(sum(d * d for d in dz) / n)
        mean_z = sum(dz) / n
        rms_x = math.sqrt(sum(d * d for d in dx) / n)
        mean_truth = sum(v[1] for v in truth) / n
        swing = math.sqrt(sum((v[1] - mean_truth) ** 2 for v in truth) / n)
        print(f"trial {trial_id}: height error rms {1e3 * rms_z:.2f} mm, mean {1e3 * mean_z:.2f} mm; track error rms "
              f"{1e3 * rms_x:.2f} mm; body height oscillation {1e3 * swing:.2f} mm; noise {1e3 * NOISE_M:.1f} mm; "
              f"loop jitter {1e6 * jitter_s:.0f} us")
        # The body moves (so a misaligned trace would show) and the stored trace is the truth plus noise.
        assert swing > NOISE_M, f"trial {trial_id}: the body barely moved ({swing} m)"
        assert rms_z < 1.5 * NOISE_M, f"trial {trial_id}: height trace off the emulator's record by {rms_z} m rms"
        assert abs(mean_z) < 0.5 * NOISE_M, f"trial {trial_id}: height offset {mean_z} m (ground from the stand)"
        assert rms_x < 1.5 * NOISE_M, f"trial {trial_id}: planar track off the record by {rms_x} m rms"


if __name__ == "__main__":
    run(main)
