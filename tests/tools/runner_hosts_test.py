"""Tests of the runner's hosts file and link-fault specs (no namespaces: parsing and checks
only; tests/hosts runs them for real)."""

import os
import sys
import tempfile
import unittest

TOOLS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools")
sys.path.insert(0, TOOLS_DIR)

from tandem_cli import fault, hosts  # noqa: E402
from tandem_cli.errors import UsageError  # noqa: E402

SOURCE_DIR = os.environ.get("TANDEM_SOURCE_DIR") or os.path.abspath(
    os.path.join(TOOLS_DIR, ".."))
SERVICES = ["force-bridge", "admittance", "position-ctrl", "attitude-ctrl", "allocator",
            "agent-1", "agent-2", "plant"]
HOSTS = ["ground", "flight", "uav-1", "uav-2", "sim"]


class HostsFile(unittest.TestCase):
    def load_text(self, text):
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as handle:
            handle.write(text)
        try:
            return hosts.load(handle.name, SERVICES)
        finally:
            os.unlink(handle.name)

    def test_default_layout(self):
        layout = hosts.load(os.path.join(SOURCE_DIR, "deploy", "hosts.yaml"), SERVICES)
        self.assertEqual(layout.names(), HOSTS)
        self.assertEqual(layout.discovery, "multicast")
        self.assertEqual(layout.host_of("agent-2").address, "198.18.0.32")
        self.assertEqual(layout.host_of("allocator").name, "flight")
        self.assertEqual(len(layout.peers()), 5)

    def test_rejections_name_the_input(self):
        base = ("hosts:\n  a: {address: 198.18.0.10, services: [force-bridge, admittance, "
                "position-ctrl, attitude-ctrl, allocator, agent-1, agent-2]}\n")
        cases = {
            base: "no host for 'plant'",
            base + "  b: {address: 198.18.0.10, services: [plant]}\n": "address 198.18.0.10 is "
                                                                       "also host 'a''s",
            base + "  b: {address: 10.0.0.1, services: [plant]}\n": "hosts.b.address 10.0.0.1: "
                                                                    "expected a host address in "
                                                                    "198.18.0.0/24",
            base + "  b: {address: 198.18.0.11, services: [plant, agent-1]}\n":
                "'agent-1' is already on host 'a'",
            base + "  b: {address: 198.18.0.11, services: [pump]}\n": "unknown service 'pump'",
            base + "  Bridge: {address: 198.18.0.11, services: [plant]}\n": "host name 'Bridge'",
            base + "  bridge: {address: 198.18.0.11, services: [plant]}\n": "host name 'bridge'",
            "network: 10.0.0.0/24\n" + base: "expected a subnet of 198.18.0.0/15",
            "discovery: broadcast\n" + base: "discovery 'broadcast': expected multicast or peers",
            "hostz: {}\n": "unknown key 'hostz'",
            "[1, 2]\n": "expected a mapping",
        }
        for text, message in cases.items():
            with self.subTest(text=text):
                with self.assertRaises(UsageError) as caught:
                    self.load_text(text)
                self.assertIn(message, str(caught.exception))


class LinkFaultSpecs(unittest.TestCase):
    def parse(self, text, hosts_=HOSTS):
        return fault.parse(text, SERVICES, hosts=hosts_)

    def test_netem_and_partition(self):
        netem = self.parse("netem:uav-1@4s=5ms,jitter=1,loss=2%")
        self.assertEqual((netem.kind, netem.target, netem.t_s, netem.value),
                         ("netem", "uav-1", 4.0, 5.0))
        self.assertEqual(netem.options, (("jitter", 1.0), ("loss", 2.0)))
        self.assertEqual(netem.canonical(), "netem:uav-1@4=5,jitter=1,loss=2")
        self.assertTrue(netem.by_runner)
        partition = self.parse("partition:uav-2@3+0.5")
        self.assertEqual((partition.t_s, partition.duration_s), (3.0, 0.5))
        # Link faults are fired by the runner: they never reach TANDEM_FAULTS.
        self.assertIsNone(fault.bus_env([netem, partition]))
        self.assertEqual(fault.bus_env([netem, fault.parse("delay:state@1=5", SERVICES)]),
                         "delay:tandem/state@1=5")
        self.assertEqual(fault.Entry(netem).status, "pending")

    def test_rejections(self):
        cases = {
            "netem:uav-9@1=5": "unknown host 'uav-9'; hosts are: ground, flight, uav-1",
            "netem:uav-1@1=0": "does nothing",
            "netem:uav-1@1=x": "delay MS 'x' is not a finite number",
            "netem:uav-1@1=5,burst=2": "'burst=2' is not jitter=MS or loss=PCT",
            "netem:uav-1@1=5,loss=101": "loss PCT = 101 is outside [0, 100]",
            "netem:uav-1@1=5,jitter=1,jitter=2": "jitter given twice",
            "netem:uav-1@1": "no '=MS' value: expected netem:HOST@T=MS[,jitter=MS][,loss=PCT]",
            "partition:uav-1@1": "no '+D' duration",
            "partition:uav-1@1+0": "duration D = 0 is not positive",
            "partition:plant@1+1": "unknown host 'plant'",
        }
        for text, message in cases.items():
            with self.subTest(text=text):
                with self.assertRaises(UsageError) as caught:
                    self.parse(text)
                self.assertIn(message, str(caught.exception))
        with self.assertRaisesRegex(UsageError, "needs --hosts FILE"):
            fault.parse("partition:uav-1@1+1", SERVICES)
        with self.assertRaisesRegex(UsageError, "is a link fault"):
            fault.parse("netem:uav-1@1=5", SERVICES, process_only=True, hosts=HOSTS)


if __name__ == "__main__":
    unittest.main(verbosity=2)
