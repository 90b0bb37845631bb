#!/usr/bin/python3
"""server_load: the server's ingest and round-trip benchmarks, with Optuna's SQLite ask/tell beside them.

    flock /tmp/gaitopt-build.lock cmake --build build/release --target gaitopt-server gaitopt load_agents
    /usr/bin/python3 tests/bench/server_load.py --bindir build/release --srcdir . > server_load.json

ingest       For 1, 4, 16 and 64 canned-result agents (tests/bench/load_agents, one process, each agent in
             its own DDS partition) on a fresh server and database: trials/s and the result -> ack latency
             (p50, p99) over --seconds after every agent's warm-up trial, each trial a 30 s x 100 Hz trace
             (96 KB); the server's peak RSS (VmHWM). The study is `random` (the optimiser costs nothing), so
             the figures are the server's messaging, validation, scoring and SQLite (synchronous=FULL).
             Anchor: tests/bench/optuna_ingest.py with the same worker counts, in the same run.
round_trip   A ucl study of M = 8000 arms (20^3) and one of M = 100 000 (20 x 20 x 25 x 10), no prior (so every result is
             a model update, restandardisation and from the minimum a MAP refit with the rebuild, on the
             server's model worker), 4 trials held in flight by agents that never answer, one agent
             answering until the budget (--round-trip-budget, default 124: n grows to 120) is spent: the work
             request -> assignment latency (p50, p99) while the updates run.

Everything is on loopback (deploy/dds/loopback.xml) on --domain (default 171), and every process started
is stopped. JSON on stdout, progress on stderr. Targets (issue 14): ingest >= 1000 trials/s at 16 agents and
no drop beyond 20 % from 1 to 64; round trip p50 <= 1 ms and p99 <= 5 ms at M = 8000, p99 <= 20 ms at
M = 100 000; memory (ten ucl studies of 100 000 arms open at once, each with --memory-trials results, 100 by
default) at most 1 GiB of server RSS.
"""
import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
import harness  # noqa: E402


def study(name, space, algorithm, budget):
    searched = {axis["name"] for axis in space}
    gait = {key: value for key, value in {"frequency_hz": 3.4, "offset_rad": 0.0}.items() if key not in searched}
    return {"name": name, "budget": budget, "algorithm": algorithm, "space": space, "gait": gait,
            "trial": {"duration_s": 30, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 600}}


def peak_rss_bytes(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    return None


def run_load(cluster, name, mode, agents, hold, seconds):
    argv = [cluster.binary("tests/bench/load_agents"), "--study", name, "--mode", mode, "--agents", str(agents),
            "--hold", str(hold), "--seconds", str(seconds), "--prefix", f"{name}-agent"]
    result = subprocess.run(argv, env=cluster.env, capture_output=True, text=True, timeout=seconds + 300)
    if result.returncode != 0:
        raise RuntimeError(f"load_agents failed: {result.stderr}")
    return json.loads(result.stdout)


def fresh_cluster(args, label):
    cluster = harness.Cluster(f"load-{label}", args.bindir, args.srcdir, args.domain)
    cluster.start_server()
    return cluster


def measure(args, label, study_document, mode, agents, hold):
    """One load_agents run on a fresh server and database; its row with the server's peak RSS."""
    cluster = fresh_cluster(args, label)
    try:
        cluster.create_study(study_document)
        row = run_load(cluster, study_document["name"], mode, agents, hold, args.seconds)
        row["server_peak_rss_bytes"] = peak_rss_bytes(cluster.server.pid)
        return row
    finally:
        cluster.stop_all()


def ingest(args):
    rows = []
    space = [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 13},
             {"name": "sweep_rad", "lower": 0.3, "upper": 2.5, "steps": 12}]
    for agents in args.agents:
        document = study(f"ingest{agents}", space, {"name": "random", "seed": 1}, 100_000)
        rows.append(measure(args, f"ingest-{agents}", document, "ingest", agents, 0))
        print(f"server_load: ingest {agents} agents: {rows[-1]['trials_per_s']:.0f} trials/s, "
              f"ack p50 {rows[-1]['result_to_ack_ms']['p50']:.2f} ms", file=sys.stderr)
    return rows


def round_trip(args):
    rows = []
    grids = {8000: [("duty", 0.2, 0.8, 20), ("sweep_rad", 0.3, 2.5, 20), ("offset_rad", -0.5, 0.5, 20)],
             100000: [("duty", 0.2, 0.8, 20), ("sweep_rad", 0.3, 2.5, 20), ("offset_rad", -0.5, 0.5, 25),
                      ("frequency_hz", 2.0, 4.0, 10)]}
    for arms in args.arms:
        space = [{"name": n, "lower": lo, "upper": hi, "steps": steps} for n, lo, hi, steps in grids[arms]]
        document = study(f"round{arms}", space, {"name": "ucl", "seed": 1}, args.round_trip_budget)
        rows.append(measure(args, f"round-{arms}", document, "round_trip", 1, 4))
        rows[-1]["arms"] = arms
        latency = rows[-1]["request_to_assignment_ms"]
        print(f"server_load: round trip M={arms}: p50 {latency['p50']:.2f} ms, p99 {latency['p99']:.2f} ms",
              file=sys.stderr)
    return rows


def memory(args):
    """Ten ucl studies of 100 000 arms open at once on one server, each with --memory-trials results."""
    grid = [("duty", 0.2, 0.8, 20), ("sweep_rad", 0.3, 2.5, 20), ("offset_rad", -0.5, 0.5, 25),
            ("frequency_hz", 2.0, 4.0, 10)]
    space = [{"name": n, "lower": lo, "upper": hi, "steps": steps} for n, lo, hi, steps in grid]
    cluster = fresh_cluster(args, "memory")
    try:
        for index in range(10):
            name = f"memory{index}"
            # The budget leaves the study running (open) after its trials: one more than are run.
            cluster.create_study(study(name, space, {"name": "ucl", "seed": index + 1}, args.memory_trials + 1))
            argv = [cluster.binary("tests/bench/load_agents"), "--study", name, "--agents", "1", "--seconds", "600",
                    "--prefix", f"{name}-agent", "--stop-after", str(args.memory_trials)]
            subprocess.run(argv, env=cluster.env, capture_output=True, text=True, timeout=900, check=True)
            print(f"server_load: memory: study {index + 1} of 10 has {args.memory_trials} results", file=sys.stderr)
        time.sleep(2)  # the last model updates land
        with open(f"/proc/{cluster.server.pid}/status") as f:
            status = {line.split(":")[0]: int(line.split()[1]) * 1024 for line in f if line.startswith(("VmRSS", "VmHWM"))}
        return {"studies": 10, "arms": 100000, "results_per_study": args.memory_trials,
                "server_rss_bytes": status.get("VmRSS"), "server_peak_rss_bytes": status.get("VmHWM"),
                "limit_bytes": 1 << 30}
    finally:
        cluster.stop_all()


def optuna_anchor(args):
    script = os.path.join(args.srcdir, "tests", "bench", "optuna_ingest.py")
    result = subprocess.run(["/usr/bin/python3", script, "--seconds", str(args.seconds), "--workers",
                             *map(str, args.agents)], capture_output=True, text=True, timeout=3600)
    if result.returncode != 0:
        raise RuntimeError(f"optuna_ingest failed: {result.stderr}")
    return [json.loads(line) for line in result.stdout.splitlines() if line.strip()]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bindir", required=True)
    parser.add_argument("--srcdir", required=True)
    parser.add_argument("--domain", type=int, default=171)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--agents", type=int, nargs="+", default=[1, 4, 16, 64])
    parser.add_argument("--arms", type=int, nargs="+", default=[8000, 100000], choices=[8000, 100000])
    parser.add_argument("--round-trip-budget", type=int, default=124,
                        help="the round-trip studies' budget: the answering agent's trials end there, at n = budget - 4")
    parser.add_argument("--memory-trials", type=int, default=100, help="results per study of the memory benchmark")
    parser.add_argument("--skip", nargs="*", default=[], choices=["ingest", "round_trip", "optuna", "memory"])
    args = parser.parse_args()
    args.bindir, args.srcdir = os.path.abspath(args.bindir), os.path.abspath(args.srcdir)
    report = {"benchmark": "server_load", "uptime": open("/proc/loadavg").read().split()[:3]}
    if "ingest" not in args.skip:
        report["ingest"] = ingest(args)
    if "optuna" not in args.skip:
        report["optuna_ingest"] = optuna_anchor(args)
        print("server_load: optuna done", file=sys.stderr)
    if "ingest" not in args.skip and "optuna" not in args.skip:
        for ours, theirs in zip(report["ingest"], report["optuna_ingest"]):
            ours["over_optuna"] = ours["trials_per_s"] / theirs["trials_per_s"]
    if "round_trip" not in args.skip:
        report["round_trip"] = round_trip(args)
    if "memory" not in args.skip:
        report["memory"] = memory(args)
    targets = {}
    rates = {row["agents"]: row["trials_per_s"] for row in report.get("ingest", [])}
    if 16 in rates:
        targets["ingest_16_agents_trials_per_s"] = {"value": rates[16], "limit": 1000, "met": rates[16] >= 1000}
    if 1 in rates and 64 in rates:
        drop = 1.0 - rates[64] / rates[1]
        targets["ingest_drop_1_to_64"] = {"value": drop, "limit": 0.2, "met": drop <= 0.2}
    for row in report.get("round_trip", []):
        latency = row["request_to_assignment_ms"]
        if row["arms"] == 8000:
            targets["round_trip_8000"] = {"p50": latency["p50"], "p99": latency["p99"],
                                          "met": latency["p50"] <= 1.0 and latency["p99"] <= 5.0}
        else:
            targets["round_trip_100000"] = {"p99": latency["p99"], "met": latency["p99"] <= 20.0}
    if "memory" in report:
        peak = report["memory"]["server_peak_rss_bytes"]
        targets["memory_10_studies_of_100000_arms"] = {"peak_rss_bytes": peak, "limit": 1 << 30, "met": peak <= 1 << 30}
    report["targets"] = targets
    report["uptime_after"] = open("/proc/loadavg").read().split()[:3]
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
