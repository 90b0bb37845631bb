#!/usr/bin/python3
"""The anchor of server_load.py's ingest benchmark: Optuna's ask/tell on its SQLite storage.

N worker processes share one study in one SQLite file (Optuna's RDBStorage, as a lab would run parallel
workers with it), each looping: ask, attach the trial's 96 KB trace (30 s x 100 Hz x 4 channels of float64,
as a user attribute), tell a value. Prints JSON: {"workers", "seconds", "trials", "trials_per_s",
"tell_ms": {"p50", "p99"}, "errors", "optuna"} for each --workers count (errors: asks or tells that raised, such
as SQLite's "database is locked").
"""
import argparse
import base64
import json
import multiprocessing
import os
import sys
import tempfile
import time

import optuna


def worker(url, name, seconds, trace, queue, barrier):
    trials, tells, errors = 0, [], 0
    try:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = optuna.load_study(study_name=name, storage=url)
        barrier.wait()  # every worker loaded: the timed window starts together
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            try:
                trial = study.ask()
                x = trial.suggest_float("duty", 0.2, 0.8)
                y = trial.suggest_float("sweep_rad", 0.3, 2.5)
                started = time.perf_counter()
                trial.set_user_attr("trace", trace)
                study.tell(trial, (x - 0.5) ** 2 + (y - 1.2) ** 2)
                tells.append(time.perf_counter() - started)
                trials += 1
            except Exception:  # "database is locked" and the like, with many writers on one SQLite file
                errors += 1
    finally:
        queue.put((trials, tells, errors))


def run(workers, seconds, directory):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    url = "sqlite:///" + os.path.join(directory, f"optuna-{workers}.db")
    name = f"ingest-{workers}"
    optuna.create_study(study_name=name, storage=url)
    trace = base64.b64encode(os.urandom(96000)).decode()  # 96 KB of samples, as text
    queue = multiprocessing.Queue()
    barrier = multiprocessing.Barrier(workers)
    processes = [multiprocessing.Process(target=worker, args=(url, name, seconds, trace, queue, barrier))
                 for _ in range(workers)]
    for process in processes:
        process.start()
    results = [queue.get(timeout=seconds + 600) for _ in processes]
    for process in processes:
        process.join()
    elapsed = seconds
    trials = sum(count for count, _, _ in results)
    errors = sum(count for _, _, count in results)
    tells = sorted(t for _, times, _ in results for t in times)
    percentile = lambda p: 1e3 * tells[min(len(tells) - 1, int(p * len(tells)))] if tells else None
    return {"workers": workers, "seconds": elapsed, "trials": trials, "trials_per_s": trials / elapsed, "errors": errors,
            "tell_ms": {"p50": percentile(0.5), "p99": percentile(0.99)}, "optuna": optuna.__version__}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 4, 16, 64])
    parser.add_argument("--seconds", type=float, default=10.0, help="how long each worker count runs")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="gaitopt-optuna-") as directory:
        for count in args.workers:
            print(json.dumps(run(count, args.seconds, directory)), flush=True)
            print(f"optuna_ingest: {count} workers done", file=sys.stderr)


if __name__ == "__main__":
    main()
