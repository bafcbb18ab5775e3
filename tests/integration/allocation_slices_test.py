"""Each agent receives only its own slice of u_d*: the allocator writes UAV i's allocation on
tandem/allocation/uav<i> and agent i reads only that topic. In a lockstep run on Fast DDS only,
Cyclone DDS only and mixed (each process maps its vendor's library), every agent received
exactly one allocation per step, all of its own UAV, and none of another UAV's (when all
agents read one tandem/allocation topic, each received and dropped (N - 1) x steps of them);
nothing was rejected and the trajectory still equals tandem-sim's bit for bit. A fault on
tandem/allocation applies to every slice (a 50 % drop takes about half of each agent's
allocations in the window). The monitor's `echo tandem/allocation` shows every UAV's slice."""
import json
import re
import subprocess
from pathlib import Path

import tandem_testlib as t

AGENTS = {"agent-1": 1, "agent-2": 2}
SCENARIO = """
name: slices
duration_s: 2.5
takeoff: {altitude_m: 1.0, duration_s: 1.0}
forces:
  - {start_s: 1.2, duration_s: 0.8, force_n: [3.0, 0.0, 0.0]}
"""
DROP = "drop:tandem/allocation@1.5+0.1=0.5"
RECEIVED = re.compile(r"allocations received: (\d+) of UAV (\d+), (\d+) of other UAVs")


class EachAgentItsOwnSlice(t.AgainstTheSimulator):
    SCENARIO = SCENARIO

    def fly(self, name: str, expected_vendor: dict[str, str], *extra: str) -> Path:
        out = self.root / name
        res = t.tandem_run(self.scenario, out, "--mode", "lockstep", "--log-level", "info", *extra)
        self.assertEqual(res.returncode, 0, f"tandem run failed:\n{res.stdout}\n{res.stderr}")
        t.assert_vendor_libraries(self, t.load_json(out / "processes.json"), lambda p: expected_vendor[p["name"]])
        return out

    def received(self, out: Path, agent: str) -> tuple[int, int, int]:
        """(own UAV's allocations, that UAV, other UAVs' allocations) from the agent's last words."""
        log = (out / "logs" / f"{agent}.log").read_text()
        m = RECEIVED.search(log)
        self.assertIsNotNone(m, f"{agent}: no 'allocations received' line in its log: ...{log[-600:]}")
        return int(m[1]), int(m[2]), int(m[3])

    def check_own_slice_only(self, out: Path):
        summary = t.load_json(out / "summary.json")
        steps = summary["steps"]
        self.assertGreater(steps, 2000)
        for agent, uav in AGENTS.items():
            own, of_uav, others = self.received(out, agent)
            print(f"{out.name} {agent}: {own} allocations of UAV {of_uav}, {others} of other UAVs, {steps} steps")
            self.assertEqual(of_uav, uav)
            self.assertEqual(others, 0, f"{agent} received other UAVs' allocations")
            self.assertEqual(own, steps, f"{agent}: not one allocation per step")
            self.assertEqual(summary["samples_rejected"].get(agent, 0), 0, summary["samples_rejected"])

    def check_vendor(self, name: str, vendors: dict[str, str], *args: str):
        out = self.fly(name, vendors, *args)
        t.assert_same_trajectory(self, self.reference, out / "trajectory.csv")
        self.check_own_slice_only(out)

    def test_fastdds(self):
        self.check_vendor("fast", {s: "fastdds" for s in t.SERVICES}, "--dds", "fastdds")

    def test_cyclonedds(self):
        self.check_vendor("cyclone", {s: "cyclonedds" for s in t.SERVICES}, "--dds", "cyclonedds")

    def test_mixed_allocator_and_agents(self):
        # The allocator on Cyclone DDS writes agent-1's slice to Fast DDS, agent-2's to Cyclone DDS.
        vendors = {s: "fastdds" for s in t.SERVICES}
        vendors.update({"allocator": "cyclonedds", "agent-2": "cyclonedds"})
        self.check_vendor("mixed", vendors, "--dds", "fastdds", "--dds-of", "allocator=cyclonedds",
                          "--dds-of", "agent-2=cyclonedds")

    def test_fault_on_the_allocation_applies_to_every_slice(self):
        out = self.fly("cyclone-drop", {s: "cyclonedds" for s in t.SERVICES}, "--dds", "cyclonedds", "--fault", DROP)
        steps = t.load_json(out / "summary.json")["steps"]
        received = {agent: self.received(out, agent) for agent in AGENTS}
        print(f"{DROP}: {received}, {steps} steps")
        for agent, (own, _, others) in received.items():
            # About half of the window's 100 allocations, lost from each agent's own slice.
            self.assertLess(own, steps - 25, f"{agent}: its slice lost too little ({received})")
            self.assertGreater(own, steps - 75, f"{agent}: its slice lost too much ({received})")
            self.assertEqual(others, 0)

    def test_monitor_echoes_every_slice(self):
        # A realtime flight long enough to echo from; the monitor joins it on the same domain.
        long_scenario = t.write_scenario(self.root, SCENARIO.replace("duration_s: 2.5", "duration_s: 6.0"), "long.yaml")
        run = subprocess.Popen([str(t.BIN / "tandem"), "run", "--scenario", str(long_scenario),
                                "--out", str(self.root / "echo"), "--mode", "realtime", "--dds", "cyclonedds"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            res = t.run([str(t.BIN / "tandem"), "monitor", "--dds", "cyclonedds", "--json", "echo",
                         "tandem/allocation", "--count", "40", "--timeout-s", "30"], timeout=90)
        finally:
            out, err = run.communicate(timeout=120)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertEqual(run.returncode, 0, out + err)
        samples = [json.loads(line) for line in res.stdout.splitlines() if line.strip()]
        self.assertEqual(len(samples), 40)
        self.assertEqual({s["uav_id"] for s in samples}, set(AGENTS.values()))


if __name__ == "__main__":
    t.main()
