"""Hot standby with the backups' experimental takeover (a raised ownership strength,
docs/failsafe.md, "Takeover"), lockstep: SIGKILL of a primary during a push, each backup takes
over after its primary's kill, no failsafe and the flight equals the fault-free one bit for
bit (hot_standby_test.StandbyFlights.fly).

The takeover is off by default and these cases are skipped (CTest shows this test as
skipped) unless TANDEM_STANDBY_TAKEOVER=1: under load a backup took over before the kill, and
once a rotor command was held (docs/failsafe.md)."""
import datetime
import os
import unittest

import tandem_testlib as t
from hot_standby_test import ALL_FAST, FAST_CONSUMERS, StandbyFlights

# Without the short participant lease, so that the takeover is what the Fast DDS readers follow.
TAKEOVER = ["--set", "control.standby.takeover_after_ms=40", "--set", "control.standby.participant_lease_ms=0"]


@unittest.skipUnless(os.environ.get("TANDEM_STANDBY_TAKEOVER") == "1",
                     "the takeover is experimental and off by default: under load a backup took over "
                     "before the kill, and once a rotor command was held (docs/failsafe.md); "
                     "TANDEM_STANDBY_TAKEOVER=1 runs it")
class HotStandbyTakeover(StandbyFlights):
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


def log_wall_time(line: str, near: float) -> float:
    """The wall time of a service log line ("[HH:MM:SS.mmm] ..." local time) on the day of
    the wall time `near`."""
    clock = datetime.datetime.strptime(line[1:13], "%H:%M:%S.%f").time()
    day = datetime.datetime.fromtimestamp(near)
    stamp = datetime.datetime.combine(day.date(), clock).timestamp()
    return stamp + 86400 if stamp < near - 43200 else stamp   # a line just past midnight


if __name__ == "__main__":
    t.main()
