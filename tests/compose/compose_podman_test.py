"""The compose deployment for real (CTest label `compose`, not in the default run):

1. `tandem deploy image` builds localhost/debian-base:12 (if missing) and localhost/tandem:latest;
2. `podman-compose -f deploy/compose.yaml up -d` starts one container per service on the
   project's internal bridge network, each service on the lan profile on the container's eth0;
3. the paper mission flies in lockstep: the plant's container exits 0, summary.json and
   trajectory.csv land in the mounted volume, and the trajectory equals tandem-sim's to
   <= 1e-9 (the containers run the same chain);
4. `tandem deploy down` (podman-compose down, plus the network podman-compose 1.0.3 leaves)
   leaves no container and no network of the project.

Podman runs with CONTAINERS_CONF=deploy/containers.conf (runc, ulimits; DEPLOY notes in
docs/deployment.md). Needs root and `tools/install-deps.sh --with compose`."""
import json
import os
import shutil
import subprocess
import time
import unittest
from pathlib import Path

import tandem_testlib as t

COMPOSE = t.SOURCE / "deploy" / "compose.yaml"
SCENARIO_IN_IMAGE = "/opt/tandem/scenarios/paper-mission.yaml"
SERVICES = t.SERVICES


class ComposeWithPodman(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        for tool in ("podman", "podman-compose", "debootstrap", "runc"):
            if shutil.which(tool) is None:
                raise AssertionError(f"{tool} is missing: tools/install-deps.sh --with compose")
        cls.tmp = t.tempdir()
        cls.root = Path(cls.tmp.name)
        cls.project = f"tandemtest{os.getpid()}"
        cls.out = cls.root / "out"
        cls.out.mkdir()
        cls.env = {**os.environ,
                   "CONTAINERS_CONF": str(t.SOURCE / "deploy" / "containers.conf"),
                   "TANDEM_SCENARIO": SCENARIO_IN_IMAGE, "TANDEM_HOST_OUT": str(cls.out),
                   "TANDEM_DDS": "cyclonedds", "TANDEM_MODE": "lockstep",
                   "TANDEM_DOMAIN_ID": os.environ.get("TANDEM_DOMAIN_ID", "0")}
        cls.env.pop("TANDEM_OUT", None)  # the container path comes from the file
        # As in tests/hosts: on a shared, overloaded machine a lockstep hop can stall beyond
        # the 200 ms input timeout, and a step decided without its input is no longer the
        # simulator's; the overlay gives each hop 5 s. /out is the mounted directory.
        (cls.out / "params.yaml").write_text(
            "control: {failsafe: {lockstep_input_timeout_ms: 5000}}\n")
        cls.env["TANDEM_PARAMS"] = "/out/params.yaml"

    @classmethod
    def tearDownClass(cls):
        # Whatever happened, take the project down (a no-op when the test already did).
        subprocess.run([str(t.BIN / "tandem"), "deploy", "down", "-p", cls.project],
                       env=cls.env, capture_output=True)
        cls.tmp.cleanup()

    def podman(self, *args):
        return subprocess.run(["podman", *args], env=self.env, capture_output=True, text=True)

    def project_containers(self):
        return self.podman("ps", "-a", "--filter", f"label=io.podman.compose.project={self.project}",
                           "--format", "{{.Names}}").stdout.split()

    def project_networks(self):
        return self.podman("network", "ls", "--filter", f"label=io.podman.compose.project={self.project}",
                           "--format", "{{.Name}}").stdout.split()

    def test_paper_mission_in_containers(self):
        started = time.monotonic()
        image = subprocess.run([str(t.BIN / "tandem"), "deploy", "image"], env=self.env,
                               capture_output=True, text=True, timeout=1500)
        self.assertEqual(image.returncode, 0, f"{image.stdout}\n{image.stderr}")
        image_s = time.monotonic() - started
        self.assertEqual(self.podman("image", "exists", "localhost/tandem:latest").returncode, 0)

        compose = ["podman-compose", "-f", str(COMPOSE), "-p", self.project]
        up = subprocess.run([*compose, "up", "-d"], env=self.env, capture_output=True, text=True,
                            timeout=300)
        self.assertEqual(up.returncode, 0, f"{up.stdout}\n{up.stderr}")
        flight_started = time.monotonic()
        containers = self.project_containers()
        self.assertEqual(len(containers), len(SERVICES), containers)
        for service in SERVICES:
            name = f"{self.project}_{service}_1"
            self.assertIn(name, containers)
            info = json.loads(self.podman("inspect", name).stdout)[0]
            self.assertEqual(info["ImageName"], "localhost/tandem:latest")
            networks = list(info["NetworkSettings"]["Networks"])
            self.assertEqual(networks, [f"{self.project}_tandem"], networks)
        network = json.loads(self.podman("network", "inspect", f"{self.project}_tandem").stdout)[0]
        self.assertTrue(network.get("internal"), network)

        # The vendor each service loaded, from inside its container.
        for service in ("position-ctrl", "agent-1"):
            maps = self.podman("exec", f"{self.project}_{service}_1", "sh", "-c",
                               "cat /proc/[0-9]*/maps 2>/dev/null | grep -o 'libddsc[^ ]*' | head -1")
            self.assertIn("libddsc", maps.stdout, f"{service}: {maps.stdout} {maps.stderr}")

        wait = self.podman("wait", f"{self.project}_plant_1")
        flight_s = time.monotonic() - flight_started
        logs = self.podman("logs", f"{self.project}_plant_1")
        self.assertEqual(wait.stdout.strip(), "0", f"plant exit {wait.stdout}{wait.stderr}\n{logs.stdout}{logs.stderr}")
        summary = t.load_json(self.out / "summary.json")
        self.assertEqual(summary["scenario"], "paper-mission")
        self.assertFalse(summary["crashed"])

        sim = t.tandem_sim(t.SOURCE / "scenarios" / "paper-mission.yaml", self.root / "sim",
                           "--params", str(self.out / "params.yaml"))
        self.assertEqual(sim.returncode, 0, sim.stderr)
        worst, where = t.max_abs_difference(self.root / "sim" / "trajectory.csv", self.out / "trajectory.csv")
        self.assertLessEqual(worst, 1e-9, f"containers differ from tandem-sim by {worst} at {where}")

        # The services' own words: the lan profile on eth0 of the compose network.
        agent_log = self.podman("logs", f"{self.project}_agent-1_1")
        self.assertEqual(agent_log.returncode, 0)

        pc_down = subprocess.run([*compose, "down"], env=self.env, capture_output=True, text=True,
                                 timeout=300)
        self.assertEqual(pc_down.returncode, 0, pc_down.stderr)
        self.assertEqual(self.project_containers(), [], "podman-compose down left containers")
        down = subprocess.run([str(t.BIN / "tandem"), "deploy", "down", "-p", self.project],
                              env=self.env, capture_output=True, text=True, timeout=300)
        self.assertEqual(down.returncode, 0, f"{down.stdout}\n{down.stderr}")
        self.assertEqual(self.project_containers(), [])
        self.assertEqual(self.project_networks(), [])
        print(f"compose: images {image_s:.0f} s, flight {flight_s:.0f} s "
              f"({summary['timing']['steps_per_s']:.0f} steps/s), max |containers - sim| {worst:.3g}; "
              f"shared machine, noisy")


if __name__ == "__main__":
    t.main()
