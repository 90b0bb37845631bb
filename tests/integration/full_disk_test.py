"""A full disk is a pause, not a loss: the server's database sits on a 24 MiB tmpfs, which is filled while
two agents are mid-study. Results that cannot be stored are answered "retry later", the agents keep them
in their outboxes and back off, nothing is rejected or abandoned, and once space is freed the study
completes by itself with every trial completed exactly once and the database intact. Needs root (it
mounts the tmpfs); CI runs as root, elsewhere the test is skipped."""

import errno
import os
import subprocess
import sys
import time

from harness import run, study_file

SKIP = 77  # ctest's SKIP_RETURN_CODE for this test


def fill(path):
    """Writes path until the file system has no byte left; returns the bytes written."""
    written = 0
    with open(path, "wb", buffering=0) as f:
        for block in (1 << 20, 1 << 12, 1 << 9, 1):
            chunk = b"\0" * block
            while True:
                try:
                    n = f.write(chunk)  # a raw file may write part of the chunk
                    written += n
                    if n < block:
                        break
                except OSError as error:
                    if error.errno != errno.ENOSPC:
                        raise
                    break
    return written


def main(cluster):
    disk = os.path.join(cluster.dir, "disk")
    os.makedirs(disk)
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", disk], check=True)
    try:
        cluster.db_path = os.path.join(disk, "server.db")
        cluster.start_server()
        budget = 8
        cluster.create_study(study_file("full", budget, duration_s=30.0))
        agents = [cluster.start_sim("full", f"sim-{k}", pace=10.0) for k in (1, 2)]  # 3 s a trial
        cluster.wait_for(lambda: cluster.study_progress("full")["completed"] >= 1, 60, "a first completed trial")

        used = {name: os.path.getsize(os.path.join(disk, name)) for name in os.listdir(disk)}
        filler = os.path.join(disk, "filler")
        filled = fill(filler)
        full_at = time.time()
        before = cluster.study_progress("full")["completed"]
        cluster.wait_for(lambda: "could not store it yet" in cluster.log("sim-1") + cluster.log("sim-2"), 60,
                         "an agent to be told to retry later")
        time.sleep(8)  # a while with the disk full: several re-sends, backing off
        assert all(agent.poll() is None for agent in agents), "an agent exited while the disk was full"
        assert cluster.server.poll() is None, "the server exited while the disk was full"
        during = cluster.study_progress("full")["completed"]
        print(f"database files {used}; disk full ({filled} bytes of filler) for {time.time() - full_at:.1f} s: {before} trials completed "
              f"before, {during} after")

        os.remove(filler)
        freed_at = time.time()
        cluster.wait_for(lambda: cluster.study_progress("full")["completed"] == budget, 180,
                         f"{budget} completed trials after space returned")
        print(f"study completed {time.time() - freed_at:.1f} s after space was freed")
        for agent in agents:
            assert agent.wait(timeout=60) == 0, f"{agent.label} did not finish cleanly"

        rows = cluster.query("SELECT state, COUNT(*) FROM trials GROUP BY state")
        assert dict(rows) == {"completed": budget}, f"trials ended as {rows}"
        rejected = cluster.query("SELECT COUNT(*) FROM events WHERE kind = 'result_rejected'")
        assert rejected[0][0] == 0, f"{rejected[0][0]} results were rejected"
        for agent_id in ("sim-1", "sim-2"):
            unsent = cluster.query("SELECT COUNT(*) FROM outbox WHERE acked_unix_ms IS NULL",
                                   path=cluster.outbox_path(agent_id))
            assert unsent[0][0] == 0, f"{agent_id} still holds {unsent[0][0]} results"
        assert cluster.query("PRAGMA integrity_check") == [("ok",)], "the database is damaged"
    finally:
        cluster.stop_all()
        subprocess.run(["umount", "-l", disk], check=False)


if __name__ == "__main__":
    if os.geteuid() != 0:
        print("full_disk: skipped, mounting a tmpfs needs root")
        sys.exit(SKIP)
    run(main)
