"""Helpers of the multi-host tests: hosts files, the namespaces a run used, what is left."""
from __future__ import annotations

import re
import subprocess
import unittest
from pathlib import Path

import tandem_testlib as t

DEFAULT_HOSTS = t.SOURCE / "deploy" / "hosts.yaml"
# The default layout (deploy/hosts.yaml), as the tests expect it.
LAYOUT = {
    "force-bridge": ("ground", "198.18.0.10"), "admittance": ("ground", "198.18.0.10"),
    "position-ctrl": ("flight", "198.18.0.20"), "attitude-ctrl": ("flight", "198.18.0.20"),
    "allocator": ("flight", "198.18.0.20"),
    "agent-1": ("uav-1", "198.18.0.31"), "agent-2": ("uav-2", "198.18.0.32"),
    "plant": ("sim", "198.18.0.40"),
}


def hosts_file(directory: Path, discovery: str) -> Path:
    """deploy/hosts.yaml with the discovery mode replaced."""
    text = DEFAULT_HOSTS.read_text()
    text, n = re.subn(r"(?m)^discovery: \w+$", f"discovery: {discovery}", text)
    assert n == 1, "deploy/hosts.yaml has no 'discovery:' line"
    path = Path(directory) / f"hosts-{discovery}.yaml"
    path.write_text(text)
    return path


def namespaces() -> list[str]:
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def run_prefix(out: Path) -> str:
    """The per-run namespace prefix (tandem-<runner pid>-) from DIR/hosts/<host>.yaml."""
    for path in sorted((Path(out) / "hosts").glob("*.yaml")):
        match = re.search(r"namespace (tandem-\d+-)", path.read_text())
        assert match, f"{path} does not name its namespace"
        return match.group(1)
    raise AssertionError(f"no host files in {out}/hosts")


def leftovers(prefix: str) -> dict[str, str]:
    """Anything of the run still on the machine: namespaces, links (a veth whose peer was in
    one of its namespaces shows `link-netns <name>`), qdiscs, processes in its namespaces."""
    found = {}
    ns = [n for n in namespaces() if n.startswith(prefix)]
    if ns:
        found["ip netns list"] = " ".join(ns)
    for what, argv in (("ip link", ["ip", "-o", "link"]), ("tc qdisc", ["tc", "qdisc", "show"])):
        out = subprocess.run(argv, capture_output=True, text=True).stdout
        hits = [line for line in out.splitlines() if prefix in line]
        if hits:
            found[what] = "\n".join(hits)
    ps = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True).stdout
    hits = [line for line in ps.splitlines() if prefix in line or "tandem-netdelay" in line]
    if hits:
        found["ps"] = "\n".join(hits)
    return found


def service_network_lines(out: Path) -> dict[str, str]:
    """Each service's 'network ...' start-up log line (--log-level info)."""
    lines = {}
    for name in LAYOUT:
        text = (Path(out) / "logs" / f"{name}.log").read_text()
        match = re.search(r"network (lan on [^)]*|localhost)\)", text)
        lines[name] = match.group(1) if match else ""
    return lines


class HostsCase(unittest.TestCase):
    """A temporary directory per case and run_hosts(): a realtime run on Cyclone DDS across
    the default hosts layout that must succeed and leave nothing behind."""

    def setUp(self):
        self.tmp = t.tempdir()
        self.root = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def run_hosts(self, scenario: Path, name: str, *extra: str):
        out = self.root / name
        res = t.tandem_run(scenario, out, "--mode", "realtime", "--dds", "cyclonedds",
                           "--hosts", str(DEFAULT_HOSTS), *extra, timeout=300)
        self.assertEqual(res.returncode, 0, f"{res.stdout}\n{res.stderr}")
        self.assertEqual(leftovers(run_prefix(out)), {}, "the run left something behind")
        return out, t.load_json(out / "summary.json")
