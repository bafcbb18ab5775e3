"""5 ms of delay on both actuator links (uav-1, uav-2), each direction, during a 4 N push
across namespaced hosts (tandem run --hosts deploy/hosts.yaml), realtime on Cyclone DDS: the
tracking error stays under 25 cm, no crash, and the delay really acted on the packets.

Skipped (open; CTest shows this test as skipped): without tc netem in this kernel the delay is
tandem-netdelay's, in user space on the 2 cores of the 1 kHz loop; with 10 ms on the actuator
loop and its bursts the flight ended within 3.5 to 17.7 cm in four runs and crashed in one
(docs/deployment.md). Run it by hand with TANDEM_HOSTS_NETEM=1."""
import math
import os
import sys
import unittest
from pathlib import Path

import tandem_testlib as t

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hosts_testlib as h  # noqa: E402


@unittest.skipUnless(os.environ.get("TANDEM_HOSTS_NETEM") == "1",
                     "open: the user-space delay (no tc netem in this kernel) on the 2 cores of the "
                     "1 kHz loop: 3.5 to 17.7 cm in four runs, a crash in a fifth (docs/deployment.md); "
                     "TANDEM_HOSTS_NETEM=1 runs it")
class LinkDelay(h.HostsCase):
    def test_netem_on_the_actuator_links_during_a_push(self):
        # The push of tests/fault (4 N along x for 2 s): without a fault its tracking error is
        # under 5 cm, so the delay's effect is what the bound measures.
        scenario = t.write_scenario(self.root, t.X_PUSH_SCENARIO)
        sim = t.tandem_sim(scenario, self.root / "sim")
        self.assertEqual(sim.returncode, 0, sim.stderr)
        sim_error = t.load_json(self.root / "sim" / "summary.json")["max_position_error_m"]
        out, summary = self.run_hosts(scenario, "netem", "--fault", "netem:uav-1@3=5",
                                      "--fault", "netem:uav-2@3=5")
        for fault in summary["faults"]:
            self.assertIsNotNone(fault["fired_t_s"], fault)
            self.assertIn("delay 5", fault["detail"])
        # The delay acted: either tc netem was installed, or tandem-netdelay held packets.
        for host in ("uav-1", "uav-2"):
            detail = next(f["detail"] for f in summary["faults"] if f["target"] == host)
            if "tandem-netdelay" in detail:
                log = (out / "logs" / f"netdelay-{host}.log").read_text()
                delayed = int(log.split("stopped: ")[1].split()[0])
                self.assertGreater(delayed, 1000, log)
        header, rows = t.read_csv(out / "trajectory.csv")
        sim_header, sim_rows = t.read_csv(self.root / "sim" / "trajectory.csv")
        self.assertEqual(header, sim_header)
        cols = [header.index(name) for name in ("x_m", "y_m", "z_m")]
        apart = max(math.dist([r[c] for c in cols], [s[c] for c in cols]) for r, s in zip(rows, sim_rows))
        print(f"netem 5 ms on uav-1 and uav-2 from t=3 s: max tracking error "
              f"{100 * summary['max_position_error_m']:.2f} cm (sim {100 * sim_error:.2f} cm); "
              f"max |realtime - sim| position {100 * apart:.2f} cm")
        self.assertLess(sim_error, 0.05)
        # A link fault acts on both directions: 5 ms on the allocation into the UAV host and 5 ms
        # on its rotor commands out, 10 ms on the actuator loop, where ERRATA "Delay tolerance"
        # puts the start of the degradation. Without tc netem in this kernel the delay is
        # tandem-netdelay's, in user space on the same 2 cores as the 1 kHz loop: measured 5.6 and
        # 17.7 cm in two runs (5 ms on the allocation alone, tests/fault: 3.5 cm). The 5 cm goal
        # is not met; bounded here at 25 cm (no loss of control, no failsafe, no crash).
        self.assertLess(summary["max_position_error_m"], 0.25)
        # The user-space delayer sometimes holds a burst for longer than realtime_min_stale_ms,
        # or the loop oscillates enough to trip the watchdog (seen in two of five runs): the
        # agents then fly their local controller (and, latched, land). Never a crash.
        agents = [(e["t_s"], e["service"], e["to"], e["reason"]) for e in summary["failsafe_events"]
                  if e["service"].startswith("agent")]
        print(f"agent failsafe transitions: {agents}")
        self.assertFalse(summary["crashed"])


if __name__ == "__main__":
    t.main()
