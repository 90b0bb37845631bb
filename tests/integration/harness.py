"""Multi-process integration-test harness: starts gaitopt-server, simulation agents and the command
line on loopback DDS with a test's own domain id, in a private temporary folder, and stops every
process it started (also when the test fails).

Each test script calls run(main), where main(cluster) raises AssertionError on failure.
"""

import argparse
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
import traceback


class Cluster:
    def __init__(self, name, bindir, srcdir, domain):
        self.name = name
        self.bindir = bindir
        self.srcdir = srcdir
        self.domain = domain
        self.dir = tempfile.mkdtemp(prefix=f"gaitopt-{name}-")
        self.db_path = os.path.join(self.dir, "server.db")
        self.env = dict(os.environ)
        self.env["CYCLONEDDS_URI"] = "file://" + os.path.join(srcdir, "deploy", "dds", "loopback.xml")
        self.env["GAITOPT_DOMAIN"] = str(domain)
        self.processes = []
        self.server = None
        self.cli_prefix = []  # runs the command line through this (e.g. ip netns exec NS)

    # --- processes -------------------------------------------------------------------------------
    def env_with_config(self, config_path):
        """The environment with another Cyclone config (e.g. a DDS Security identity's)."""
        env = dict(self.env)
        env["CYCLONEDDS_URI"] = "file://" + config_path
        return env

    def _spawn(self, label, argv, env=None):
        log = open(os.path.join(self.dir, f"{label}.log"), "ab")
        process = subprocess.Popen(argv, env=env or self.env, stdout=log, stderr=subprocess.STDOUT, cwd=self.dir)
        process.label = label
        self.processes.append(process)
        return process

    def binary(self, relative):
        return os.path.join(self.bindir, relative)

    def start_server(self, env=None, prefix=()):
        self.server = self._spawn("server", [*prefix, self.binary("server/gaitopt-server"), "--db", self.db_path], env=env)
        self.wait_for(lambda: self.cli("study", "list", check=False, env=env).returncode == 0, 20, "server to answer")
        return self.server

    def kill(self, process, sig=signal.SIGKILL):
        if process.poll() is None:
            process.send_signal(sig)
        process.wait(timeout=20)

    def start_sim(self, study, agent_id, pace=0.0, extra=(), env=None):
        argv = [self.binary("sim-agent/gaitopt-sim"), "--study", study, "--agent-id", agent_id,
                "--outbox", self.outbox_path(agent_id), "--pace", str(pace), *extra]
        return self._spawn(agent_id, argv, env=env)

    def outbox_path(self, agent_id):
        return os.path.join(self.dir, f"{agent_id}.outbox.db")

    def stop_all(self):
        for process in self.processes:
            if process.poll() is None:
                process.terminate()
        deadline = time.time() + 10
        for process in self.processes:
            try:
                process.wait(timeout=max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()

    def log(self, label):
        path = os.path.join(self.dir, f"{label}.log")
        return open(path, encoding="utf-8", errors="replace").read() if os.path.exists(path) else ""

    # --- command line ----------------------------------------------------------------------------
    def cli(self, *args, check=True, db=False, timeout=60, env=None):
        argv = self.cli_prefix + [self.binary("server/gaitopt")]
        if db:
            argv += ["--db", self.db_path]
        argv += list(args)
        result = subprocess.run(argv, env=env or self.env, capture_output=True, text=True, timeout=timeout, cwd=self.dir)
        if check and result.returncode != 0:
            raise AssertionError(f"{' '.join(args)} failed ({result.returncode}): {result.stderr}")
        return result

    def cli_json(self, *args, db=False, env=None):
        return json.loads(self.cli("--json", *args, db=db, env=env).stdout)

    def write_study(self, study):
        path = os.path.join(self.dir, study["name"] + ".json")
        with open(path, "w") as f:
            json.dump(study, f)
        return path

    def create_study(self, study, env=None):
        return self.cli("study", "create", self.write_study(study), env=env)

    def study_progress(self, name):
        return self.cli_json("study", "show", name)["study"]["progress"]

    # --- database --------------------------------------------------------------------------------
    def query(self, sql, params=(), path=None):
        connection = sqlite3.connect(f"file:{path or self.db_path}?mode=ro", uri=True, timeout=10)
        try:
            return connection.execute(sql, params).fetchall()
        finally:
            connection.close()

    # --- waiting ---------------------------------------------------------------------------------
    @staticmethod
    def wait_for(predicate, timeout_s, what):
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            try:
                if predicate():
                    return
            except (AssertionError, sqlite3.Error, json.JSONDecodeError, subprocess.TimeoutExpired):
                pass
            time.sleep(0.2)
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def study_file(name, budget, duration_s=30.0, grace_s=30.0, algorithm="random", seed=1):
    return {
        "name": name,
        "algorithm": {"name": algorithm, "seed": seed},
        "budget": budget,
        "space": [
            {"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 13},
            {"name": "sweep_rad", "lower": 0.3, "upper": 2.5, "steps": 12},
            {"name": "offset_rad", "lower": -1.0, "upper": 1.0, "steps": 11},
        ],
        "gait": {"frequency_hz": 3.4, "leg_phase_rad": [0, 0, 3.14159265, 3.14159265]},
        "trial": {"duration_s": duration_s, "sample_rate_hz": 100, "settle_s": min(2.0, duration_s / 4),
                  "lease_grace_s": grace_s},
        "cost": {"alpha": 0.5, "harmonics": 10, "window_hz": 1.0},
    }


def run(main):
    parser = argparse.ArgumentParser()
    parser.add_argument("--bindir", required=True)
    parser.add_argument("--srcdir", required=True)
    parser.add_argument("--domain", type=int, required=True)
    args = parser.parse_args()
    name = os.path.splitext(os.path.basename(sys.argv[0]))[0]
    cluster = Cluster(name, args.bindir, args.srcdir, args.domain)
    ok = False
    try:
        main(cluster)
        ok = True
    except Exception:  # noqa: BLE001 - report any failure with the logs
        traceback.print_exc()
    finally:
        cluster.stop_all()
    if not ok:
        for process in cluster.processes:
            print(f"----- {process.label} (exit {process.returncode}) -----")
            print(cluster.log(process.label)[-4000:])
        print(f"FAILED; files kept in {cluster.dir}")
        sys.exit(1)
    shutil.rmtree(cluster.dir, ignore_errors=True)
    print(f"{name}: passed")
