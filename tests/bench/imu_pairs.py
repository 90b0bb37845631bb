#!/usr/bin/python3
"""Pairs a compare run told the IMU's cost with one told motion capture's (same seed, same robots).

    /usr/bin/python3 tests/bench/imu_pairs.py MOCAP.json IMU.json [--method ucl] [--json OUT]

Both files are `compare --json` output from runs that differ only in --height-source. For each epoch it
takes the gait each run ended on and the motion-capture cost of its validation trials (compare's
--validation-trials, the same robot for both runs), and counts the epochs in which the IMU-driven gait is
within the noise of the capture-driven one: its mean cost at most 2 standard errors of the difference
above the other's (one-sided: ending on a better gait is within it too). Prints a Markdown table and a
JSON summary; exits 1 if the files do not pair (different seeds, epochs, robots or sources).
"""

import argparse
import json
import math
import statistics
import sys


def load(path, method):
    with open(path) as f:
        run = json.load(f)
    if method not in run["methods"]:
        sys.exit(f"imu_pairs: {path} has no method {method!r}")
    return run, run["methods"][method]["epochs"]


def mean_se(costs):
    values = [c for c in costs if c is not None]
    if len(values) < 2:
        return None, None
    return statistics.fmean(values), statistics.stdev(values) / math.sqrt(len(values))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mocap")
    parser.add_argument("imu")
    parser.add_argument("--method", default="ucl")
    parser.add_argument("--json", help="write the summary here too")
    args = parser.parse_args()
    mocap_run, mocap = load(args.mocap, args.method)
    imu_run, imu = load(args.imu, args.method)
    ms, is_ = mocap_run["settings"], imu_run["settings"]
    if ms.get("height_source") != "mocap" or is_.get("height_source") != "imu":
        sys.exit("imu_pairs: the first file must be a --height-source mocap run and the second an imu run")
    for key in ("seed", "epochs", "trials", "reality_gap", "physical_model", "validation_trials"):
        if ms[key] != is_[key]:
            sys.exit(f"imu_pairs: the runs differ in {key}; they do not pair")

    rows, within, same_gait, differences = [], 0, 0, []
    for a, b in zip(mocap, imu):
        ma, sa = mean_se(a["end_validation_costs"])
        mb, sb = mean_se(b["end_validation_costs"])
        if ma is None or mb is None:
            rows.append((a["epoch"], a["end_gait"], b["end_gait"], ma, mb, None, False))
            continue
        noise = 2.0 * math.hypot(sa, sb)
        ok = mb <= ma + noise
        within += ok
        same_gait += a["end_gait"] == b["end_gait"]
        differences.append(mb - ma)
        rows.append((a["epoch"], a["end_gait"], b["end_gait"], ma, mb, noise, ok))

    print("| epoch | mocap-driven end gait | its cost | IMU-driven end gait | its cost | 2 se | within |")
    print("|---|---|---|---|---|---|---|")
    fmt = lambda g: ", ".join(f"{v:.3g}" for v in g.values())
    for epoch, ga, gb, ma, mb, noise, ok in rows:
        cost = lambda v: "failed" if v is None else f"{v:.2f}"
        print(f"| {epoch} | {fmt(ga)} | {cost(ma)} | {fmt(gb)} | {cost(mb)} | "
              f"{'' if noise is None else f'{noise:.2f}'} | {'yes' if ok else 'no'} |")
    summary = {
        "method": args.method,
        "seed": ms["seed"],
        "physical_model_file": ms.get("physical_model_file", ""),
        "epochs": len(rows),
        "within_noise": within,
        "same_end_gait": same_gait,
        "cost_difference_median": statistics.median(differences) if differences else None,
        "cost_difference_mean": statistics.fmean(differences) if differences else None,
        "regret_at_end_median": {"mocap": mocap_run["methods"][args.method]["regret_at_end_median"],
                                 "imu": imu_run["methods"][args.method]["regret_at_end_median"]},
        "converged_by": {"mocap": mocap_run["methods"][args.method]["converged_by"],
                         "imu": imu_run["methods"][args.method]["converged_by"]},
        "sr_change_percent_median": {"mocap": mocap_run["methods"][args.method]["sr_change_percent_median"],
                                     "imu": imu_run["methods"][args.method]["sr_change_percent_median"]},
    }
    print()
    print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()
