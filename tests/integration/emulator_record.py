"""What the end-to-end robot tests share: a study whose gaits the emulated motors can follow, the robot
config the tests run (the example deploy/robots/qrhex.json with a test host's tolerances), and the check
that the traces the server stored for a robot's trials are the emulator's noise-free record of the body
plus motion-capture noise."""

import bisect
import json
import math
import os
import re
import struct

from harness import study_file


def robot_study(name="robot-e2e", budget=3, duration_s=4.0):
    study = study_file(name, budget=budget, duration_s=duration_s)
    # Gaits the emulated motors can follow (torque-limited legs fall behind the faster clocks, which the
    # robot agent rightly stops as a following error).
    study["space"] = [
        {"name": "duty", "lower": 0.4, "upper": 0.6, "steps": 5},
        {"name": "sweep_rad", "lower": 0.6, "upper": 1.2, "steps": 4},
        {"name": "offset_rad", "lower": -0.3, "upper": 0.3, "steps": 4},
    ]
    study["gait"]["frequency_hz"] = 2.0
    return study


def write_robot_config(cluster, filename="robot.json", mocap=None, change=None):
    """The example config, with feedback timeouts that tolerate the stalls of a test host shared with builds
    and a pitch limit for the emulated QRHex, which pitches further than a real one when it bounds; mocap,
    when given, replaces its motion-capture section, and change(config) edits it further."""
    with open(os.path.join(cluster.srcdir, "deploy", "robots", "qrhex.json")) as f:
        config = json.load(f)
    config["safety"].update({"joint_timeout_s": 0.5, "mocap_timeout_s": 0.5, "max_pitch_rad": 1.2})
    if mocap is not None:
        config["mocap"] = mocap
    if change is not None:
        change(config)
    path = os.path.join(cluster.dir, filename)
    with open(path, "w") as f:
        json.dump(config, f)
    return path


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


def column_at(record, times, t_unix, column):
    """The record's column (1 x_m, 2 z_m, 3 pitch_rad, 4 the motor energy) at t_unix, interpolated linearly;
    fails when the record does not cover t_unix."""
    k = bisect.bisect(times, t_unix)
    assert 0 < k < len(record), f"the record does not cover {t_unix}"
    a, b = record[k - 1], record[k]
    return a[column] + (b[column] - a[column]) * (t_unix - a[0]) / (b[0] - a[0])


def record_at(record, times, t_unix):
    k = bisect.bisect(times, t_unix)
    if k == 0 or k >= len(record):
        return None
    a, b = record[k - 1], record[k]
    w = (t_unix - a[0]) / (b[0] - a[0])
    return a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])


def check_traces(cluster, study, record_path, robot_label, budget, duration_s, noise_m):
    """Asserts that each completed trial of study stored a trace at 100 Hz with its loop jitter, whose height
    and forward track match the emulator's record within the noise; returns the trials' ids."""
    log = cluster.log(robot_label)
    starts = {int(m.group(1)): float(m.group(2)) for m in re.finditer(r"trial (\d+): gait started at ([0-9.]+)", log)}
    record = load_record(record_path)
    times = [row[0] for row in record]
    rows = cluster.query("SELECT t.id, t.timing_jitter_s, tr.samples, tr.sample_rate_hz, tr.t_s, tr.z_m, tr.x_m, "
                         "t.energy_j, t.energy_source, t.late_feedback_fraction "
                         "FROM trials t JOIN traces tr ON tr.trial_id = t.id JOIN studies s ON s.id = t.study_id "
                         "WHERE t.state = 'completed' AND s.name = ?", (study,))
    assert len(rows) == budget, f"{study}: expected {budget} completed trials with traces, found {len(rows)}"
    for trial_id, jitter_s, n, rate, t_blob, z_blob, x_blob, energy_j, energy_source, late in rows:
        # The emulator's joint states carry effort and velocity: the robot measures the joints' mechanical
        # energy, labelled as such, and the share of its feedback that arrived late.
        assert energy_j is not None and energy_j > 0 and energy_source == "joint-mechanical", \
            f"trial {trial_id}: energy {energy_j} J from '{energy_source}'"
        assert late is not None and 0.0 <= late <= 1.0, f"trial {trial_id}: late feedback share {late}"
        assert n == round(duration_s * 100) and rate == 100, f"trial {trial_id}: {n} samples at {rate} Hz"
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
        print(f"{study} trial {trial_id}: height error rms {1e3 * rms_z:.2f} mm, mean {1e3 * mean_z:.2f} mm; track "
              f"error rms {1e3 * rms_x:.2f} mm; body height oscillation {1e3 * swing:.2f} mm; noise "
              f"{1e3 * noise_m:.1f} mm; loop jitter {1e6 * jitter_s:.0f} us; late feedback {100 * late:.1f}%")
        # The body moves (so a misaligned trace would show) and the stored trace is the truth plus noise.
        assert swing > noise_m, f"trial {trial_id}: the body barely moved ({swing} m)"
        assert rms_z < 1.5 * noise_m, f"trial {trial_id}: height trace off the emulator's record by {rms_z} m rms"
        assert abs(mean_z) < 0.5 * noise_m, f"trial {trial_id}: height offset {mean_z} m (ground from the stand)"
        assert rms_x < 1.5 * noise_m, f"trial {trial_id}: planar track off the record by {rms_x} m rms"
    return [row[0] for row in rows]
