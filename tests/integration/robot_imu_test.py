"""A study without motion capture, end to end over the ROS 2 topics: `gaitopt-sim emulate` publishes the
emulated QRHex's on-board IMU (sensor_msgs/Imu, consumer-grade noise) and its own pose estimate
(nav_msgs/Odometry), and gaitopt-robot with imu.backend ros2-imu and mocap.backend ros2-odometry completes
a study whose cost.height_source is imu. Each stored trial says so, holds no heights, and holds the IMU's
world-vertical acceleration at 500 Hz on the trial's clock. The IMU sits 12 cm ahead of and 3 cm above the
body centre, and the robot's imu.lever_arm_m moves its readings there: filtered with a triangle of half-width h it
is the second difference (z(t+h) - 2 z(t) + z(t-h)) / h^2 of the emulator's noise-free record of the
body height, which checks the rotation, the gravity removal and the time base at once. Each trial's speed
source is odometry. Then the same robot with no pose source at all (mocap.backend none), in operator mode
with trace.speed_source operator: the IMU's attitude gives the safety limits, the agent says when to mark
the floor, the operator accepts the trial and types the distance between the marks, and the trial is stored
with the IMU's acceleration, no track, and the speed that distance over duration - settle_s (speed source
operator); its trace and plot show what it has."""

import math
import os
import re
import signal
import struct
import subprocess
import time

from emulator_record import column_at, load_record, robot_study, write_robot_config
from harness import run

BUDGET = 2
DURATION_S = 4.0
IMU_RATE_HZ = 500
H_S = 0.04  # the triangle's half-width
IMU_POSITION = (0.12, 0.03)  # the emulator's IMU: 12 cm ahead of and 3 cm above the body centre


def height_at(record, times, t_unix):
    return column_at(record, times, t_unix, 2)


def main(cluster):
    cluster.start_server()
    study = robot_study("imu-robot", BUDGET, DURATION_S)
    study["cost"]["height_source"] = "imu"
    cluster.create_study(study)
    record_path = os.path.join(cluster.dir, "emulator-record.csv")
    emulator = cluster._spawn("emulator", [cluster.binary("sim-agent/gaitopt-sim"), "emulate", "--record", record_path,
                                           "--seed", "7", "--mocap-message", "odometry", "--pose-topic", "odom",
                                           "--imu-topic", "imu/data", "--imu-rate-hz", str(IMU_RATE_HZ),
                                           "--imu-position", f"{IMU_POSITION[0]},{IMU_POSITION[1]}"])
    lever_arm = [-IMU_POSITION[0], 0.0, -IMU_POSITION[1]]  # from the IMU to the body centre, in the IMU's frame
    config = write_robot_config(cluster, "robot-imu.json", {"backend": "ros2-odometry", "topic": "odom"},
                                change=lambda c: c.update({"imu": {"backend": "ros2-imu", "topic": "imu/data",
                                                                   "rate_hz": IMU_RATE_HZ, "lever_arm_m": lever_arm}}))
    robot = cluster._spawn("robot", [cluster.binary("robot-agent/gaitopt-robot"), "--study", "imu-robot", "--config",
                                     config, "--auto", "--agent-id", "robot-imu", "--outbox",
                                     cluster.outbox_path("robot-imu")])
    cluster.wait_for(lambda: cluster.study_progress("imu-robot")["completed"] == BUDGET, 150,
                     f"{BUDGET} completed trials (robot log: {cluster.dir}/robot.log)")
    assert robot.wait(timeout=30) == 0, "gaitopt-robot did not exit cleanly when the study completed"
    cluster.kill(emulator, signal.SIGTERM)
    assert emulator.returncode == 0, "the emulator did not stop cleanly"
    log = cluster.log("robot")
    for check in ("imu.topic", "imu.orientation", "imu.rate", "imu.stamps", "imu.angular_velocity"):
        assert f"check {check} ok" in log, f"the health check did not pass {check}:\n{log[-3000:]}"

    starts = {int(m.group(1)): float(m.group(2)) for m in re.finditer(r"trial (\d+): gait started at ([0-9.]+)", log)}
    record = load_record(record_path)
    times = [row[0] for row in record]
    rows = cluster.query("SELECT t.id, t.height_source, t.harmonic_score, t.speed_mps, length(tr.z_m), tr.samples, "
                         "it.samples, it.sample_rate_hz, it.t_s, it.accel_z_mps2 FROM trials t "
                         "JOIN traces tr ON tr.trial_id = t.id JOIN imu_traces it ON it.trial_id = t.id "
                         "JOIN studies s ON s.id = t.study_id WHERE s.name = 'imu-robot' AND t.state = 'completed'")
    assert len(rows) == BUDGET, rows
    for trial_id, source, score, speed, z_bytes, samples, n, rate, t_blob, a_blob in rows:
        assert source == "imu" and z_bytes == 0 and samples == round(DURATION_S * 100), (trial_id, source, z_bytes, samples)
        assert n == round(DURATION_S * IMU_RATE_HZ) and rate == IMU_RATE_HZ, f"trial {trial_id}: {n} samples at {rate} Hz"
        assert math.isfinite(score) and score > 1.0 and speed >= 0.0, (trial_id, score, speed)
        t = struct.unpack(f"<{n}d", t_blob)
        a = struct.unpack(f"<{n}d", a_blob)
        start = starts[trial_id]
        half = round(H_S * IMU_RATE_HZ)
        dt = 1.0 / IMU_RATE_HZ
        errors, truths = [], []
        for k in range(half, n - half, 5):
            filtered = sum((1.0 - abs(j) / half) * a[k + j] for j in range(-half + 1, half)) * dt / H_S
            z = [height_at(record, times, start + t[k] + s) for s in (-H_S, 0.0, H_S)]
            second = (z[0] - 2.0 * z[1] + z[2]) / (H_S * H_S)
            errors.append(filtered - second)
            truths.append(second)
        rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v))
        print(f"trial {trial_id}: IMU vertical acceleration (triangle h = {H_S} s) against the record's second "
              f"difference: rms {rms(truths):.3f} m/s^2, error rms {rms(errors):.3f} m/s^2 "
              f"({100 * rms(errors) / rms(truths):.1f}%); S {score:.3f}, speed {speed:.3f} m/s")
        assert rms(truths) > 0.5, f"trial {trial_id}: the body barely accelerated ({rms(truths)} m/s^2 rms)"
        # 5.5-6.1 % measured with the IMU 12 cm off the centre (4.8-5.4 % with it at the centre); 133-151 %
        # with the same readings and no lever arm.
        assert rms(errors) < 0.1 * rms(truths), f"trial {trial_id}: the stored acceleration is not the body's"
    listed = cluster.cli_json("trials", "imu-robot")
    assert all(t["height_source"] == "imu" for t in listed["trials"] if t["state"] == "completed"), listed
    speed_sources = cluster.query("SELECT DISTINCT t.speed_source FROM trials t JOIN studies s ON s.id = t.study_id "
                                  "WHERE s.name = 'imu-robot' AND t.state = 'completed'")
    assert speed_sources == [("odometry",)], speed_sources

    run_operator_trial(cluster, emulator_args=["--seed", "8", "--mocap-message", "odometry", "--pose-topic", "odom",
                                               "--imu-topic", "imu/data", "--imu-rate-hz", str(IMU_RATE_HZ)])
    assert cluster.query("PRAGMA integrity_check")[0][0] == "ok"


PROMPTS = [("[Enter] run, s skip, q quit: ", "\n"), ("[Enter] accept, r <reason> reject: ", "\n"),
           ("distance between the start and end marks, m: ", "1.5\n")]


def run_operator_trial(cluster, emulator_args):
    """One trial of a robot without motion capture in operator mode, whose speed the operator measures."""
    study = robot_study("imu-floor", 1, DURATION_S)
    study["cost"]["height_source"] = "imu"
    cluster.create_study(study)
    emulator = cluster._spawn("emulator-floor", [cluster.binary("sim-agent/gaitopt-sim"), "emulate", *emulator_args])
    config = write_robot_config(cluster, "robot-floor.json", {"backend": "none"},
                                change=lambda c: (c.update({"imu": {"backend": "ros2-imu", "topic": "imu/data",
                                                                    "rate_hz": IMU_RATE_HZ}}),
                                                  c["trace"].update({"speed_source": "operator"})))
    argv = [cluster.binary("robot-agent/gaitopt-robot"), "--study", "imu-floor", "--config", config, "--agent-id",
            "robot-floor", "--outbox", cluster.outbox_path("robot-floor")]
    # --auto is refused: nobody would measure the distance.
    refused = subprocess.run(argv + ["--auto"], capture_output=True, text=True, env=cluster.env, timeout=30)
    assert refused.returncode == 2 and "trace.speed_source is operator" in refused.stderr, refused.stderr
    log_path = os.path.join(cluster.dir, "robot-floor.log")
    with open(log_path, "ab") as log:
        robot = subprocess.Popen(argv, env=cluster.env, stdin=subprocess.PIPE, stdout=log, stderr=subprocess.STDOUT,
                                 cwd=cluster.dir)
    robot.label = "robot-floor"
    cluster.processes.append(robot)
    # The operator answers each prompt as it appears.
    answered = {prompt: 0 for prompt, _ in PROMPTS}
    deadline = time.time() + 120
    while robot.poll() is None and time.time() < deadline:
        text = open(log_path, errors="replace").read()
        for prompt, answer in PROMPTS:
            if text.count(prompt) > answered[prompt]:
                answered[prompt] += 1
                robot.stdin.write(answer.encode())
                robot.stdin.flush()
        if cluster.study_progress("imu-floor")["completed"] == 1:
            break
        time.sleep(0.1)
    assert cluster.study_progress("imu-floor")["completed"] == 1, f"no completed operator trial: {log_path}"
    robot.stdin.close()
    assert robot.wait(timeout=30) == 0, "gaitopt-robot did not exit cleanly when the study completed"
    # The same robot on a study scored from motion capture: it hands the trial back unrun and leaves.
    cluster.create_study(robot_study("mocap-floor", 1, DURATION_S))
    wrong = subprocess.run([a if a != "imu-floor" else "mocap-floor" for a in argv], stdin=subprocess.DEVNULL,
                           capture_output=True, text=True, env=cluster.env, timeout=90, cwd=cluster.dir)
    assert wrong.returncode == 1 and "this robot has no motion capture (mocap.backend none" in wrong.stderr, \
        wrong.stderr[-3000:]
    (state, reason), = cluster.query("SELECT t.state, t.reason FROM trials t JOIN studies s ON s.id = t.study_id "
                                     "WHERE s.name = 'mocap-floor'")
    assert state == "abandoned" and "cannot run the study's trials" in reason, (state, reason)
    cluster.kill(emulator, signal.SIGTERM)
    log = cluster.log("robot-floor")
    assert log.count("MARK the floor under the body centre now") >= 2, log[-3000:]
    (source, distance, speed, settle_s), = cluster.query(
        "SELECT t.speed_source, t.operator_distance_m, t.speed_mps, json_extract(s.config_json, '$.trial.settle_s') "
        "FROM trials t JOIN studies s ON s.id = t.study_id WHERE s.name = 'imu-floor' AND t.state = 'completed'")
    print(f"operator trial: speed source {source}, distance {distance} m, speed {speed:.4f} m/s")
    assert source == "operator" and distance == 1.5, (source, distance)
    assert abs(speed - 1.5 / (DURATION_S - settle_s)) < 1e-12, (speed, settle_s)
    assert "check mocap.topic ok: none configured" in log, log[-3000:]
    assert "standing (IMU) at pitch" in log, log[-3000:]
    (trial_id, samples, x_bytes, z_bytes, imu_samples), = cluster.query(
        "SELECT t.id, tr.samples, length(tr.x_m), length(tr.z_m), it.samples FROM trials t "
        "JOIN traces tr ON tr.trial_id = t.id JOIN imu_traces it ON it.trial_id = t.id "
        "JOIN studies s ON s.id = t.study_id WHERE s.name = 'imu-floor' AND t.state = 'completed'")
    assert samples == round(DURATION_S * 100) and x_bytes == 0 and z_bytes == 0, (samples, x_bytes, z_bytes)
    assert imu_samples == round(DURATION_S * IMU_RATE_HZ), imu_samples
    csv = cluster.cli("trace", str(trial_id)).stdout.splitlines()
    assert csv[0] == "t_s,z_m,x_m,y_m" and csv[2] == "0.01,,,", csv[:3]
    svg = os.path.join(cluster.dir, "blind-trace.svg")
    cluster.cli("plot", "trace", str(trial_id), "-o", svg)
    assert "vertical acceleration, IMU" in open(svg).read()


if __name__ == "__main__":
    run(main)
