"""What an eavesdropper on the wire sees. The loopback traffic of this test's domain is captured with
tcpdump while a study runs, once unsecured and once with the lab's DDS Security (deploy/pki): the
unsecured capture holds the study's name, a parameter's name and the bytes of a stored height trace (so
the scan is known to work); the secured one holds none of them. The same study is timed both ways: its
throughput (trials per second with one agent) and the round trip of a query, side by side. Needs root
for the capture; skipped (77) without it or without tcpdump."""

import os
import shutil
import signal
import statistics
import subprocess
import sys
import time

from harness import run, study_file

SKIP = 77
TRIALS = 12


def capture_run(cluster, label, name, env_server, env_agent, env_cli):
    """Runs a study called name under a capture; returns (capture bytes, trials/s, query round trips in s)."""
    base = 7400 + 250 * cluster.domain
    pcap = os.path.join(cluster.dir, f"{label}.pcap")
    dump = subprocess.Popen(["tcpdump", "-i", "lo", "-U", "-s", "0", "-w", pcap, "udp", "portrange",
                             f"{base}-{base + 249}"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    time.sleep(1.0)  # tcpdump is listening
    try:
        cluster.db_path = os.path.join(cluster.dir, f"{label}.db")
        cluster.start_server(env=env_server)
        # Each command line is a new participant with its own handshake: under a sanitizer build and a loaded
        # machine it may take longer than the default 5 s.
        cluster.cli("--timeout", "30", "study", "create", cluster.write_study(study_file(name, budget=TRIALS, duration_s=30.0)),
                    env=env_cli)
        started = time.time()
        agent = cluster.start_sim(name, f"sim-{label}", env=env_agent)  # the sim identity's agents: sim-*
        cluster.wait_for(lambda: cluster.cli_json("study", "show", name, env=env_cli)["study"]["progress"]
                         ["completed"] == TRIALS, 120, f"the {label} study to complete")
        rate = TRIALS / (time.time() - started)
        assert agent.wait(timeout=30) == 0, f"the {label} agent did not finish cleanly"
        trips = []
        for _ in range(5):
            asked = time.time()
            cluster.cli("--timeout", "30", "study", "list", env=env_cli)
            trips.append(time.time() - asked)
        trace = cluster.query("SELECT z_m FROM traces LIMIT 1")[0][0]
        cluster.kill(cluster.server, signal.SIGTERM)
    finally:
        time.sleep(0.5)
        dump.send_signal(signal.SIGINT)
        dump.wait(timeout=20)
    with open(pcap, "rb") as f:
        return f.read(), trace, rate, trips


def main(cluster):
    lab = os.path.join(cluster.dir, "lab")
    subprocess.run([os.path.join(cluster.srcdir, "deploy", "pki", "make-lab-pki"), lab], check=True,
                   capture_output=True, timeout=120)
    secured = {role: cluster.env_with_config(os.path.join(lab, f"{role}.xml")) for role in ("server", "sim", "operator")}

    plain, plain_trace, plain_rate, plain_trips = capture_run(cluster, "plain", "canary-plain-study", None, None, None)
    secret, secret_trace, secret_rate, secret_trips = capture_run(
        cluster, "secured", "canary-secured-study", secured["server"], secured["sim"], secured["operator"])

    window = plain_trace[800:832]  # 4 doubles from the middle of a stored height trace
    assert b"canary-plain-study" in plain, "the scan did not find the study name in the unsecured capture"
    assert b"sweep_rad" in plain, "the scan did not find a parameter name in the unsecured capture"
    assert window in plain, "the scan did not find trace bytes in the unsecured capture"
    assert len(secret) > 10000, f"the secured capture is only {len(secret)} bytes: nothing was captured"
    # (Topic names do show: the permissions documents, which name them, travel in the clear during the
    # authentication handshake, as DDS Security specifies.)
    for needle, what in ((b"canary-secured-study", "the study name"), (b"sweep_rad", "a parameter name"),
                         (secret_trace[800:832], "trace bytes")):
        assert needle not in secret, f"{what} is readable in the secured capture"
    print(f"capture: unsecured {len(plain)} bytes (study name, parameter name and trace found), "
          f"secured {len(secret)} bytes (none found)")
    print(f"throughput, {TRIALS} trials of 30 s at 100 Hz on one agent: unsecured {plain_rate:.1f} trials/s, "
          f"secured {secret_rate:.1f} trials/s ({secret_rate / plain_rate:.2f}x)")
    print(f"query round trip (gaitopt study list, a process each): unsecured median "
          f"{statistics.median(plain_trips) * 1000:.0f} ms, secured {statistics.median(secret_trips) * 1000:.0f} ms")


if __name__ == "__main__":
    if os.geteuid() != 0 or shutil.which("tcpdump") is None:
        print("secured_capture: skipped, capturing needs root and tcpdump")
        sys.exit(SKIP)
    run(main)
