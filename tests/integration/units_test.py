"""The installed systemd units: `cmake --install` into a prefix, then deploy/system-install (as installed)
prepares a system image (a root folder with its own passwd and group): a system user gaitopt without a
shell, its state folders, the configs and env files the units read, the sysctl settings, and the units
linked where systemd finds them; a second run changes nothing an operator edited. `systemd-analyze verify`
accepts every installed unit, also the robot unit with the drivers' drop-in example beside driver units,
and `systemd-analyze security` rates each 4.0 or better."""

import os
import re
import shutil
import stat
import subprocess
import sys

from harness import run

UNITS = ["gaitopt-server.service", "gaitopt-robot.service", "gaitopt-sim@.service"]
MAX_EXPOSURE = 4.0


def sh(*argv, check=True):
    result = subprocess.run(list(argv), capture_output=True, text=True, timeout=120)
    if check:
        assert result.returncode == 0, f"{' '.join(argv)} exited {result.returncode}: {result.stdout}{result.stderr}"
    return result


def verify(*units):
    """systemd-analyze verify, which reports unknown keys only as warnings: any output fails."""
    result = sh("systemd-analyze", "verify", *units, check=False)
    out = (result.stdout + result.stderr).strip()
    assert result.returncode == 0 and not out, f"systemd-analyze verify {' '.join(units)}:\n{out}"


def main(cluster):
    if shutil.which("systemd-analyze") is None:
        raise AssertionError("systemd-analyze is missing (deploy/setup installs the systemd package)")
    prefix = os.path.join(cluster.dir, "prefix")
    sh("cmake", "--install", cluster.bindir, "--prefix", prefix)
    units = os.path.join(prefix, "lib", "systemd", "system")
    share = os.path.join(prefix, "share", "gaitopt")

    image = os.path.join(cluster.dir, "image")
    os.makedirs(os.path.join(image, "etc"))
    for name in ("passwd", "group", "shadow", "gshadow"):
        if os.path.exists(f"/etc/{name}"):
            shutil.copy(f"/etc/{name}", os.path.join(image, "etc", name))
    with open(os.path.join(image, "etc", "passwd")) as f:  # a host that ran it before has the user already
        lines = [line for line in f if not line.startswith("gaitopt:")]
    with open(os.path.join(image, "etc", "passwd"), "w") as f:
        f.writelines(lines)
    for name in ("group", "shadow", "gshadow"):
        path = os.path.join(image, "etc", name)
        if os.path.exists(path):
            kept = [line for line in open(path) if not line.startswith("gaitopt:")]
            open(path, "w").writelines(kept)
    install = os.path.join(share, "system-install")
    first = sh(install, "--prefix", prefix, "--root", image)
    print(first.stdout)

    user = [line.rstrip("\n").split(":") for line in open(os.path.join(image, "etc", "passwd"))
            if line.startswith("gaitopt:")]
    assert len(user) == 1, "system-install did not create exactly one gaitopt user"
    _, _, uid, gid, _, home, shell = user[0]
    assert int(uid) < 1000, f"gaitopt is not a system user (uid {uid})"
    assert shell in ("/usr/sbin/nologin", "/sbin/nologin"), f"gaitopt has a login shell {shell}"
    assert home == "/var/lib/gaitopt", home
    assert any(line.startswith(f"gaitopt:x:{gid}:") for line in open(os.path.join(image, "etc", "group"))), \
        "no gaitopt group with the user's gid"
    for folder in ("var/lib/gaitopt", "var/lib/gaitopt/agents"):
        info = os.stat(os.path.join(image, folder))
        assert (info.st_uid, info.st_gid) == (int(uid), int(gid)), f"{folder} is not gaitopt's"
        assert stat.S_IMODE(info.st_mode) == 0o750, f"{folder} mode {oct(info.st_mode)}"
    for config in ("etc/gaitopt/lab-network.xml", "etc/gaitopt/robot.json", "etc/gaitopt/gaitopt.env",
                   "etc/gaitopt/sim.env", "etc/gaitopt/robot.env", "etc/sysctl.d/60-gaitopt.conf"):
        assert os.path.isfile(os.path.join(image, config)), f"system-install did not write {config}"
    assert "net.core.rmem_max" in open(os.path.join(image, "etc/sysctl.d/60-gaitopt.conf")).read()
    for unit in UNITS:
        link = os.path.join(image, "etc", "systemd", "system", unit)
        assert os.path.islink(link) and os.path.realpath(link) == os.path.realpath(os.path.join(units, unit)), \
            f"{unit} is not linked from the image's /etc/systemd/system"

    # Idempotent, and an operator's edits survive.
    robot_env = os.path.join(image, "etc", "gaitopt", "robot.env")
    with open(robot_env, "w") as f:
        f.write("GAITOPT_STUDY=edited\n")
    second = sh(install, "--prefix", prefix, "--root", image)
    assert "created" not in second.stdout and "wrote" not in second.stdout, second.stdout
    assert open(robot_env).read() == "GAITOPT_STUDY=edited\n", "a re-install overwrote an edited env file"
    assert sum(line.startswith("gaitopt:") for line in open(os.path.join(image, "etc", "passwd"))) == 1

    # The installed units verify, the robot's also with its drivers' drop-in and the driver units it names.
    verify(*[os.path.join(units, unit) for unit in UNITS])
    staged = os.path.join(cluster.dir, "staged-units")
    shutil.copytree(units, staged)
    shutil.copytree(os.path.join(share, "systemd", "gaitopt-robot.service.d"),
                    os.path.join(staged, "gaitopt-robot.service.d"))
    dropin = open(os.path.join(staged, "gaitopt-robot.service.d", "10-drivers.conf")).read()
    drivers = sorted(set(re.findall(r"[\w-]+\.service", dropin.split("[Unit]", 1)[1])))
    assert drivers, "the drop-in names no driver unit"
    for driver in drivers:
        with open(os.path.join(staged, driver), "w") as f:
            f.write(f"[Unit]\nDescription=driver stand-in\n[Service]\nExecStart={shutil.which('true')}\n")
    verify(os.path.join(staged, "gaitopt-robot.service"))  # fails "Unit ... not found" without them

    for unit in UNITS:
        result = sh("systemd-analyze", "security", "--offline=true", os.path.join(units, unit), check=False)
        match = re.search(r"Overall exposure level for \S+: ([0-9.]+)", result.stdout)
        assert match, f"systemd-analyze security printed no exposure for {unit}: {result.stdout[-500:]}{result.stderr}"
        exposure = float(match.group(1))
        print(f"{unit}: exposure {exposure}")
        assert exposure <= MAX_EXPOSURE, f"{unit} is rated {exposure}, above {MAX_EXPOSURE}"


if __name__ == "__main__":
    if os.geteuid() != 0:
        print("units: skipped, deploy/system-install needs root")
        sys.exit(77)
    run(main)
