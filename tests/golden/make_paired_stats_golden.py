#!/usr/bin/python3
"""Golden values for tests/bench/paired_stats.cc: the two-sided Wilcoxon signed-rank test of scipy 1.10.

For each case (a list of paired differences) it records what

    scipy.stats.wilcoxon(d, zero_method="wilcox", correction=False, alternative="two-sided", method=M)

returns, the statistic (min of W+ and W-) and the p-value, with M = "exact" for cases without zeros or
ties among |d| and n <= 50, and M = "approx" (normal approximation with scipy's tie correction; zeros
dropped; z recorded too) for the others, which is the rule paired_stats.h documents. It also records the
null distribution of W+ for n = 8 by enumerating all 256 sign patterns (independent of scipy).

The differences are drawn from a seeded numpy generator and rounded (to 1 decimal where ties are wanted),
so they are exact decimal doubles; json writes floats with repr, so they round-trip.

Writes tests/golden/paired_stats_golden.json next to this script. Run with Debian's interpreter:
    /usr/bin/python3 tests/golden/make_paired_stats_golden.py
With --check it writes nothing and fails when the committed file differs from what it would write
(ctest runs this, so the golden data stays the script's output).
"""

import itertools
import json
import pathlib
import sys
import warnings

import numpy as np
import scipy
from scipy.stats import wilcoxon

OUTPUT = pathlib.Path(__file__).resolve().parent / "paired_stats_golden.json"


def differences():
    """(name, description, differences, scipy method) for every case."""
    rng = np.random.default_rng(20240909)
    normal = lambda n, shift=0.0: [round(float(v), 6) for v in rng.normal(shift, 1.0, n)]
    tied = lambda n, shift=0.0: [round(float(v), 1) for v in rng.normal(shift, 1.0, n)]
    cases = [
        ("exact_n1", "one difference: p = 1", [2.5], "exact"),
        ("exact_n5", "five differences of mixed sign", normal(5), "exact"),
        ("exact_n10_shifted", "ten, shifted down", normal(10, -0.8), "exact"),
        ("exact_n20_null", "twenty, centred", normal(20), "exact"),
        ("exact_n20_all_negative", "every difference negative: p = 2 / 2^20", [-(i + 0.5) for i in range(20)],
         "exact"),
        ("exact_n20_shifted", "twenty, shifted down as a winning method's regrets would be", normal(20, -1.0),
         "exact"),
        ("exact_n4_centre", "W+ at the centre of the distribution: p = 1", [1.0, -2.0, -3.0, 4.0], "exact"),
        ("exact_n50", "fifty, the largest exact n", normal(50, 0.3), "exact"),
        ("normal_n60", "sixty: above the exact bound", normal(60, -0.3), "approx"),
        ("normal_ties_n30", "thirty rounded to 0.1, so |d| ties", tied(30, -0.4), "approx"),
        ("normal_zeros_n20", "twenty with three zeros (dropped)", normal(17, 0.5) + [0.0, 0.0, 0.0], "approx"),
        ("normal_ties_zeros_n25", "ties and zeros together", tied(23, 0.2) + [0.0, 0.0], "approx"),
        ("normal_tie_pair_n12", "one tied pair of opposite signs", normal(10, -0.5) + [0.75, -0.75], "approx"),
    ]
    for name, description, d, method in cases:
        magnitudes = [abs(v) for v in d if v != 0.0]
        untied = len(set(magnitudes)) == len(magnitudes) and 0.0 not in d and len(d) <= 50
        if untied != (method == "exact"):
            sys.exit(f"case {name}: method {method} does not follow the rule (ties/zeros/n)")
    return cases


def run_case(name, description, d, method):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns about small n for the normal approximation
        result = wilcoxon(d, zero_method="wilcox", correction=False, alternative="two-sided", method=method)
    case = {"name": name, "description": description, "differences": d, "method": method,
            "statistic": float(result.statistic), "p_value": float(result.pvalue)}
    if method == "approx":
        case["z"] = float(result.zstatistic)
    return case


def enumerated_null(n):
    counts = [0] * (n * (n + 1) // 2 + 1)
    for signs in itertools.product((0, 1), repeat=n):
        counts[sum(rank for rank, positive in zip(range(1, n + 1), signs) if positive)] += 1
    return [c / 2 ** n for c in counts]


def main():
    golden = {
        "generator": "tests/golden/make_paired_stats_golden.py",
        "scipy_version": scipy.__version__,
        "numpy_version": np.__version__,
        "cases": [run_case(*case) for case in differences()],
        "null_distribution_n8": enumerated_null(8),
    }
    text = json.dumps(golden, indent=1) + "\n"
    if "--check" in sys.argv[1:]:
        committed = OUTPUT.read_text() if OUTPUT.exists() else ""
        # Versions are recorded, not compared.
        strip = lambda doc: {k: v for k, v in json.loads(doc).items() if not k.endswith("_version")} if doc else None
        if strip(committed) != strip(text):
            sys.exit(f"{OUTPUT} differs from what {pathlib.Path(__file__).name} makes; rerun it and commit")
        print(f"{OUTPUT.name} matches its generator")
        return
    OUTPUT.write_text(text)
    for case in golden["cases"]:
        print(f"{case['name']:24s} {case['method']:6s} n={len(case['differences']):2d} "
              f"T={case['statistic']:7.1f} p={case['p_value']:.6g}")


if __name__ == "__main__":
    main()
