"""Trace export and plots of a real study: `gaitopt trace` gives back every stored sample exactly (JSON and
CSV), and each plot's SVG, parsed, has its title, axes and labels, and plots the stored data: the trace
plot the stored samples; the FFT plot numpy's spectrum of the settled height with the cost's windows and
their max/mean (which sum to the stored harmonic score S); the history plot every trial's stored cost
and the best so far. The same plot drawn from the database file (--db) is the same file. Unknown trials
and studies, and a trial without a trace, are refused by name."""

import json
import math
import os
import struct
import subprocess
import xml.etree.ElementTree as ET

import numpy as np

from harness import run, study_file

SVG = "{http://www.w3.org/2000/svg}"
DURATION_S = 8.0


def doubles(blob):
    return list(struct.unpack(f"<{len(blob) // 8}d", blob))


def panels(svg_path):
    root = ET.parse(svg_path).getroot()
    return root, root.findall(f".//{SVG}g[@class='panel']")


def to_data(panel, px, py):
    """A pixel of the panel back to data, by the transform its attributes state."""
    a = {k: float(panel.get(f"data-{k}")) for k in ("x-min", "x-max", "y-min", "y-max", "left", "top", "width",
                                                    "height")}
    x = a["x-min"] + (px - a["left"]) / a["width"] * (a["x-max"] - a["x-min"])
    y = a["y-max"] - (py - a["top"]) / a["height"] * (a["y-max"] - a["y-min"])
    return x, y


def line_points(panel, name):
    [line] = [p for p in panel.iter(f"{SVG}polyline") if p.get("data-name") == name]
    return [to_data(panel, *map(float, pair.split(","))) for pair in line.get("points").split()]


def axis_texts(panel, cls):
    return [t.text for t in panel.iter(f"{SVG}text") if t.get("class") == cls]


def title(root):
    return root.find(f"{SVG}text[@class='title']").text


def check_close(got, want, scale, what):
    assert len(got) == len(want), f"{what}: {len(got)} points, stored {len(want)}"
    worst = max(abs(g - w) for g, w in zip(got, want))
    assert worst <= 1e-4 * scale, f"{what}: off the stored data by {worst} (scale {scale})"


def main(cluster):
    cluster.start_server()
    cluster.create_study(study_file("plotted", budget=4, duration_s=DURATION_S))
    agent = cluster.start_sim("plotted", "sim-1")
    cluster.wait_for(lambda: cluster.study_progress("plotted")["completed"] == 4, 60, "the study to complete")
    assert agent.wait(timeout=30) == 0
    [(first, second)] = [tuple(r[0] for r in cluster.query("SELECT id FROM trials ORDER BY id LIMIT 2"))]
    rate, n, t_blob, z_blob, x_blob, y_blob = cluster.query(
        "SELECT sample_rate_hz, samples, t_s, z_m, x_m, y_m FROM traces WHERE trial_id = ?", (first,))[0]
    stored = {"t_s": doubles(t_blob), "z_m": doubles(z_blob), "x_m": doubles(x_blob), "y_m": doubles(y_blob)}
    config = json.loads(cluster.query("SELECT config_json FROM studies WHERE name = 'plotted'")[0][0])
    settle_s, window_hz = config["trial"]["settle_s"], config["cost"]["window_hz"]

    # The agent logged each trial's cost as the server scored it, and its summary counts the outcomes.
    log = cluster.log("sim-1")
    cost = cluster.query("SELECT cost FROM trials WHERE id = ?", (first,))[0][0]
    assert f"trial {first}: accepted by the server after 1 send(s), cost {cost:.5g} (lower is better)" in log, log
    assert "4 accepted (4 completed, 0 failed, 0 aborted), 0 rejected; study complete" in log, log

    # Export: every sample exactly, as JSON and as CSV.
    exported = cluster.cli_json("trace", str(first))
    assert exported["study"] == "plotted" and exported["trial"]["id"] == first
    assert exported["trace"]["samples"] == n and exported["trace"]["sample_rate_hz"] == rate
    for key, values in stored.items():
        assert exported["trace"][key] == values, f"trace --json {key} differs from what is stored"
    assert "timing_jitter_s" in exported["trial"], "the trial's control-loop jitter is not exported"
    csv = cluster.cli("trace", str(first), "--csv").stdout.splitlines()
    assert csv[0] == "t_s,z_m,x_m,y_m" and len(csv) == n + 1
    for i, line in enumerate(csv[1:]):
        assert [float(v) for v in line.split(",")] == [stored[k][i] for k in ("t_s", "z_m", "x_m", "y_m")], i

    # The trace plot: three panels, labelled, plotting the stored samples, the settle time marked.
    path = os.path.join(cluster.dir, "trace.svg")
    assert cluster.cli("plot", "trace", str(first), "-o", path).stdout.strip() == f"wrote {path}"
    root, found = panels(path)
    assert f"trial {first}" in title(root) and "study plotted" in title(root), title(root)
    assert len(found) == 3
    for panel, key, label in zip(found, ("z_m", "x_m", "y_m"), ("height z (m)", "forward x (m)", "lateral y (m)")):
        assert axis_texts(panel, "y-label") == [label] and axis_texts(panel, "x-label")[0].startswith("time")
        points = line_points(panel, key[0])
        check_close([p[0] for p in points], stored["t_s"], DURATION_S, f"trace plot t of {key}")
        values = stored[key]
        check_close([p[1] for p in points], values, max(values) - min(values) or 1.0, f"trace plot {key}")
        [vline] = [v for v in panel.iter(f"{SVG}line") if v.get("class") == "vline"]
        assert float(vline.get("data-x")) == settle_s

    # The FFT plot against numpy: the settled height's spectrum, and each window's max/mean.
    path = os.path.join(cluster.dir, "fft.svg")
    cluster.cli("plot", "fft", str(first), "-o", path)
    root, [panel] = panels(path)
    assert f"trial {first}" in title(root) and "spectrum" in title(root), title(root)
    assert axis_texts(panel, "x-label") == ["frequency (Hz)"] and axis_texts(panel, "y-label")[0].startswith("|Z(f)|")
    settled = np.array([z for t, z in zip(stored["t_s"], stored["z_m"]) if t >= settle_s])
    spectrum = np.abs(np.fft.rfft(settled - settled.mean()))
    freqs = np.arange(len(spectrum)) * rate / len(settled)
    points = line_points(panel, f"trial {first}")
    check_close([p[1] for p in points], list(spectrum[:len(points)]), spectrum.max(), "fft plot |Z|")
    check_close([p[0] for p in points], list(freqs[:len(points)]), freqs[len(points) - 1], "fft plot f")
    frequency = exported["gait"]["frequency_hz"]
    spans = [r for r in panel.iter(f"{SVG}rect") if r.get("class") == "span"]
    labels = axis_texts(panel, "span-label")
    assert len(spans) == len(labels) >= 1
    score = 0.0
    for k, (span, label) in enumerate(zip(spans, labels), start=1):
        low, high = k * frequency - window_hz, k * frequency + window_hz
        assert math.isclose(float(span.get("data-x0")), low) and math.isclose(float(span.get("data-x1")), high)
        inside = spectrum[(freqs >= low - 1e-12) & (freqs <= high + 1e-12)]
        ratio = inside.max() / inside.mean()
        score += ratio
        assert label.startswith(f"n={k}") and math.isclose(float(label.split()[-1]), ratio, rel_tol=5e-3), (label, ratio)
    stored_s = cluster.query("SELECT harmonic_score FROM trials WHERE id = ?", (first,))[0][0]
    assert math.isclose(score, stored_s, rel_tol=1e-9), f"windows sum to {score}, stored S is {stored_s}"
    compare = os.path.join(cluster.dir, "compare.svg")
    cluster.cli("plot", "fft", str(first), "--compare", str(second), "-o", compare)
    root, [panel] = panels(compare)
    assert {p.get("data-name") for p in panel.iter(f"{SVG}polyline")} == {f"trial {first}", f"trial {second}"}
    assert f"trials {first} and {second} of study plotted" in title(root), title(root)

    # The history plot: every stored cost at its trial number, and the best so far.
    path = os.path.join(cluster.dir, "history.svg")
    cluster.cli("plot", "history", "plotted", "-o", path)
    root, [panel] = panels(path)
    assert "study plotted" in title(root) and "lower is better" in axis_texts(panel, "y-label")[0]
    costs = cluster.query("SELECT seq, cost FROM trials t JOIN studies s ON s.id = t.study_id "
                          "WHERE s.name = 'plotted' AND t.state = 'completed' ORDER BY seq")
    markers = [m for m in panel.iter(f"{SVG}g") if m.get("class") == "marker"]
    plotted = []
    for marker in markers:
        px, py = map(float, marker.get("transform")[len("translate("):-1].split(","))
        plotted.append(to_data(panel, px, py))
    spread = max(c for _, c in costs) - min(c for _, c in costs) or 1.0
    check_close([p[0] for p in plotted], [s for s, _ in costs], len(costs), "history trial numbers")
    check_close([p[1] for p in plotted], [c for _, c in costs], spread, "history costs")
    best = [min(c for _, c in costs[:i + 1]) for i in range(len(costs))]
    steps = line_points(panel, "best so far")
    corners = [steps[0]] + steps[2::2]  # a step line: each value's corner after the first
    check_close([p[1] for p in corners], best, spread, "best so far")
    # Drawn from the database file instead of the server: the same picture.
    offline = os.path.join(cluster.dir, "history-db.svg")
    cluster.cli("plot", "history", "plotted", "-o", offline, db=True)
    assert open(offline).read() == open(path).read(), "the --db plot differs from the server's"
    # Without -o the file is named after what it shows.
    assert cluster.cli("plot", "fft", str(first)).stdout.strip() == f"wrote trial-{first}-fft.svg"
    assert os.path.exists(os.path.join(cluster.dir, f"trial-{first}-fft.svg"))

    # The regret plot draws what `regret` computes.
    path = os.path.join(cluster.dir, "regret.svg")
    cluster.cli("plot", "regret", "plotted", "-o", path)
    regret = cluster.cli_json("regret", "plotted")
    root, found = panels(path)
    assert "Regret of study plotted" in title(root) and len(found) == 2
    for panel, key in zip(found, ("regret", "cumulative_regret")):
        values = [t[key] for t in regret["trials"]]
        points = line_points(panel, next(p.get("data-name") for p in panel.iter(f"{SVG}polyline")))
        check_close([p[1] for p in points], values, max(values) - min(values) or 1.0, f"regret plot {key}")
    # Parallel coordinates: a line per completed trial, each parameter scaled to its bounds.
    path = os.path.join(cluster.dir, "parallel.svg")
    cluster.cli("plot", "parallel", "plotted", "-o", path)
    root, [panel] = panels(path)
    trials = {t["id"]: t for t in cluster.cli_json("trials", "plotted")["trials"]}
    lines = list(panel.iter(f"{SVG}polyline"))
    assert len(lines) == 4
    for line in lines:
        trial = trials[int(line.get("data-name").split()[1])]
        points = [to_data(panel, *map(float, pair.split(","))) for pair in line.get("points").split()]
        for (x, y), axis in zip(points, config["space"]):
            want = (trial["parameters"][axis["name"]] - axis["lower"]) / (axis["upper"] - axis["lower"])
            assert abs(y - want) < 1e-3, (trial["id"], axis["name"], y, want)
    # A ucl study's posterior: the slice through the best-mean arm is the posterior's own numbers.
    ucl = study_file("plotted-ucl", budget=3, duration_s=DURATION_S, algorithm="ucl")
    cluster.create_study(ucl)
    agent = cluster.start_sim("plotted-ucl", "sim-2")
    cluster.wait_for(lambda: cluster.study_progress("plotted-ucl")["completed"] == 3, 60, "the ucl study")
    assert agent.wait(timeout=30) == 0
    path = os.path.join(cluster.dir, "posterior.svg")
    cluster.cli("plot", "posterior", "plotted-ucl", "-o", path)
    posterior = cluster.cli_json("posterior", "plotted-ucl", "--all")
    best = posterior["best_mean"]["parameters"]
    root, found = panels(path)
    assert "Posterior of study plotted-ucl" in title(root) and len(found) == len(config["space"]) + 1
    first = config["space"][0]["name"]
    others = [a["name"] for a in config["space"][1:]]
    along = sorted((a for a in posterior["arms"] if all(a["parameters"][o] == best[o] for o in others)),
                   key=lambda a: a["parameters"][first])
    points = line_points(found[0], "mean cost")
    costs = [a["mean_cost"] for a in along]
    check_close([p[1] for p in points], costs, max(costs) - min(costs) or 1.0, "posterior slice")
    cells = [c for c in found[-1].iter(f"{SVG}rect") if c.get("class") == "cell"]
    assert len(cells) == config["space"][0]["steps"] * config["space"][1]["steps"], len(cells)

    # Refusals name the problem.
    for args, expect in ((("trace", "99999"), "no trial 99999"), (("plot", "history", "nosuch"),
                                                                   "no study named 'nosuch'"),
                         (("plot", "fft", "99999"), "no trial 99999"),
                         (("plot", "posterior", "plotted"), "only ucl studies keep a posterior"),
                         (("plot", "posterior", "plotted-ucl", "--x", "duty", "--y", "dutty"),
                          "the study has no parameter 'dutty'")):
        result = cluster.cli(*args, check=False)
        assert result.returncode == 1 and expect in result.stderr, (args, result.returncode, result.stderr)
    cluster.create_study(study_file("pending", budget=2, duration_s=2.0))
    forger = subprocess.run([cluster.binary("tests/integration/forge_agent"), "--study", "pending", "--agent-id", "f1",
                             "--timeout", "5"], env=cluster.env, capture_output=True, text=True, timeout=120)
    issued = json.loads(forger.stdout.splitlines()[0])["trial_id"]
    result = cluster.cli("trace", str(issued), check=False)
    assert result.returncode == 1 and f"trial {issued} has no stored trace (it is issued)" in result.stderr, result.stderr


if __name__ == "__main__":
    run(main)
