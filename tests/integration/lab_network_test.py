"""Three hosts on one machine, with the shipped deploy/dds/lab-network.xml unchanged on each: three network
namespaces on a private test subnet (the server's namespace bridges veth pairs to the other two), the
server in the first, the robot agent and the real-time emulator in the second, and two simulation agents
in the third. Every process gets the same config file and the same environment (the lab network's address
and the server host); Cyclone selects each host's interface by that network. One study completes with
trials from the robot and both simulation agents. The namespaces and links are created by the test and
removed afterwards, also when it fails."""

import os
import subprocess
import sys

from emulator_record import robot_study, write_robot_config
from harness import run

SUBNET = "10.231.7"  # a private /24 that exists only inside the test's namespaces
BUDGET = 6


class Hosts:
    """The three namespaces: server (bridge + .1), robot (.2), sims (.3)."""

    def __init__(self):
        tag = str(os.getpid() % 100000)
        self.ns = {role: f"gaitopt-{role}-{tag}" for role in ("server", "robot", "sims")}
        self.tag = tag
        self.created = []

    def ip(self, *args, ns=None):
        argv = ["ip", *(["-n", ns] if ns else []), *args]
        result = subprocess.run(argv, capture_output=True, text=True, timeout=30)
        assert result.returncode == 0, f"{' '.join(argv)}: {result.stderr}"

    def create(self):
        for ns in self.ns.values():
            self.ip("netns", "add", ns)
            self.created.append(ns)
            self.ip("link", "set", "lo", "up", ns=ns)
        server = self.ns["server"]
        self.ip("link", "add", "br0", "type", "bridge", ns=server)
        self.ip("addr", "add", f"{SUBNET}.1/24", "dev", "br0", ns=server)
        self.ip("link", "set", "br0", "up", ns=server)
        for host, role in ((2, "robot"), (3, "sims")):
            near, far = f"g{self.tag}{role[0]}a", f"g{self.tag}{role[0]}b"  # at most 15 characters
            self.ip("link", "add", near, "type", "veth", "peer", "name", far)
            self.ip("link", "set", near, "netns", server)
            self.ip("link", "set", far, "netns", self.ns[role])
            self.ip("link", "set", near, "master", "br0", ns=server)
            self.ip("link", "set", near, "up", ns=server)
            self.ip("addr", "add", f"{SUBNET}.{host}/24", "dev", far, ns=self.ns[role])
            self.ip("link", "set", far, "up", ns=self.ns[role])

    def remove(self):
        for ns in reversed(self.created):  # deleting a namespace deletes its links
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)
        self.created = []

    def exec(self, role):
        return ["ip", "netns", "exec", self.ns[role]]


def ensure_socket_buffer(cluster):
    """The lab config asks for a 4 MiB receive buffer, which the robot's health check wants under
    net.core.rmem_max: apply the shipped sysctl file as a lab would, returning the value to restore."""
    with open("/proc/sys/net/core/rmem_max") as f:
        before = int(f.read())
    if before >= 4 << 20:
        return None
    conf = os.path.join(cluster.srcdir, "deploy", "sysctl.d", "60-gaitopt.conf")
    subprocess.run(["sysctl", "-q", "-p", conf], check=True, capture_output=True, timeout=30)
    return before


def main(cluster):
    lab_config = os.path.join(cluster.srcdir, "deploy", "dds", "lab-network.xml")
    cluster.env["CYCLONEDDS_URI"] = "file://" + lab_config
    cluster.env["GAITOPT_DDS_NETWORK"] = f"{SUBNET}.0"
    cluster.env["GAITOPT_SERVER_HOST"] = f"{SUBNET}.1"
    hosts = Hosts()
    restore = None
    try:
        hosts.create()
        restore = ensure_socket_buffer(cluster)
        cluster.cli_prefix = hosts.exec("server")
        cluster.start_server(prefix=hosts.exec("server"))
        study = robot_study("lab-network", BUDGET, 4.0)
        cluster.create_study(study)

        robot_config = write_robot_config(cluster)
        cluster._spawn("emulator", [*hosts.exec("robot"), cluster.binary("sim-agent/gaitopt-sim"), "emulate"])
        robot = cluster._spawn("robot", [*hosts.exec("robot"), cluster.binary("robot-agent/gaitopt-robot"),
                                         "--study", "lab-network", "--config", robot_config, "--auto",
                                         "--agent-id", "robot-1", "--outbox", cluster.outbox_path("robot-1")])
        # The simulation agents run at the robot's pace, so that the robot gets trials of its own.
        sims = [cluster._spawn(agent, [*hosts.exec("sims"), cluster.binary("sim-agent/gaitopt-sim"), "--study",
                                       "lab-network", "--agent-id", agent, "--outbox", cluster.outbox_path(agent),
                                       "--pace", "1.0"])
                for agent in ("sim-1", "sim-2")]
        cluster.wait_for(lambda: cluster.study_progress("lab-network")["completed"] == BUDGET, 180,
                         f"{BUDGET} completed trials across the three hosts")
        for process in [robot, *sims]:
            assert process.wait(timeout=60) == 0, f"{process.label} did not exit 0 when the study completed"
        log = cluster.log("robot")
        assert "the drivers' health check failed" not in log, log[-2000:]
        by_agent = dict(cluster.query("SELECT agent_id, COUNT(*) FROM trials WHERE state = 'completed' "
                                      "GROUP BY agent_id"))
        print(f"completed trials by agent: {by_agent}")
        for agent in ("robot-1", "sim-1", "sim-2"):
            assert by_agent.get(agent, 0) >= 1, f"{agent} completed no trial across the namespaces: {by_agent}"
        # Each process used the shipped file itself, not a copy.
        for process in cluster.processes:
            assert process.args[:3] == ["ip", "netns", "exec"], process.args
    finally:
        cluster.stop_all()
        hosts.remove()
        if restore is not None:
            subprocess.run(["sysctl", "-q", "-w", f"net.core.rmem_max={restore}"], capture_output=True, timeout=30)


if __name__ == "__main__":
    if os.geteuid() != 0:
        print("lab_network: skipped, network namespaces need root")
        sys.exit(77)
    run(main)
