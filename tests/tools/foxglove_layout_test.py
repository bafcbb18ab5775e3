"""deploy/foxglove/tandem-layout.json, the Foxglove layout of docs/monitoring.md: every plotted
message path names a topic of docs/topics.md and a field of that topic's IDL type (index in
range); the 3D panel shows the bridge's derived channels; the Teleop panel publishes a Twist's
linear axes, the ones the bridge turns into a push; every panel of the layout tree has its
configuration and every configuration is in the tree."""
from __future__ import annotations

import json
import os
import re
import sys
import unittest
from pathlib import Path

SOURCE = Path(os.environ.get("TANDEM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(SOURCE / "tools" / "idlgen"))
import idlparse  # noqa: E402

LAYOUT = SOURCE / "deploy" / "foxglove" / "tandem-layout.json"
PATH = re.compile(r"^(?P<topic>[a-z_/0-9]+)\.(?P<field>[a-z_0-9]+)(?:\[(?P<index>\d+)\])?$")


def topic_types() -> dict[str, str]:
    """Topic -> scoped type, from docs/topics.md's table."""
    rows = re.findall(r"^\| `(tandem/[a-z_/]+)` \| `([a-z]+::[A-Za-z]+)` \|", (SOURCE / "docs" / "topics.md").read_text(), re.M)
    return dict(rows)


def panels(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return panels(node["first"]) + panels(node["second"])


class Layout(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.layout = json.loads(LAYOUT.read_text())
        cls.types = topic_types()
        cls.structs = {s.scoped: s for s in idlparse.parse_files(sorted(str(p) for p in (SOURCE / "idl" / "tandem").glob("*.idl")))}

    def test_the_table_of_topics_is_read(self):
        self.assertEqual(self.types["tandem/state"], "tandem::PlantState")
        self.assertGreaterEqual(len(self.types), 13)

    def test_every_plotted_path_is_a_field_of_its_topic(self):
        paths = [p["value"] for key, config in self.layout["configById"].items() if key.startswith("Plot!")
                 for p in config["paths"]]
        self.assertGreaterEqual(len(paths), 20)
        for value in paths:
            m = PATH.match(value)
            self.assertIsNotNone(m, f"{value}: not TOPIC.FIELD[INDEX]")
            self.assertIn(m["topic"], self.types, f"{value}: no such topic in docs/topics.md")
            struct = self.structs[self.types[m["topic"]]]
            fields = {f.name: f for f in struct.fields}
            self.assertIn(m["field"], fields, f"{value}: {struct.scoped} has no field {m['field']}")
            field = fields[m["field"]]
            self.assertEqual(field.idl_type, "double", f"{value}: not a number to plot")
            if m["index"] is not None:
                self.assertIsNotNone(field.array, f"{value}: {m['field']} is not an array")
                self.assertLess(int(m["index"]), field.array, f"{value}: index out of range")
            else:
                self.assertIsNone(field.array, f"{value}: an array needs an index")

    def test_paper_fig5_signals_are_plotted(self):
        paths = {p["value"] for key, config in self.layout["configById"].items() if key.startswith("Plot!")
                 for p in config["paths"]}
        for i in range(3):
            for value in (f"tandem/state.position_m[{i}]", f"tandem/reference.position_m[{i}]",
                          f"tandem/state.velocity_mps[{i}]", f"tandem/reference.velocity_mps[{i}]",
                          f"tandem/state.attitude_rad[{i}]"):
                self.assertIn(value, paths)

    def test_the_3d_panel_and_teleop(self):
        config = self.layout["configById"]
        self.assertEqual(set(config["3D!tandem"]["topics"]), {"/scene", "/tf"})
        self.assertEqual(config["3D!tandem"]["followTf"], "payload")
        teleop = config["Teleop!push"]
        fields = {teleop[b]["field"] for b in ("upButton", "downButton", "leftButton", "rightButton")}
        self.assertTrue(fields <= {"linear-x", "linear-y", "linear-z"}, fields)
        self.assertGreaterEqual(teleop["publishRate"], 5, "slower than the bridge's --teleop-hold-s keeps a push on")

    def test_the_tree_and_the_configurations_agree(self):
        self.assertEqual(sorted(panels(self.layout["layout"])), sorted(self.layout["configById"]))


if __name__ == "__main__":
    unittest.main()
