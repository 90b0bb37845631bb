#!/usr/bin/python3
"""Golden vectors for gait/cost.cc (the cost of eqs. 2-4 of the paper).

Builds a handful of deterministic synthetic trial traces and scores them with an independent numpy
reference written straight from the definition:

    Z = |rfft(w * (z - mean z))| of the height samples with t_s >= settle_s, bin k at k * fs / n Hz, where w
        is 1 (taper "none") or scipy.signal.windows.hann(n, sym=False) (taper "hann")
    S = sum over harmonics n = 1..N, stopping once n*w + f > fs/2, of max(Z) / mean(Z) over the bins whose
        frequency lies in [n*w - f, n*w + f]; a window of zeros contributes 1
    mu = |(x, y)[last] - (x, y)[first settled]| / (t[last] - t[first settled])
    R = (1 - alpha) * mu + alpha * S,  C = -R

Writes tests/golden/cost_golden.json next to this script, floats at full precision (json uses repr).
Run with Debian's interpreter:  /usr/bin/python3 tests/golden/make_cost_golden.py
With --check it writes nothing and fails when the committed file differs from what it would write
(ctest runs this, so the golden data stays the script's output).
"""

import json
import pathlib
import sys

import numpy as np
from scipy.signal import windows

SEED = 20240611
OUTPUT = pathlib.Path(__file__).resolve().parent / "cost_golden.json"

# A bin frequency closer than this (as a fraction of the bin spacing) to a window edge would make the
# golden value depend on floating-point rounding of the edge, so the script refuses such a case.
EDGE_MARGIN = 1e-6


def reference_score(trace, frequency_hz, settings):
    t = np.asarray(trace["t_s"])
    z = np.asarray(trace["z_m"])
    x = np.asarray(trace["x_m"])
    y = np.asarray(trace["y_m"])
    fs = trace["sample_rate_hz"]

    first = int(np.flatnonzero(t >= settings["settle_s"])[0])
    settled = z[first:]
    n = settled.size
    taper = windows.hann(n, sym=False) if settings["taper"] == "hann" else np.ones(n)
    spectrum = np.abs(np.fft.rfft(taper * (settled - settled.mean())))
    bin_hz = np.arange(spectrum.size) * fs / n

    contributions = []
    for harmonic in range(1, settings["harmonics"] + 1):
        low = harmonic * frequency_hz - settings["window_hz"]
        high = harmonic * frequency_hz + settings["window_hz"]
        if high > fs / 2:
            break
        spacing = fs / n
        nearest_edge = np.minimum(np.abs(bin_hz - low), np.abs(bin_hz - high)).min()
        if nearest_edge < EDGE_MARGIN * spacing:
            raise ValueError(f"harmonic {harmonic}: a bin sits on a window edge; change the case")
        window = spectrum[(bin_hz >= low) & (bin_hz <= high)]
        if window.size == 0:
            raise ValueError(f"harmonic {harmonic}: no bin in the window")
        contributions.append(1.0 if not window.any() else float(window.max() / window.mean()))

    harmonic_score = float(np.sum(contributions))
    displacement = np.hypot(x[-1] - x[first], y[-1] - y[first])
    speed = float(displacement / (t[-1] - t[first]))
    reward = (1.0 - settings["alpha"]) * speed + settings["alpha"] * harmonic_score
    return {
        "harmonic_score": harmonic_score,
        "speed_mps": speed,
        "reward": float(reward),
        "cost": float(-reward),
        "harmonics_used": len(contributions),
        "contributions": contributions,
    }


def times(sample_rate_hz, count):
    return np.arange(count) / sample_rate_hz


def gait_height(t, frequency_hz, amplitudes_m, rng, noise_m, mean_m=0.12):
    """Body height of a periodic gait: a few harmonics of the driving frequency plus sensor noise."""
    z = np.full(t.shape, mean_m)
    for n, amplitude in enumerate(amplitudes_m, start=1):
        z += amplitude * np.sin(2 * np.pi * n * frequency_hz * t + rng.uniform(0, 2 * np.pi))
    return z + rng.normal(0.0, noise_m, t.shape)


def make_case(name, description, sample_rate_hz, t, z, x, y, frequency_hz, settings):
    trace = {
        "sample_rate_hz": float(sample_rate_hz),
        "t_s": t.tolist(),
        "z_m": z.tolist(),
        "x_m": x.tolist(),
        "y_m": y.tolist(),
    }
    settings = {**{"alpha": 0.5, "harmonics": 10, "window_hz": 1.0, "settle_s": 2.0, "taper": "none"}, **settings}
    return {
        "name": name,
        "description": description,
        "frequency_hz": float(frequency_hz),
        "settings": settings,
        "trace": trace,
        "expected": reference_score(trace, frequency_hz, settings),
    }


def build_cases(rng):
    cases = []

    fs, w = 100.0, 3.4
    t = times(fs, 3010)
    z = gait_height(t, w, [0.02, 0.008, 0.005, 0.003, 0.002], rng, 0.002)
    x = 0.35 * t + 0.003 * np.sin(2 * np.pi * w * t) + rng.normal(0, 5e-4, t.shape)
    y = 0.02 * t + rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("bound_3p4hz", "3.4 Hz bound with four higher harmonics and noise, paper defaults",
                           fs, t, z, x, y, w, {}))

    fs, w = 100.0, 2.0
    t = times(fs, 2011)
    z = 0.1 + rng.normal(0, 0.003, t.shape)
    x = np.cumsum(rng.normal(0, 1e-3, t.shape))
    y = np.cumsum(rng.normal(0, 1e-3, t.shape))
    cases.append(make_case("pure_noise", "height and track are noise only: no harmonic structure",
                           fs, t, z, x, y, w, {}))

    fs, w = 100.0, 2.7
    t = times(fs, 2501)  # 2301 samples after settle: an odd FFT length
    z = gait_height(t, w, [0.015, 0.006, 0.002], rng, 0.003)
    x = 0.2 * t + rng.normal(0, 5e-4, t.shape)
    y = rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("odd_length", "odd number of samples after settle",
                           fs, t, z, x, y, w, {"window_hz": 0.8}))

    fs, w = 20.0, 3.4
    t = times(fs, 803)
    z = gait_height(t, w, [0.02, 0.01], rng, 0.002)
    x = 0.3 * t + rng.normal(0, 5e-4, t.shape)
    y = -0.01 * t + rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("nyquist_fs20", "20 Hz capture: only 2 of 10 harmonic windows fit below Nyquist",
                           fs, t, z, x, y, w, {}))

    fs, w = 100.0, 2.5
    t = times(fs, 3007)
    z = gait_height(t, w, [0.01, 0.004, 0.004, 0.001], rng, 0.004)
    x = 0.15 * t + rng.normal(0, 5e-4, t.shape)
    y = 0.05 * t + rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("narrow_window_low_alpha", "alpha 0.2, window 0.4 Hz, 6 harmonics",
                           fs, t, z, x, y, w, {"alpha": 0.2, "window_hz": 0.4, "harmonics": 6}))

    fs, w = 100.0, 1.8
    t = times(fs, 2503)
    z = gait_height(t, w, [0.018, 0.009, 0.003], rng, 0.002)
    heading = 0.15 * t  # driving round a 2 m circle
    x = 2.0 * np.sin(heading) + rng.normal(0, 5e-4, t.shape)
    y = 2.0 * (1.0 - np.cos(heading)) + rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("curved_track", "turning on a 2 m circle: speed is net chord over time",
                           fs, t, z, x, y, w, {"alpha": 0.7, "window_hz": 0.5}))

    fs, w = 50.0, 1.7
    t = times(fs, 1211)
    z = gait_height(t, w, [0.02, 0.01, 0.006, 0.004, 0.002, 0.001], rng, 0.001)
    x = 0.25 * t + rng.normal(0, 5e-4, t.shape)
    y = 0.01 * np.sin(0.5 * t) + rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("no_settle_all_harmonic", "settle 0, alpha 1, 50 harmonics asked, Nyquist stops at 14",
                           fs, t, z, x, y, w, {"alpha": 1.0, "harmonics": 50, "window_hz": 0.6, "settle_s": 0.0}))

    fs, w = 120.0, 3.0
    t = times(fs, 2404)
    z = gait_height(t, w, [0.012, 0.007, 0.004, 0.002], rng, 0.003)
    x = 1.0 - 0.18 * t + rng.normal(0, 5e-4, t.shape)
    y = -0.07 * t + rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("backwards_offgrid_settle", "alpha 0 (speed only), moving backwards, settle between samples",
                           fs, t, z, x, y, w, {"alpha": 0.0, "window_hz": 0.9, "settle_s": 1.234}))

    # Hann taper: a gait whose height also drifts, so the plain FFT's end jump would fill the windows.
    fs, w = 100.0, 3.4
    t = times(fs, 3013)
    z = gait_height(t, w, [0.02, 0.008, 0.005, 0.003], rng, 0.002) + 0.004 * t
    x = 0.3 * t + rng.normal(0, 5e-4, t.shape)
    y = rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("hann_drifting_height", "Hann taper, height drifting 4 mm/s under a 3.4 Hz bound",
                           fs, t, z, x, y, w, {"taper": "hann"}))

    fs, w = 120.0, 2.7
    t = times(fs, 2417)
    z = gait_height(t, w, [0.015, 0.006, 0.002], rng, 0.003)
    x = 0.2 * t + rng.normal(0, 5e-4, t.shape)
    y = rng.normal(0, 5e-4, t.shape)
    cases.append(make_case("hann_odd_offgrid_settle", "Hann taper, odd length, settle between samples",
                           fs, t, z, x, y, w, {"taper": "hann", "window_hz": 0.75, "settle_s": 1.234}))

    return cases


def main():
    rng = np.random.default_rng(SEED)
    golden = {
        "generator": "tests/golden/make_cost_golden.py",
        "numpy_version": np.__version__,
        "seed": SEED,
        "cases": build_cases(rng),
    }
    text = json.dumps(golden, indent=1) + "\n"
    if "--check" in sys.argv[1:]:
        committed = OUTPUT.read_text() if OUTPUT.exists() else ""
        # The numpy version is recorded, not compared: the values must not depend on it.
        strip = lambda doc: {k: v for k, v in json.loads(doc).items() if k != "numpy_version"} if doc else None
        if strip(committed) != strip(text):
            sys.exit(f"{OUTPUT} differs from what {pathlib.Path(__file__).name} makes; rerun it and commit")
        print(f"{OUTPUT.name} matches its generator")
        return
    OUTPUT.write_text(text)
    for case in golden["cases"]:
        expected = case["expected"]
        print(f"{case['name']:26s} S={expected['harmonic_score']:.6f} mu={expected['speed_mps']:.6f} "
              f"used={expected['harmonics_used']} C={expected['cost']:.6f}")


if __name__ == "__main__":
    main()
