"""`cmake --install` puts a working set of programs into a prefix: the five binaries answer --help and
--version, the systemd units start the binaries of that prefix, the example configs are there, and the
installed server and simulation agent, with the installed loopback DDS config and study file, run a study
to completion that the installed command line then reads."""

import json
import os
import subprocess

from harness import Cluster, run

PROGRAMS = ["gaitopt-server", "gaitopt", "gaitopt-sim", "gaitopt-robot", "gaitopt-web"]


def main(cluster):
    prefix = os.path.join(cluster.dir, "prefix")
    installed = subprocess.run(["cmake", "--install", cluster.bindir, "--prefix", prefix],
                               capture_output=True, text=True, timeout=120)
    assert installed.returncode == 0, f"cmake --install failed: {installed.stderr}"

    bindir = os.path.join(prefix, "bin")
    for program in PROGRAMS:
        path = os.path.join(bindir, program)
        assert os.access(path, os.X_OK), f"{path} was not installed as an executable"
        for flag in ("--help", "--version"):
            result = subprocess.run([path, flag], capture_output=True, text=True, timeout=30)
            assert result.returncode == 0, f"{program} {flag} exited {result.returncode}: {result.stderr}"
            assert result.stdout.strip(), f"{program} {flag} printed nothing"

    units = os.path.join(prefix, "lib", "systemd", "system")
    for unit in ("gaitopt-server.service", "gaitopt-robot.service", "gaitopt-sim@.service"):
        text = open(os.path.join(units, unit)).read()
        starts = [line.split("=", 1)[1].split()[0] for line in text.splitlines() if line.startswith("ExecStart=")]
        assert starts, f"{unit} has no ExecStart"
        for binary in starts:
            assert binary.startswith(bindir + "/") and os.access(binary, os.X_OK), \
                f"{unit} starts {binary}, not a program of {bindir}"

    share = os.path.join(prefix, "share", "gaitopt")
    for relative in ("dds/loopback.xml", "dds/lab-network.xml", "studies/qrhex-random.json", "models/qrhex.json",
                     "robots/qrhex.json"):
        assert os.path.isfile(os.path.join(share, relative)), f"{relative} was not installed"
    docs = os.path.join(prefix, "share", "doc", "gaitopt")
    for relative in ("README.md", "ARCHITECTURE.md", "RESULTS.md"):
        assert os.path.isfile(os.path.join(docs, relative)), f"the documentation's {relative} was not installed"

    # The installed programs, on their own, run a study: the installed binaries, DDS config and study file.
    cluster.binary = lambda relative: os.path.join(bindir, os.path.basename(relative))
    cluster.env["CYCLONEDDS_URI"] = "file://" + os.path.join(share, "dds", "loopback.xml")
    cluster.start_server()
    study = json.load(open(os.path.join(share, "studies", "qrhex-random.json")))
    study["budget"] = 4
    cluster.create_study(study)
    sim = cluster.start_sim(study["name"], "sim-installed", pace=0.0)
    cluster.wait_for(lambda: cluster.study_progress(study["name"])["completed"] == 4, 120, "4 completed trials")
    assert sim.wait(timeout=30) == 0, "the installed gaitopt-sim did not exit 0 when the study completed"
    trials = cluster.cli_json("trials", study["name"])["trials"]
    assert len(trials) == 4 and all(t["state"] == "completed" for t in trials), trials


if __name__ == "__main__":
    run(main)
