"""Hot standby (lockstep, deploy/compose.standby.yaml): SIGKILL of a primary controller during
a push, with its backup running, on Cyclone DDS, on Fast DDS and mixed. No failsafe fires
and the flight equals the fault-free one (tandem-sim, which a lockstep run reproduces) bit for
bit: trajectory.csv is the same bytes; every process mapped the vendor it claims. Consumers on Fast DDS give
up a killed primary with its participant, whose short lease (control.standby.participant_lease_ms)
is what the Fast DDS cases rely on. The backups' experimental takeover (a raised ownership
strength, docs/failsafe.md) has its own cases, run with TANDEM_STANDBY_TAKEOVER=1 only."""
import datetime
import os
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: hot-standby
duration_s: 4.5
takeoff: {altitude_m: 1.5, duration_s: 2.0}
forces:
  - {start_s: 2.5, duration_s: 1.5, force_n: [4.0, 0.0, 0.0]}
"""
COMPOSE = t.SOURCE / "deploy" / "compose.standby.yaml"
BACKUPS = ["position-ctrl-backup", "attitude-ctrl-backup", "allocator-backup"]
ALL_FAST = {s: "fastdds" for s in t.SERVICES + BACKUPS}
# The consumers of the standby topics on Fast DDS; the position pair on Cyclone DDS, the
# attitude primary on Cyclone DDS and its backup on Fast DDS.
FAST_CONSUMERS = dict(ALL_FAST, **{"position-ctrl": "cyclonedds", "position-ctrl-backup": "cyclonedds",
                                   "attitude-ctrl": "cyclonedds"})
# The backups' takeover (docs/failsafe.md, "Takeover"): off by default. Without the short
# participant lease, so that the takeover is what the Fast DDS readers follow.
TAKEOVER = ["--set", "control.standby.takeover_after_ms=40", "--set", "control.standby.participant_lease_ms=0"]


class HotStandby(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = t.tempdir()
        cls.root = Path(cls.tmp.name)
        cls.scenario = t.write_scenario(cls.root, SCENARIO)
        sim = t.tandem_sim(cls.scenario, cls.root / "sim")
        assert sim.returncode == 0, sim.stderr
        cls.reference = cls.root / "sim" / "trajectory.csv"

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def fly(self, name: str, vendors: dict[str, str], kills: dict[str, float], extra=()):
        out = self.root / name
        args = list(extra) + sum((["--dds-of", f"{s}={v}"] for s, v in vendors.items()), [])
        args += sum((["--fault", f"kill:{s}@{at}"] for s, at in kills.items()), [])
        res = t.tandem_run(self.scenario, out, "--compose", str(COMPOSE), "--mode", "lockstep", *args, timeout=600)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        summary = t.load_json(out / "summary.json")
        for fault in summary["faults"]:
            self.assertIsNotNone(fault["fired_t_s"], f"the kill never fired: {fault}")
            self.assertIn("SIGKILL", fault["detail"])
        self.assertEqual(summary["failsafe_events"], [], "a failsafe fired although a backup was running")
        self.assertEqual(summary["missing_rotor_commands"], 0, "the plant had to hold a rotor command")
        self.assertFalse(summary["crashed"], summary)
        # The kill really happened and the backup really flew on: the primary died by SIGKILL,
        # its backup ran to the end, on the vendor it claims.
        procs = {p["name"]: p for p in t.load_json(out / "processes.json")}
        self.assertEqual(sorted(procs), sorted(t.SERVICES + BACKUPS))
        for service, p in procs.items():
            vendor = vendors.get(service, "cyclonedds")
            self.assertEqual(p["vendor"], vendor, p)
            self.assertIn(t.VENDOR_LIBRARY[vendor], p["dds_library"] or "", p)
        for killed in kills:
            self.assertEqual(procs[killed]["signal"], "SIGKILL", procs[killed])
            self.assertIsNone(procs[killed + "-backup"]["signal"], procs[killed + "-backup"])
        # Bit for bit with the fault-free flight; if not, the largest difference for the message.
        where = t.first_text_difference(self.reference, out / "trajectory.csv")
        if where is not None:
            worst, at = t.max_abs_difference(self.reference, out / "trajectory.csv")
            self.fail(f"{name}: kills {kills}: differs from the fault-free flight, first at {where}; "
                      f"largest difference {worst:.3g} at {at}")
        print(f"{name}: kills {kills}: no failsafe, the same bytes as the fault-free flight")

    def test_attitude_ctrl_cyclonedds(self):
        self.fly("cyclone", {}, {"attitude-ctrl": 3.0})

    def test_attitude_ctrl_mixed(self):
        # The primary on Fast DDS, its backup and the consumers of the standby topics on
        # Cyclone DDS (which give up a dead owner after its lease), and more of the chain on
        # Fast DDS.
        vendors = {"attitude-ctrl": "fastdds", "force-bridge": "fastdds", "admittance": "fastdds",
                   "position-ctrl-backup": "fastdds"}
        self.fly("mixed", vendors, {"attitude-ctrl": 3.0})

    def test_attitude_ctrl_fastdds(self):
        # Every process on Fast DDS: its readers keep a killed owner until the owner's
        # participant is gone, one short participant lease after the kill.
        self.fly("fast", ALL_FAST, {"attitude-ctrl": 3.0})

    def test_every_primary_in_turn_fastdds_consumers(self):
        # The consumers of the standby topics on Fast DDS, the pairs mixed (FAST_CONSUMERS): a
        # Cyclone DDS primary's participant lease is the one Cyclone announces.
        self.fly("fast-consumers", FAST_CONSUMERS, {"position-ctrl": 2.8, "attitude-ctrl": 3.1, "allocator": 3.4})

    def test_takeover_attitude_ctrl_fastdds(self):
        self.fly_taking_over("takeover-fast", ALL_FAST, {"attitude-ctrl": 3.0})

    def test_takeover_every_primary_in_turn_fastdds_consumers(self):
        self.fly_taking_over("takeover-fast-consumers", FAST_CONSUMERS,
                             {"position-ctrl": 2.8, "attitude-ctrl": 3.1, "allocator": 3.4})

    def fly_taking_over(self, name: str, vendors: dict[str, str], kills: dict[str, float]):
        """fly() with the takeover on, and each killed primary's backup took over after the
        kill: the Fast DDS readers switched because the backup raised its strength. One flight:
        a backup that takes over before the kill (its primary lagged a step by the takeover
        time on a loaded machine) did not exercise the takeover, and the case fails: that is
        the open limit that keeps the takeover off (docs/failsafe.md)."""
        if os.environ.get("TANDEM_STANDBY_TAKEOVER") != "1":
            self.skipTest("the takeover is experimental and off by default: under load a backup took over "
                          "before the kill, and once a rotor command was held (docs/failsafe.md); "
                          "TANDEM_STANDBY_TAKEOVER=1 runs it")
        self.fly(name, vendors, kills, TAKEOVER)
        summary = t.load_json(self.root / name / "summary.json")
        killed_at = {f["target"]: f["wall_time"] for f in summary["faults"]}
        took_over = {}
        for primary in kills:
            backup = primary + "-backup"
            log = (self.root / name / "logs" / f"{backup}.log").read_text(errors="replace")
            line = next((l for l in log.splitlines() if "took over" in l), None)
            self.assertIsNotNone(line, f"{backup} never took over: {log[-2000:]}")
            took_over[primary] = log_wall_time(line, killed_at[primary])
        early = [p for p in kills if took_over[p] < killed_at[p]]
        self.assertEqual(early, [], f"the backups of {early} took over before their primary was killed "
                                    f"(it lagged under load): the takeover was not exercised")
        for p in kills:
            print(f"{name}: {p}-backup took over {1000 * (took_over[p] - killed_at[p]):.0f} ms after the kill")

    def test_every_primary_in_turn_mixed(self):
        # Position controller, attitude controller and allocator primaries killed one after the
        # other during the push; the position controller pair on Fast DDS.
        vendors = {"position-ctrl": "fastdds", "position-ctrl-backup": "fastdds", "force-bridge": "fastdds",
                   "admittance": "fastdds"}
        self.fly("mixed-all", vendors, {"position-ctrl": 2.8, "attitude-ctrl": 3.1, "allocator": 3.4})


def log_wall_time(line: str, near: float) -> float:
    """The wall time of a service log line ("[HH:MM:SS.mmm] ..." local time) on the day of
    the wall time `near`."""
    clock = datetime.datetime.strptime(line[1:13], "%H:%M:%S.%f").time()
    day = datetime.datetime.fromtimestamp(near)
    stamp = datetime.datetime.combine(day.date(), clock).timestamp()
    return stamp + 86400 if stamp < near - 43200 else stamp   # a line just past midnight


if __name__ == "__main__":
    unittest.main(verbosity=2)
