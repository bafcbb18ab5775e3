"""`tandem campaign` without real flights: the verdict on synthetic trajectories, the cell
grid, the matrix and report, and the command end to end with a fake tandem-sim."""

import argparse
import json
import math
import os
import subprocess
import sys
import unittest

from runner_test import RUN_LIMIT_S, TOOLS_DIR, RunnerCase

sys.path.insert(0, TOOLS_DIR)

from tandem_cli import campaign, campaign_report, verdict  # noqa: E402
from tandem_cli.errors import UsageError  # noqa: E402

DURATION_S = 10.0


def flight(duration_s=DURATION_S, takeoff_s=2.0, landing_s=8.0, altitude_m=1.5,
           changes=None):
    """A synthetic 100 Hz flight: take off to altitude over takeoff_s, hold at the
    reference, land from landing_s at 0.3 m/s. changes(i, t, row) may edit each row."""
    columns = {name: [] for name in verdict.REQUIRED + ("vx_mps", "vy_mps")}
    z = 0.0
    for i in range(int(round(duration_s * 100)) + 1):
        t = i / 100
        if t < takeoff_s:
            phase, z, vz = 1, altitude_m * t / takeoff_s, altitude_m / takeoff_s
        elif t < landing_s:
            phase, z, vz = 2, altitude_m, 0.0
        else:
            phase, vz = 3, -0.3
            z = max(0.0, altitude_m - 0.3 * (t - landing_s))
            if z == 0.0:
                vz, phase = 0.0, 4
        row = {"t_s": t, "x_m": 0.0, "y_m": 0.0, "z_m": z, "vx_mps": 0.0, "vy_mps": 0.0,
               "vz_mps": vz, "phi_rad": 0.0, "theta_rad": 0.0, "x_ref_m": 0.0,
               "y_ref_m": 0.0, "z_ref_m": z, "phase": phase, "control_mode": 0}
        if changes:
            changes(i, t, row)
        for name, value in row.items():
            columns[name].append(float(value))
    return columns


SUMMARY = {"diverged": False, "crashed": False, "max_tilt_deg": 2.0,
           "touchdown_speed_mps": 0.3, "failsafe_events": []}


class VerdictTest(unittest.TestCase):
    def judge(self, columns, summary=None, exit_code=0):
        return verdict.verdict({**SUMMARY, **(summary or {})}, columns, exit_code, DURATION_S)

    def test_a_normal_flight_is_safe(self):
        result = self.judge(flight())
        self.assertTrue(result["safe"], result["reasons"])
        self.assertEqual(result["verdict"], "safe")
        self.assertAlmostEqual(result["figures"]["touchdown_speed_mps"], 0.3)
        self.assertEqual(result["figures"]["max_error_m"], 0.0)

    def test_a_failsafe_that_holds_and_lands_is_safe(self):
        # An agent's emergency controller from t = 4 s: holds within 0.3 m, then lands
        # softly during the interactive phase (ground contact under a failsafe is allowed).
        def hold_and_land(i, t, row):
            if t >= 4.0:
                row["control_mode"] = 1
                row["x_m"] = min(0.3, 0.1 * (t - 4.0))
                row["z_m"] = max(0.0, 1.5 - 0.4 * max(0.0, t - 5.0))
                row["vz_mps"] = -0.4 if row["z_m"] > 0 else 0.0
                row["phase"] = 2
        result = self.judge(flight(changes=hold_and_land),
                            {"touchdown_speed_mps": 0.4,
                             "failsafe_events": [{"t_s": 4.0, "service": "agent-1",
                                                  "from": "normal", "to": "emergency"}]})
        self.assertTrue(result["safe"], result["reasons"])
        self.assertAlmostEqual(result["figures"]["failsafe_engaged_t_s"], 4.0)
        self.assertAlmostEqual(result["figures"]["max_deviation_m"], 0.3)

    def test_a_crash(self):
        def tumble(i, t, row):
            if 5.0 <= t < 5.5:
                row["phi_rad"] = math.radians(40.0)
            if t >= 5.5:
                row["z_m"], row["vz_mps"] = 0.0, 0.0
            if 5.4 <= t < 5.5:
                row["vz_mps"] = -3.0
        result = self.judge(flight(changes=tumble), {"max_tilt_deg": 40.0})
        self.assertFalse(result["safe"])
        self.assertEqual(result["failed"], ["tilt", "ground-contact", "touchdown"])
        self.assertGreater(result["figures"]["max_tilt_deg"], 30.0)
        self.assertAlmostEqual(result["figures"]["touchdown_speed_mps"], 3.0)

    def test_a_fly_away_under_a_failsafe(self):
        def drift(i, t, row):
            if t >= 4.0:
                row["control_mode"] = 1
                row["x_m"] = 0.5 * (t - 4.0)  # 1 m after 2 s, 2 m at the end of the hold
        result = self.judge(flight(changes=drift, landing_s=9.0))
        self.assertFalse(result["safe"])
        self.assertEqual(result["failed"], ["fly-away"])
        self.assertIn("horizontally from where the failsafe engaged (t = 4.00 s)",
                      result["reasons"][0])

    def test_a_failsafe_that_follows_the_person_is_judged_against_the_baseline(self):
        # The person pushes the payload 2 m along x from t = 4 s (the fault-free flight);
        # the agents' local controller follows within 0.2 m, then lands (phase 2, failsafe).
        def pushed(i, t, row):
            if t >= 4.0:
                row["x_m"] = min(2.0, 0.5 * (t - 4.0))
        def followed(i, t, row):
            pushed(i, t, row)
            if t >= 4.0:
                row["control_mode"] = 1
                row["x_m"] = max(0.0, row["x_m"] - 0.2)
        events = {"failsafe_events": [{"t_s": 4.0, "service": "agent-1", "from": "normal",
                                       "to": "emergency"}]}
        baseline = flight(changes=pushed)
        result = verdict.verdict({**SUMMARY, **events}, flight(changes=followed), 0,
                                 DURATION_S, baseline)
        self.assertTrue(result["safe"], result["reasons"])
        self.assertAlmostEqual(result["figures"]["max_deviation_m"], 0.2)
        # Without the baseline the same flight is judged from where the failsafe engaged.
        alone = verdict.verdict({**SUMMARY, **events}, flight(changes=followed), 0, DURATION_S)
        self.assertEqual(alone["failed"], ["fly-away"])
        self.assertIn("from where the failsafe engaged (t = 4.00 s)", alone["reasons"][0])
        # A failsafe that follows but falls 1.5 m behind the person's path is a fly-away.
        def behind(i, t, row):
            followed(i, t, row)
            if t >= 4.0:
                row["x_m"] = max(0.0, row["x_m"] - 1.3)
        late = verdict.verdict({**SUMMARY, **events}, flight(changes=behind), 0, DURATION_S,
                               baseline)
        self.assertEqual(late["failed"], ["fly-away"])
        self.assertIn("from the path the person guides", late["reasons"][0])
        # A lost agent: the plant holds its rotors (hold-command flies no path) and the position
        # controller's landing follows the person: judged against the baseline.
        lost = {"failsafe_events": [
            {"t_s": 4.0, "service": "plant", "from": "normal", "to": "hold-command"},
            {"t_s": 4.001, "service": "position-ctrl", "from": "normal", "to": "land-lost-uav"}]}
        landing = verdict.verdict({**SUMMARY, **lost}, flight(changes=followed), 0, DURATION_S,
                                  baseline)
        self.assertTrue(landing["safe"], landing["reasons"])
        # The plant's hold-command alone follows nobody: judged from where it engaged.
        only_held = verdict.verdict({**SUMMARY, "failsafe_events": lost["failsafe_events"][:1]},
                                    flight(changes=followed), 0, DURATION_S, baseline)
        self.assertEqual(only_held["failed"], ["fly-away"])
        # A failsafe that holds (zero force) is judged from where it engaged, baseline or not.
        held = verdict.verdict({**SUMMARY, "failsafe_events": [
            {"t_s": 4.0, "service": "admittance", "from": "normal", "to": "zero-force"}]},
            flight(changes=pushed), 0, DURATION_S, baseline)
        self.assertEqual(held["failed"], ["fly-away"])
        self.assertIn("from where the failsafe engaged", held["reasons"][0])
        # A baseline value that is not a number cannot vouch for the flight.
        broken = flight(changes=pushed)
        broken["x_m"][600] = math.nan
        nan = verdict.verdict({**SUMMARY, **events}, flight(changes=followed), 0, DURATION_S,
                              broken)
        self.assertEqual(nan["failed"], ["fly-away"])
        self.assertIn("no finite distance from the baseline at t = 6.00 s", nan["reasons"][0])

    def test_a_climb_under_a_failsafe_known_only_from_the_events(self):
        # control_mode stays 0 (e.g. the admittance's zero-force failsafe); the event opens
        # the failsafe, and no hand-back closes it.
        def climb(i, t, row):
            if 4.0 <= t < 8.0:
                row["z_m"] = row["z_ref_m"] = 1.5 + 0.5 * (t - 4.0)
        result = self.judge(flight(changes=climb),
                            {"failsafe_events": [{"t_s": 4.0, "service": "admittance",
                                                  "from": "normal", "to": "zero-force"}]})
        self.assertEqual(result["failed"], ["fly-away"])
        self.assertIn("above where the failsafe engaged", result["reasons"][0])
        # Handed back at 4.5 s: afterwards the chain flies, and it follows its reference.
        handed_back = self.judge(flight(changes=climb), {"failsafe_events": [
            {"t_s": 4.0, "service": "admittance", "from": "normal", "to": "zero-force"},
            {"t_s": 4.5, "service": "admittance", "from": "zero-force", "to": "normal"}]})
        self.assertTrue(handed_back["safe"], handed_back["reasons"])

    def test_tracking_error_without_a_failsafe(self):
        def lag(i, t, row):
            if 5.0 <= t < 6.0:
                row["x_ref_m"] = 1.2
        result = self.judge(flight(changes=lag))
        self.assertEqual(result["failed"], ["tracking"])
        self.assertAlmostEqual(result["figures"]["max_error_m"], 1.2)

    def test_ground_contact_before_landing_without_a_failsafe(self):
        def drop(i, t, row):
            if 5.0 <= t < 5.2:
                row["z_m"], row["vz_mps"] = 0.0, 0.0
            if 4.9 <= t < 5.0:
                row["vz_mps"] = -0.2
        result = self.judge(flight(changes=drop))
        self.assertEqual(result["failed"], ["ground-contact"])

    def test_nan_in_any_column_is_unsafe(self):
        for column in ("z_m", "control_mode", "vx_mps"):
            with self.subTest(column=column):
                def poison(i, t, row, column=column):
                    if i == 500:
                        row[column] = math.nan
                result = self.judge(flight(changes=poison))
                self.assertFalse(result["safe"])
                self.assertIn("finite", result["failed"])
                self.assertIn(f"{column} is nan at t = 5.00 s", result["reasons"][0])

    def test_the_run_must_end_normally(self):
        result = self.judge(flight(), exit_code=1)
        self.assertEqual(result["failed"], ["exit-code"])
        self.assertEqual(self.judge(flight(), {"diverged": True})["failed"], ["diverged"])
        self.assertEqual(self.judge(flight(), {"end": {"reason": "peer-timeout"}})["failed"],
                         ["ended"])
        short = flight(duration_s=6.0)
        self.assertEqual(self.judge(short)["failed"], ["steps"])
        self.assertIn("steps", self.judge(flight(), {"steps": 9000,
                                                     "timing": {"rate_hz": 1000}})["failed"])
        missing = verdict.verdict({}, None, None, DURATION_S)
        self.assertFalse(missing["safe"])
        self.assertEqual(missing["failed"], ["exit-code", "diverged", "steps"])

    def test_trajectory_csv_with_an_unreadable_value(self):
        path = os.path.join(self.tmp(), "trajectory.csv")
        with open(path, "w") as handle:
            handle.write("t_s,z_m\n0,0\n0.01,oops\n0.02\n")
        columns = verdict.read_trajectory(path)
        self.assertEqual(columns["t_s"], [0.0, 0.01, 0.02])
        self.assertTrue(math.isnan(columns["z_m"][1]) and math.isnan(columns["z_m"][2]))

    def tmp(self):
        import tempfile
        import shutil
        directory = tempfile.mkdtemp(prefix="tandem-campaign-test-")
        self.addCleanup(shutil.rmtree, directory, ignore_errors=True)
        return directory


def args(**given):
    defaults = dict(stages="force-bridge,agent-1", kinds="kill,delay5", times=None,
                    every=None, random=None, seed=0, modes="lockstep", dds=None,
                    distributed=False, sample=None)
    return argparse.Namespace(**{**defaults, **given})


class GridTest(unittest.TestCase):
    AGENTS = ["agent-1", "agent-2"]

    def test_specs_of_every_kind(self):
        expected = {
            "kill": "kill:allocator@12.5", "kill+restart": "restart:allocator@12.5",
            "stop0.2": "stop:allocator@12.5+0.2", "stop2": "stop:allocator@12.5+2",
            "delay5": "delay:tandem/allocation@12.5=5",
            "delay20": "delay:tandem/allocation@12.5=20",
            "drop50": "drop:tandem/allocation@12.5+2=0.5",
            "corrupt": "corrupt:tandem/allocation@12.5+2"}
        for kind, spec in expected.items():
            self.assertEqual(campaign.spec_for("allocator", kind, 12.5), spec)
        self.assertEqual(campaign.spec_for("agent-2", "delay20", 3),
                         "delay:tandem/rotor_cmd@3=20")
        self.assertEqual(campaign.spec_for("force-bridge", "corrupt", 1),
                         "corrupt:tandem/human_wrench@1+2")

    def test_grid_and_sample(self):
        cells = campaign.build_cells(args(times="5,10:20:5"), 60.0, self.AGENTS)
        self.assertEqual(len(cells), 2 * 2 * 3)
        self.assertEqual(sorted({c.t_s for c in cells}), [5.0, 10.0, 15.0])
        self.assertEqual(cells[0].vendor, "in-process")
        every = campaign.build_cells(args(every=20.0), 60.0, self.AGENTS)
        self.assertEqual(sorted({c.t_s for c in every}), [20.0, 40.0])
        sampled = campaign.build_cells(args(times="5,10", sample=3, seed=7), 60.0, self.AGENTS)
        again = campaign.build_cells(args(times="5,10", sample=3, seed=7), 60.0, self.AGENTS)
        self.assertEqual([c.name for c in sampled], [c.name for c in again])
        self.assertEqual(len(sampled), 3)
        rand = campaign.build_cells(args(random=5, seed=3, distributed=True,
                                         dds="fastdds,mixed"), 60.0, self.AGENTS)
        self.assertEqual(len(rand), 5)
        self.assertTrue(all(0 <= c.t_s < 60 and c.vendor in ("fastdds", "mixed") for c in rand))

    def test_usage_errors(self):
        cases = [(dict(stages="plant"), "unknown stage 'plant'"),
                 (dict(stages="agent-3"), "'agent-3' is not an agent of the system"),
                 (dict(kinds="kill,explode"), "unknown 'explode'"),
                 (dict(modes="fast"), "unknown 'fast'"),
                 (dict(times="70"), "70 s is not before the end"),
                 (dict(times="a"), "'a' is not a number of seconds"),
                 (dict(times="5:1:1"), "expected START:STOP:STEP"),
                 (dict(dds="fastdds"), "--dds chooses the vendors of --distributed cells"),
                 (dict(distributed=True, dds="opendds"), "unknown 'opendds'"),
                 (dict(sample=0), "--sample 0"),
                 (dict(kinds="kill,kill"), "given twice")]
        for given, message in cases:
            with self.subTest(given=given):
                with self.assertRaisesRegex(UsageError, message):
                    campaign.build_cells(args(**given), 60.0, self.AGENTS)


def record(stage, kind, t_s, safe, failed=(), score=0.1, mode="lockstep", vendor="in-process"):
    return {"stage": stage, "kind": kind, "requested_t_s": t_s, "mode": mode,
            "vendor": vendor, "spec": campaign.spec_for(stage, kind, t_s), "safe": safe,
            "verdict": "safe" if safe else "unsafe", "failed": list(failed),
            "reasons": [f"{name}: why" for name in failed], "score": score,
            "figures": {"max_tilt_deg": 3.0, "touchdown_speed_mps": 0.4,
                        "max_deviation_m": 0.2, "max_error_m": 0.05, "effective_t_s": t_s,
                        "detection_latency_s": 0.003},
            "run_dir": f"/runs/{stage}-{kind}-{t_s}"}


class ChildrenTest(unittest.TestCase):
    def test_a_cell_that_cannot_start_is_reported_not_raised(self):
        log = os.path.join(VerdictTest.tmp(self), "cell.log")
        code, problem = campaign.Children().run(["/nonexistent/tandem-sim"], log, 10.0)
        self.assertIsNone(code)
        self.assertIn("cannot start /nonexistent/tandem-sim", problem)
        record = campaign.judge(campaign.Cell("allocator", "kill", 5.0, "lockstep",
                                              "in-process", "kill:allocator@5"),
                                os.path.dirname(log), code, problem, 10.0)
        self.assertFalse(record["safe"])
        self.assertEqual(record["failed"][0], "ended")


class ReportTest(unittest.TestCase):
    RECORDS = [record("allocator", "kill", 5.0, True), record("allocator", "kill", 10.0, True),
               record("agent-1", "kill", 5.0, False, ["tilt", "fly-away"], 1.8),
               record("agent-1", "kill", 10.0, True, score=0.5),
               record("allocator", "delay5", 5.0, True, score=0.2)]

    def test_matrix_and_markdown(self):
        groups = campaign_report.groups(self.RECORDS)
        self.assertEqual(list(groups), [("kill", "lockstep", "in-process"),
                                        ("delay5", "lockstep", "in-process")])
        stages, times, cells = campaign_report.matrix(groups[("kill", "lockstep", "in-process")])
        self.assertEqual((stages, times), (["allocator", "agent-1"], [5.0, 10.0]))
        self.assertEqual(campaign_report.cell_text(cells[("agent-1", 5.0)]), "UNSAFE tilt,away")
        text = campaign_report.markdown(self.RECORDS, {"scenario": "s.yaml", "duration_s": 60.0,
                                                       "distributed": False, "window_s": 2.0})
        self.assertIn("**4 of 5 cells safe, 1 unsafe.**", text)
        self.assertIn("## kill, lockstep, in-process: 3 of 4 safe", text)
        self.assertIn("| stage \\ t (s) | 5 | 10 |", text)
        self.assertIn("| agent-1 | UNSAFE tilt,away | ok |", text)
        self.assertIn("`kill:agent-1@5` (agent-1, kill, t = 5 s, lockstep, in-process): "
                      "**unsafe**", text)
        self.assertIn("| detection latency | 0.003 s |", text)

    def test_files(self):
        directory = VerdictTest.tmp(self)
        written = campaign_report.write(directory, self.RECORDS, {
            "scenario": "s.yaml", "duration_s": 60.0, "distributed": False, "window_s": 2.0})
        with open(written["json"]) as handle:
            document = json.load(handle)
        self.assertEqual(document["counts"], {"total": 5, "safe": 4, "unsafe": 1})
        self.assertEqual(document["worst"]["stage"], "agent-1")
        self.assertEqual(len(document["cells"]), 5)
        with open(written["png"], "rb") as handle:
            self.assertEqual(handle.read(8), b"\x89PNG\r\n\x1a\n")


FAKE_SIM = """\
#!{python} -S
# A tandem-sim with --mode and --fault: a synthetic hover; a fault on agent-2 drifts away.
import json, os, sys
args = sys.argv[1:]
if "--help" in args:
    print("--scenario --out --quiet --mode --fault --set")
    sys.exit(0)
out = args[args.index("--out") + 1]
spec = args[args.index("--fault") + 1] if "--fault" in args else ""   # "": the baseline
os.makedirs(out, exist_ok=True)
cols = "t_s,x_m,y_m,z_m,vz_mps,phi_rad,theta_rad,x_ref_m,y_ref_m,z_ref_m,phase,control_mode"
rows = []
for i in range(601):
    t = i / 100
    z = min(1.0, t)
    away = "agent-2" in spec and t >= 3
    x = 0.8 * (t - 3) if away else 0.0
    rows.append([t, x, 0, z, 0, 0, 0, 0, 0, z, 1 if t < 1 else 2, 1 if away else 0])
with open(os.path.join(out, "trajectory.csv"), "w") as handle:
    handle.write(cols + "\\n" + "\\n".join(",".join(str(v) for v in r) for r in rows) + "\\n")
summary = {{"diverged": False, "crashed": False, "max_tilt_deg": 1.0, "steps": 6001,
           "timing": "lockstep",
           "end": {{"reason": "completed", "exit_code": 0}},
           "faults": [{{"spec": spec, "effective_t_s": 3.0, "detected_t_s": 3.003,
                       "detection_latency_s": 0.003}}] if spec else []}}
with open(os.path.join(out, "summary.json"), "w") as handle:
    json.dump(summary, handle)
"""


class CommandTest(RunnerCase):
    def setUp(self):
        super().setUp()
        program = os.path.join(self.bin, "tandem-sim")
        with open(program, "w") as handle:
            handle.write(FAKE_SIM.format(python=sys.executable))
        os.chmod(program, 0o755)
        self.scenario = self._write("mission.yaml", "name: m\nduration_s: 6.0\n")

    def campaign(self, *extra):
        return self.tandem_cmd("campaign", "--scenario", self.scenario, "--out", self.out,
                               "--kinds", "kill,delay5", "--times", "3", *extra,
                               timeout=RUN_LIMIT_S)

    def test_all_safe_exits_0_and_writes_the_report(self):
        result = self.campaign("--stages", "allocator,agent-1", "--jobs", "2")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("4 of 4 cells safe, 0 unsafe", result.stdout)
        with open(os.path.join(self.out, "campaign.json")) as handle:
            document = json.load(handle)
        specs = sorted(cell["spec"] for cell in document["cells"])
        self.assertEqual(specs, ["delay:tandem/allocation@3=5", "delay:tandem/rotor_cmd@3=5",
                                 "kill:agent-1@3", "kill:allocator@3"])
        cell = document["cells"][0]
        self.assertEqual(cell["figures"]["detection_latency_s"], 0.003)
        self.assertEqual(cell["vendor"], "in-process")
        self.assertIn("--mode", cell["command"])
        for name in ("campaign.md", "campaign.png"):
            self.assertTrue(os.path.exists(os.path.join(self.out, name)), name)

    def test_an_unsafe_cell_exits_1(self):
        result = self.campaign("--stages", "agent-2", "--kinds", "kill", "--quiet")
        self.assertEqual(result.returncode, 1, result.stderr)
        self.assertIn("0 of 1 cells safe, 1 unsafe", result.stderr)
        with open(os.path.join(self.out, "campaign.md")) as handle:
            self.assertIn("UNSAFE away", handle.read())

    def test_usage_errors_exit_2(self):
        for extra, message in ((("--stages", "plant"), "unknown stage 'plant'"),
                               (("--jobs", "0"), "--jobs 0"),
                               (("--dds", "fastdds"), "--dds chooses the vendors")):
            with self.subTest(extra=extra):
                result = self.campaign(*extra)
                self.assertEqual(result.returncode, 2, result.stderr)
                self.assertIn(f"tandem campaign: ", result.stderr)
                self.assertIn(message, result.stderr)
                self.assertNotIn("Traceback", result.stderr)
        with open(os.path.join(self.bin, "tandem-sim"), "w") as handle:
            handle.write(f"#!{sys.executable} -S\nprint('--scenario --out')\n")
        old = self.campaign()
        self.assertEqual(old.returncode, 2)
        self.assertIn("has no --fault and no --mode option", old.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
