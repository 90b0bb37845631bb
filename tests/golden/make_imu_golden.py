#!/usr/bin/python3
"""Golden vectors for gait/imu.cc and the IMU height spectrum of gait/cost.cc (SpectrumOfAcceleration).

Two independent references:
  - rotation: the world-frame vertical acceleration a_z = (R(q) f)_z - g of an accelerometer reading f
    (body frame) at orientation q, with scipy.spatial.transform.Rotation (quaternions in scipy's
    (x, y, z, w) order, normalised by scipy), for random and unnormalised orientations;
  - spectrum: S of eq. 2 computed from an acceleration trace in the frequency domain, written straight
    from the definition with numpy: Z_k = |rfft(a - mean a)|_k / (2 pi k fs / n)^2 for k >= 1, Z_0 = 0,
    over the samples with t >= settle_s; S = sum over harmonics n = 1..N (stopping once n w + f > fs / 2)
    of max(Z) / mean(Z) over the bins in [n w - f, n w + f].
  - lever arm: the specific force at a point P rigidly attached to the IMU, from the IMU's own reading,
    angular velocity and angular acceleration (gait/imu.h SpecificForceAt). The reference does not use the
    rigid-body formula: a body with a known centre track and a time-varying rotation vector carries an IMU
    at one body point, in a mount attitude of its own, and P at another; each point's acceleration, the
    IMU frame's angular velocity (the axial vector of R^T dR/dt) and its derivative are 4th-order central
    differences (step 1 ms) of the positions and rotations scipy gives.
The spectrum cases are synthetic gaits whose height is a sum of harmonics, and whose acceleration is its
exact second derivative, alone ("clean": every harmonic on an FFT bin, so Z is known: A_n n_samples / 2
at the harmonics' bins, 0 elsewhere) or with a consumer-grade IMU's white noise, a constant bias and a
random-walk bias. Each case also records S of the true height (the motion-capture cost's S).

Writes tests/golden/imu_golden.json; with --check it writes nothing and fails when the committed file
differs (ctest runs this). Run with Debian's interpreter: /usr/bin/python3 tests/golden/make_imu_golden.py
"""

import json
import pathlib
import sys

import numpy as np
from scipy.spatial.transform import Rotation

SEED = 20261222
GRAVITY = 9.80665
OUTPUT = pathlib.Path(__file__).resolve().parent / "imu_golden.json"


def rotation_cases(rng):
    cases = []
    rotations = Rotation.random(12, random_state=np.random.RandomState(SEED % 2**32))
    for i, rotation in enumerate(rotations):
        x, y, z, w = rotation.as_quat()
        scale = 1.0 if i % 3 else 2.5  # every third one unnormalised: the code must normalise
        f = rng.normal(0.0, 4.0, 3) + np.array([0.0, 0.0, GRAVITY])
        cases.append({"q": [w * scale, x * scale, y * scale, z * scale], "f": f.tolist(),
                      "a_z": float(rotation.apply(f)[2] - GRAVITY)})
    # Level and at rest: the accelerometer reads +g, the body does not accelerate.
    cases.append({"q": [1.0, 0.0, 0.0, 0.0], "f": [0.0, 0.0, GRAVITY], "a_z": 0.0})
    # Upside down (180 degrees about x), at rest: it reads -g in its own frame.
    cases.append({"q": [0.0, 1.0, 0.0, 0.0], "f": [0.0, 0.0, -GRAVITY], "a_z": 0.0})
    return cases


def central_difference(function, t, h=1e-3):
    """4th-order central difference of function (array-valued) at t."""
    return (function(t - 2 * h) - 8 * function(t - h) + 8 * function(t + h) - function(t + 2 * h)) / (12 * h)


def lever_arm_cases(rng):
    cases = []
    for _ in range(6):
        amplitude = rng.uniform(0.1, 0.6, 3)
        rate = rng.uniform(2.0, 25.0, 3)
        phase = rng.uniform(0.0, 2 * np.pi, 3)
        bob = rng.uniform(0.005, 0.04)
        bob_rate = rng.uniform(5.0, 25.0)
        mount = Rotation.from_rotvec(rng.normal(0.0, 1.0, 3))  # IMU frame to body frame
        imu_at = rng.uniform(-0.2, 0.2, 3)  # body frame, from the body's origin
        point_at = rng.uniform(-0.2, 0.2, 3)
        body = lambda t: Rotation.from_rotvec(amplitude * np.sin(rate * t + phase))  # body to world
        imu_frame = lambda t: body(t) * mount  # IMU frame to world
        centre = lambda t: np.array([0.4 * t + 0.02 * np.sin(7 * t), 0.01 * np.cos(3 * t),
                                     0.15 + bob * np.sin(bob_rate * t)])
        position = lambda at: (lambda t: centre(t) + body(t).apply(at))
        acceleration = lambda at, t: central_difference(lambda s: central_difference(position(at), s), t)
        omega = lambda t: (lambda r, dr: np.array([(r.T @ dr)[2, 1], (r.T @ dr)[0, 2], (r.T @ dr)[1, 0]]))(
            imu_frame(t).as_matrix(), central_difference(lambda s: imu_frame(s).as_matrix(), t))
        t = rng.uniform(0.0, 5.0)
        r_imu = imu_frame(t)
        gravity = np.array([0.0, 0.0, GRAVITY])
        f_imu = r_imu.inv().apply(acceleration(imu_at, t) + gravity)
        a_point = acceleration(point_at, t)
        x, y, z, w = r_imu.as_quat()
        cases.append({"q": [w, x, y, z], "f": f_imu.tolist(), "omega": omega(t).tolist(),
                      "alpha": central_difference(omega, t).tolist(),
                      "lever_arm": mount.inv().apply(point_at - imu_at).tolist(),
                      "f_point": r_imu.inv().apply(a_point + gravity).tolist(), "a_z_point": float(a_point[2])})
    return cases


def windows_score(magnitude, n, fs, frequency_hz, settings):
    bin_hz = np.arange(magnitude.size) * fs / n
    contributions = []
    for harmonic in range(1, settings["harmonics"] + 1):
        low = harmonic * frequency_hz - settings["window_hz"]
        high = harmonic * frequency_hz + settings["window_hz"]
        if high > fs / 2:
            break
        nearest_edge = np.minimum(np.abs(bin_hz - low), np.abs(bin_hz - high)).min()
        if nearest_edge < 1e-6 * fs / n:
            raise ValueError(f"harmonic {harmonic}: a bin sits on a window edge; change the case")
        window = magnitude[(bin_hz >= low) & (bin_hz <= high)]
        contributions.append(1.0 if not window.any() else float(window.max() / window.mean()))
    return contributions


def spectrum_reference(t, a, z, fs, frequency_hz, settings):
    first = int(np.flatnonzero(t >= settings["settle_s"])[0])
    settled = a[first:]
    n = settled.size
    magnitude = np.abs(np.fft.rfft(settled - settled.mean()))
    omega = 2 * np.pi * np.arange(magnitude.size) * fs / n
    magnitude[0] = 0.0
    magnitude[1:] /= omega[1:] ** 2
    contributions = windows_score(magnitude, n, fs, frequency_hz, settings)
    height = z[first:]
    height_magnitude = np.abs(np.fft.rfft(height - height.mean()))
    return {
        "harmonic_score": float(np.sum(contributions)),
        "contributions": contributions,
        "height_harmonic_score": float(np.sum(windows_score(height_magnitude, n, fs, frequency_hz, settings))),
        "settled": n,
    }


def spectrum_case(name, description, rng, fs, count, frequency_hz, amplitudes, settings, noise=None):
    t = np.arange(count) / fs
    z = np.full(t.shape, 0.12)
    a = np.zeros(t.shape)
    for n, amplitude in enumerate(amplitudes, start=1):
        omega = 2 * np.pi * n * frequency_hz
        phase = rng.uniform(0, 2 * np.pi)
        z += amplitude * np.sin(omega * t + phase)
        a -= amplitude * omega**2 * np.sin(omega * t + phase)
    if noise:
        # White noise (density * sqrt(fs)), a constant bias and a random-walk bias.
        a = a + rng.normal(0.0, noise["density"] * np.sqrt(fs), t.shape) + noise["bias"]
        a = a + np.cumsum(rng.normal(0.0, noise["random_walk"] / np.sqrt(fs), t.shape))
    settings = {**{"alpha": 0.5, "harmonics": 10, "window_hz": 1.0, "settle_s": 2.0}, **settings}
    return {"name": name, "description": description, "sample_rate_hz": fs, "frequency_hz": frequency_hz,
            "amplitudes_m": amplitudes, "settings": settings, "t_s": t.tolist(), "accel_z": a.tolist(),
            "z_m": z.tolist(), "expected": spectrum_reference(t, a, z, fs, frequency_hz, settings)}


def spectrum_cases(rng):
    # A consumer MEMS accelerometer (e.g. a BMI088-class part): 150 ug/sqrt(Hz) white noise, a 0.02 m/s^2
    # bias left after calibration, and a bias random walk of 3e-3 m/s^2/sqrt(s).
    imu = {"density": 150e-6 * GRAVITY, "bias": 0.02, "random_walk": 3e-3}
    return [
        # 2800 samples after settle at 100 Hz: bin 1/28 Hz, so 2.5 Hz and its harmonics are bins 70 k.
        spectrum_case("clean_on_bins", "noise-free, every harmonic on a bin: Z is known (only windows with a harmonic: the rest would score rounding)", rng, 100.0, 3000, 2.5,
                      [0.02, 0.008, 0.004, 0.002], {"window_hz": 0.9, "harmonics": 4}),
        spectrum_case("clean_off_bins", "noise-free 3.4 Hz bound, harmonics between bins (leakage)", rng, 200.0, 3017, 3.4,
                      [0.02, 0.01, 0.005, 0.003, 0.002], {"window_hz": 0.8}),
        spectrum_case("consumer_imu_200hz", "the same gait through a consumer IMU's noise and bias at 200 Hz", rng, 200.0,
                      3017, 3.4, [0.02, 0.01, 0.005, 0.003, 0.002], {"window_hz": 0.8}, imu),
        spectrum_case("consumer_imu_1khz", "1 kHz, 2 Hz gait, settle between samples", rng, 1000.0, 10011, 2.0,
                      [0.015, 0.006, 0.002], {"settle_s": 1.2345, "harmonics": 20, "window_hz": 0.6}, imu),
    ]


def main():
    rng = np.random.default_rng(SEED)
    golden = {"generator": "tests/golden/make_imu_golden.py", "numpy_version": np.__version__, "seed": SEED,
              "gravity": GRAVITY, "rotations": rotation_cases(rng), "spectra": spectrum_cases(rng),
              "lever_arms": lever_arm_cases(rng)}
    text = json.dumps(golden, indent=1) + "\n"
    if "--check" in sys.argv[1:]:
        committed = OUTPUT.read_text() if OUTPUT.exists() else ""
        strip = lambda doc: {k: v for k, v in json.loads(doc).items() if k != "numpy_version"} if doc else None
        if strip(committed) != strip(text):
            sys.exit(f"{OUTPUT} differs from what {pathlib.Path(__file__).name} makes; rerun it and commit")
        print(f"{OUTPUT.name} matches its generator")
        return
    OUTPUT.write_text(text)
    for case in golden["spectra"]:
        e = case["expected"]
        print(f"{case['name']:20s} S(imu)={e['harmonic_score']:.6f} S(height)={e['height_harmonic_score']:.6f}")


if __name__ == "__main__":
    main()
