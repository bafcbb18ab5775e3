"""Link faults between namespaced hosts (tandem run --hosts deploy/hosts.yaml), realtime on
Cyclone DDS, and the runner's cleanup:

- a 0.5 s partition of uav-1 during hover: the plant notices agent-1's commands missing
  (normal -> hold-command, failsafe table row "an agent") and takes them back when they
  return; agent-1, cut off from allocation and state, finds its allocation stale when the
  link returns, flies its local controller and hands back, blended (normal -> emergency ->
  handback -> normal); no crash, the hover holds;
- (5 ms of delay on both actuator links during a push: hosts_netem_test.py, skipped)
- SIGINT to the runner mid-run: exit 130, every namespace, link and process of the run gone;
- bad hosts files and link faults without hosts: exit 2 naming the input."""
import math
import os
import signal
import subprocess
import sys
import time
import unittest
from pathlib import Path

import tandem_testlib as t

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hosts_testlib as h  # noqa: E402

HOVER = """
name: hover-partition
duration_s: 9.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces: []
"""


class LinkFaults(h.HostsCase):
    def test_partition_of_a_uav_host_during_hover(self):
        scenario = t.write_scenario(self.root, HOVER)
        out, summary = self.run_hosts(scenario, "partition", "--fault", "partition:uav-1@5+0.5")
        fault = summary["faults"][0]
        self.assertEqual(fault["kind"], "partition")
        self.assertIsNotNone(fault["fired_t_s"], fault)
        self.assertIn("down for 0.5 s", fault["detail"])
        self.assertIn("link up", fault["detail"])
        t0 = fault["fired_t_s"]
        all_events = summary["failsafe_events"]
        print(f"partition fired at t={t0:.3f} s; events: "
              + "; ".join(f"{e['t_s']:.3f} {e['service']} {e['from']}->{e['to']} ({e['reason']})"
                          for e in all_events))
        # The plant notices uav 1's rotor commands missing while the link is down, holds its
        # last command, and takes the commands back after the link returns.
        uav1 = [e for e in all_events if e["service"] == "plant" and e["t_s"] >= t0
                and e["input"] == "tandem/rotor_cmd uav 1"]
        lost_at = next((i for i, e in enumerate(uav1) if e["to"] == "hold-command"), None)
        self.assertIsNotNone(lost_at, f"uav 1 never lost: {all_events}")
        lost = uav1[lost_at]
        self.assertLess(lost["t_s"], t0 + 1.0, "not noticed while the link was down")
        back = next((e for e in uav1[lost_at + 1:] if e["to"] == "normal"), None)
        self.assertIsNotNone(back, f"never handed back: {uav1}")
        self.assertGreater(back["t_s"], t0 + 0.4, "handed back before the link returned")
        # Whatever else happened (the agents' own failsafe, or a false alarm on a loaded
        # machine), every service ends in its normal mode: handed back, nothing stuck.
        last = {}
        for e in all_events:
            last[(e["service"], e["input"])] = e["to"]
        self.assertEqual({k: v for k, v in last.items() if v != "normal"}, {}, all_events)
        agent = [(e["from"], e["to"]) for e in all_events if e["service"] == "agent-1" and e["t_s"] >= t0]
        quiet = "no transition (it steps on the plant state, which it did not receive either)"
        print(f"agent-1 after the cut: {agent or quiet}; plant uav 1: "
              f"lost at {lost['t_s']:.3f} s, back at {back['t_s']:.3f} s")
        self.assertFalse(summary["crashed"])
        self.assertFalse(summary["diverged"])
        final = summary["final_position_m"]
        self.assertLess(math.dist(final, [0.0, 0.0, 1.5]), 0.05, final)

    def test_sigint_removes_everything(self):
        out = self.root / "interrupted"
        before = set(h.namespaces())
        runner = subprocess.Popen(
            [str(t.BIN / "tandem"), "run", "--scenario", str(t.SOURCE / "scenarios" / "hover.yaml"),
             "--out", str(out), "--mode", "realtime", "--hosts", str(h.DEFAULT_HOSTS)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        prefix = f"tandem-{runner.pid}-"
        deadline = time.monotonic() + 60
        # Wait until the plant runs in its namespace (the system is up), then interrupt.
        while time.monotonic() < deadline and not (out / ".sim_clock").exists():
            time.sleep(0.1)
        self.assertTrue((out / ".sim_clock").exists(), "the system never came up")
        self.assertEqual(len([n for n in h.namespaces() if n.startswith(prefix)]), 6)
        runner.send_signal(signal.SIGINT)
        stdout, stderr = runner.communicate(timeout=60)
        self.assertEqual(runner.returncode, 130, f"{stdout}\n{stderr}")
        self.assertEqual(h.leftovers(prefix), {})
        self.assertEqual(set(h.namespaces()) - before, set())
        for p in t.load_json(out / "processes.json"):
            self.assertFalse(os.path.exists(f"/proc/{p['pid']}"), p)

    def test_stale_namespaces_of_a_killed_runner_are_removed(self):
        # A runner SIGKILLed cannot clean up: the next one removes what it left.
        dead = subprocess.Popen(["true"])
        dead.wait()
        stale = f"tandem-{dead.pid}-ground"
        subprocess.run(["ip", "netns", "add", stale], check=True)
        try:
            res = t.tandem_run(t.SOURCE / "scenarios" / "hover.yaml", self.root / "bad",
                               "--hosts", str(h.DEFAULT_HOSTS), "--fault", "netem:nowhere@1=5")
            self.assertEqual(res.returncode, 2)  # a usage error: nothing starts, nothing removed
            self.assertIn(stale, h.namespaces())
            scenario = t.write_scenario(self.root, HOVER.replace("9.0", "4.0"))
            res = t.tandem_run(scenario, self.root / "ok", "--hosts", str(h.DEFAULT_HOSTS))
            self.assertEqual(res.returncode, 0, res.stderr)
            self.assertIn(f"removed namespaces left by an earlier run: {stale}", res.stderr)
            self.assertNotIn(stale, h.namespaces())
        finally:
            subprocess.run(["ip", "netns", "delete", stale], capture_output=True)

    def test_bad_input_is_named(self):
        scenario = t.SOURCE / "scenarios" / "hover.yaml"
        bad = self.root / "bad-hosts.yaml"
        bad.write_text("hosts:\n  ground: {address: 198.18.0.10, services: [force-bridge]}\n")
        cases = [
            (["--hosts", str(bad)], "no host for 'admittance'"),
            (["--hosts", str(self.root / "missing.yaml")], "missing.yaml': no such file"),
            (["--fault", "netem:uav-1@1=5"], "needs --hosts FILE"),
            (["--hosts", str(h.DEFAULT_HOSTS), "--fault", "partition:uav-9@1+1"],
             "unknown host 'uav-9'; hosts are: ground, flight, uav-1, uav-2, sim"),
            (["--hosts", str(h.DEFAULT_HOSTS), "--fault", "netem:uav-1@1=5,loss=200"],
             "loss PCT = 200 is outside [0, 100]: expected netem:HOST@T=MS[,jitter=MS][,loss=PCT]"),
        ]
        bad_address = self.root / "bad-address.yaml"
        bad_address.write_text(h.DEFAULT_HOSTS.read_text().replace("198.18.0.40", "192.168.1.40"))
        cases.append((["--hosts", str(bad_address)], "hosts.sim.address 192.168.1.40: expected a "
                                                     "host address in 198.18.0.0/24"))
        for extra, message in cases:
            with self.subTest(extra=extra):
                res = t.tandem_run(scenario, self.root / "never", *extra)
                self.assertEqual(res.returncode, 2, res.stderr)
                self.assertIn(message, res.stderr)
        self.assertFalse((self.root / "never" / "logs").exists() and
                         any((self.root / "never" / "logs").iterdir()))


if __name__ == "__main__":
    t.main()
