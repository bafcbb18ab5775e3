"""The IDL's enums as the Python tools read them (tools/idlgen/idlparse.py, tools/tandem_cli/idl.py)."""
import os
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ.get("TANDEM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(SOURCE / "tools"))
sys.path.insert(0, str(SOURCE / "tools" / "idlgen"))
import idlparse  # noqa: E402
from tandem_cli import idl, verdict  # noqa: E402


def parse(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "x.idl"
        path.write_text(text)
        return idlparse.parse_model([str(path)])


class RepositoryEnums(unittest.TestCase):
    def test_the_modes_are_named_as_the_services_report_them(self):
        self.assertEqual(idl.enum("RotorMode").names,
                         ["normal", "emergency", "hold", "ramp-down", "handback", "ready"])
        self.assertEqual(idl.value("MissionPhase", "interactive"), 2)
        self.assertIn("state-lost", idl.enum("FailsafeMode").names)
        self.assertIn("land-lost-uav-at-rest", idl.enum("FailsafeMode").names)

    def test_the_verdicts_states_are_failsafe_modes(self):
        modes = set(idl.enum("FailsafeMode").names)
        self.assertTrue(verdict.FOLLOWING <= modes, verdict.FOLLOWING - modes)
        self.assertTrue(verdict.PATH_NEUTRAL <= modes)
        self.assertEqual(verdict.PHASE_LANDING, idl.value("MissionPhase", "landing"))

    def test_a_name_the_idl_does_not_have_is_refused(self):
        with self.assertRaisesRegex(KeyError, "'hold-position' is not a tandem::FailsafeMode"):
            idl.names("FailsafeMode", "normal", "hold-position")
        with self.assertRaisesRegex(KeyError, "no enum 'Nope'"):
            idl.enum("Nope")

    def test_the_generated_header_has_the_same_names(self):
        build = os.environ.get("TANDEM_BUILD_DIR")
        if not build:
            self.skipTest("TANDEM_BUILD_DIR is not set (CTest sets it)")
        header = (Path(build) / "idl" / "include" / "tandem" / "msg" / "enums.hpp").read_text()
        for e in idl.enums().values():
            names = ", ".join(f'"{n}"' for n in e.names)
            self.assertIn(f"kNames = {{{names}}};", header, e.scoped)


class Parser(unittest.TestCase):
    def test_enums_and_structs_are_both_parsed(self):
        structs, enums = parse("module m { enum Color { COLOR_RED, COLOR_DARK_BLUE }; "
                               "@final struct S { uint8 color; }; };")
        self.assertEqual([s.scoped for s in structs], ["m::S"])
        self.assertEqual(enums[0].scoped, "m::Color")
        self.assertEqual(enums[0].identifiers, ["red", "dark_blue"])
        self.assertEqual(enums[0].names, ["red", "dark-blue"])
        self.assertEqual(enums[0].value("dark-blue"), 1)

    def test_an_enumerator_declared_twice_in_a_module_is_an_error(self):
        with self.assertRaisesRegex(idlparse.IdlError, "enumerator A_X of enum B is declared twice"):
            parse("module m { enum A { A_X, A_Y }; enum B { A_X, B_Y }; };")

    def test_an_empty_enum_is_an_error(self):
        with self.assertRaisesRegex(idlparse.IdlError, "enum E has no enumerators"):
            parse("module m { enum E { }; };")


if __name__ == "__main__":
    unittest.main()
