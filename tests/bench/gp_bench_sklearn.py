#!/usr/bin/python3
"""The scikit-learn anchor of gp_bench: one from-scratch Gaussian-process posterior over a grid.

gp_bench writes, for one configuration, PREFIX.json ({"d", "M", "n", "length_scales", "signal_variance",
"noise_variance"}), PREFIX.grid (M x d float64, row-major) and PREFIX.obs (n x (d + 1) float64: the observed
grid rows and their values). This fits GaussianProcessRegressor with that kernel fixed (signal_variance *
Matern(nu=2.5, length_scales), noise as alpha, no optimiser) and predicts the mean and standard deviation of
f at every arm, as the ucl optimiser's posterior holds them, timing fit plus predict (best of --repeats)
with one BLAS thread. Prints JSON: {"fit_predict_s", "repeats", "sklearn", "mean_at_argmax_ucl"...}.
"""
import argparse
import json
import os
import sys
import time

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

import numpy as np  # noqa: E402
import sklearn  # noqa: E402
from sklearn.gaussian_process import GaussianProcessRegressor  # noqa: E402
from sklearn.gaussian_process.kernels import ConstantKernel, Matern  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("prefix", help="the files gp_bench wrote: PREFIX.json, PREFIX.grid, PREFIX.obs")
    parser.add_argument("--repeats", type=int, default=3, help="timed fit+predict runs (the best is printed)")
    args = parser.parse_args()
    with open(args.prefix + ".json") as f:
        config = json.load(f)
    d, m, n = config["d"], config["M"], config["n"]
    grid = np.fromfile(args.prefix + ".grid", dtype=np.float64).reshape(m, d)
    observed = np.fromfile(args.prefix + ".obs", dtype=np.float64).reshape(n, d + 1)
    x, y = observed[:, :d], observed[:, d]
    kernel = ConstantKernel(config["signal_variance"], "fixed") * Matern(
        length_scale=np.array(config["length_scales"]), length_scale_bounds="fixed", nu=2.5)
    best = float("inf")
    for _ in range(max(1, args.repeats)):
        start = time.perf_counter()
        model = GaussianProcessRegressor(kernel=kernel, alpha=config["noise_variance"], optimizer=None,
                                         normalize_y=False, copy_X_train=False)
        model.fit(x, y)
        mean, sd = model.predict(grid, return_std=True)
        best = min(best, time.perf_counter() - start)
    json.dump({"fit_predict_s": best, "repeats": args.repeats, "sklearn": sklearn.__version__,
               "mean": [float(mean.min()), float(mean.max())], "sd": [float(sd.min()), float(sd.max())]},
              sys.stdout)
    print()


if __name__ == "__main__":
    main()
