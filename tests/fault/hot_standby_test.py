"""Hot standby (lockstep, deploy/compose.standby.yaml): SIGKILL of a primary controller during
a push, with its backup running, on Cyclone DDS, on Fast DDS and mixed. No failsafe fires
and the flight equals the fault-free one (tandem-sim, which a lockstep run reproduces) bit for
bit: trajectory.csv is the same bytes; every process mapped the vendor it claims. Consumers on Fast DDS give
up a killed primary with its participant, whose short lease (control.standby.participant_lease_ms)
is what the Fast DDS cases rely on. The backups' experimental takeover (a raised ownership
strength, docs/failsafe.md) has its own cases: hot_standby_takeover_test.py."""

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


class StandbyFlights(t.AgainstTheSimulator):
    """The fault-free reference (tandem-sim) and fly(); the cases are in the subclasses."""

    SCENARIO = SCENARIO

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


class HotStandby(StandbyFlights):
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

    def test_every_primary_in_turn_mixed(self):
        # Position controller, attitude controller and allocator primaries killed one after the
        # other during the push; the position controller pair on Fast DDS.
        vendors = {"position-ctrl": "fastdds", "position-ctrl-backup": "fastdds", "force-bridge": "fastdds",
                   "admittance": "fastdds"}
        self.fly("mixed-all", vendors, {"position-ctrl": 2.8, "attitude-ctrl": 3.1, "allocator": 3.4})


if __name__ == "__main__":
    t.main()
