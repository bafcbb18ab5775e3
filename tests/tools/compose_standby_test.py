"""deploy/compose.standby.yaml is the default system plus three backups: every service of
deploy/compose.yaml appears in it unchanged but for control.standby.enabled=true (the plant
also waits for the backups), each backup runs its primary's executable with --role backup, and
the default file has neither backups nor hot standby."""

import os
import sys
import unittest

SOURCE_DIR = os.environ.get("TANDEM_SOURCE_DIR") or os.path.abspath(
    os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(SOURCE_DIR, "tools"))

from tandem_cli import compose  # noqa: E402

ENV = {"TANDEM_SCENARIO": "/s.yaml", "TANDEM_PARAMS": "/p.yaml", "TANDEM_MODE": "lockstep",
       "TANDEM_OUT": "/out", "TANDEM_DOMAIN_ID": "7"}
PRIMARIES = ["position-ctrl", "attitude-ctrl", "allocator"]
ENABLE = ["--set", "control.standby.enabled=true"]


def load(name):
    return compose.load_compose(os.path.join(SOURCE_DIR, "deploy", name), ENV)


class StandbyCompose(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.default = load("compose.yaml")
        cls.standby = load("compose.standby.yaml")

    def test_default_system_has_no_backups(self):
        self.assertEqual(len(self.default.services), 8)
        for service in self.default.services.values():
            self.assertNotIn("backup", " ".join(service.command))
            self.assertNotIn("standby", " ".join(service.command))

    def test_every_service_enables_hot_standby(self):
        for name, service in self.standby.services.items():
            at = 3 if name.endswith("-backup") else 1
            self.assertEqual(service.command[at:at + 2], ENABLE, name)

    def test_every_default_service_is_unchanged(self):
        for name, service in self.default.services.items():
            if name == self.default.plant():
                continue
            other = self.standby.services[name]
            self.assertEqual(other.command[:1] + other.command[3:], service.command,
                             f"{name}'s command differs between compose.yaml and compose.standby.yaml")
            self.assertEqual((other.environment, other.depends_on, other.restart, other.tandem),
                             (service.environment, service.depends_on, service.restart, service.tandem), name)

    def test_backups_run_their_primary_as_backup(self):
        backups = {name for name in self.standby.services if name not in self.default.services}
        self.assertEqual(backups, {p + "-backup" for p in PRIMARIES})
        for primary in PRIMARIES:
            backup = self.standby.services[primary + "-backup"]
            main = self.standby.services[primary]
            self.assertEqual(backup.command[0], main.command[0])
            self.assertEqual(backup.command[1:3], ["--role", "backup"])
            self.assertEqual(backup.command[3:], main.command[1:], "the backup's options differ from its primary's")
            self.assertEqual(backup.environment, main.environment)
            self.assertEqual(backup.restart, main.restart)

    def test_plant_waits_for_every_service_and_starts_last(self):
        plant = self.standby.services[self.standby.plant()]
        default_plant = self.default.services[self.default.plant()]
        command = plant.command[:1] + plant.command[3:]
        self.assertEqual(command[:len(default_plant.command)], default_plant.command)
        extra = command[len(default_plant.command):]
        self.assertEqual(extra[0], "--expect")
        others = [n for n in self.standby.services if n != self.standby.plant()]
        self.assertEqual(sorted(extra[1].split(",")), sorted(others))
        self.assertEqual(sorted(plant.depends_on), sorted(others))
        self.assertEqual(self.standby.start_order()[-1], self.standby.plant())


if __name__ == "__main__":
    unittest.main(verbosity=2)
