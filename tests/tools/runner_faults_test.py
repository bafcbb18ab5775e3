"""Tests of fault injection in the `tandem` runner (`run --fault`, `chaos`) with fake services.

Besides the fake service of runner_test.py there is a fake plant: it writes the sim clock
file (TANDEM_SIM_CLOCK_FILE) from a loop, sim time advancing 10x wall time, optionally writes
a summary.json, and exits 0 at the end of its scenario."""

import json
import os
import re
import subprocess
import sys
import time
import unittest

from runner_test import RUN_LIMIT_S, TOOLS_DIR, RunnerCase, fake

sys.path.insert(0, TOOLS_DIR)

from tandem_cli import fault, fault_table, procinfo, recovery  # noqa: E402
from tandem_cli.errors import UsageError  # noqa: E402

FAKE_PLANT = """\
#!{python} -S
import json, os, sys, time

args = sys.argv[1:]


def opt(name, default=None):
    return args[args.index(name) + 1] if name in args else default


name = opt("--name", "plant")
if "--check" in args:  # the runner's check before it starts anything
    sys.exit(0)
record_dir = os.environ["FAKE_RECORD_DIR"]
record = {{"name": name, "argv": sys.argv, "pid": os.getpid(), "started": time.monotonic(),
          "env": {{k: v for k, v in os.environ.items() if k.startswith(("TANDEM_", "FAKE_"))}}}}
path = os.path.join(record_dir, f"{{name}}-{{os.getpid()}}.json")
with open(path + ".tmp", "w") as handle:
    json.dump(record, handle)
os.rename(path + ".tmp", path)
clock = None if "--no-clock" in args else os.environ.get("TANDEM_SIM_CLOCK_FILE")
rate, end = float(opt("--rate", "10")), float(opt("--sim-end", "30"))
start = time.monotonic()
while True:
    sim = (time.monotonic() - start) * rate
    if clock:
        with open(clock + ".tmp", "w") as handle:
            handle.write(f"{{sim:.3f}}\\n")
        os.replace(clock + ".tmp", clock)
    if sim >= end:
        break
    time.sleep(0.01)
if opt("--summary"):
    with open(os.path.join(os.environ["TANDEM_OUT"], "summary.json"), "w") as handle:
        handle.write(opt("--summary"))
print(f"{{name}}: scenario done at sim t={{sim:.3f}}", flush=True)
"""

SERVICES = ["agent-1", "agent-2", "ctrl", "plant"]


def plant(*behaviour, **fields):
    return fake("plant", *behaviour, program="fake-plant", **fields)


def proc_state(pid):
    """The state letter of /proc/PID/stat (R, S, T, Z...), or None once it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            stat = handle.read()
    except OSError:
        return None
    return stat[stat.rfind(")") + 2]


class FaultCase(RunnerCase):
    def setUp(self):
        super().setUp()
        program = os.path.join(self.bin, "fake-plant")
        with open(program, "w") as handle:
            handle.write(FAKE_PLANT.format(python=sys.executable))
        os.chmod(program, 0o755)

    def summary(self):
        with open(os.path.join(self.out, "summary.json")) as handle:
            return json.load(handle)

    def faults_by_target(self):
        return {entry["target"]: entry for entry in self.summary()["faults"]}


class SpecTest(unittest.TestCase):
    def test_forms_and_canonical_text(self):
        cases = {
            "kill:agent-1@12": ("kill", "agent-1", 12.0, None, None, "kill:agent-1@12"),
            "stop:ctrl@12.5+2s": ("stop", "ctrl", 12.5, 2.0, None, "stop:ctrl@12.5+2"),
            "restart:plant@3s": ("restart", "plant", 3.0, None, None, "restart:plant@3"),
            "delay:tandem/state@1.25=50ms": ("delay", "tandem/state", 1.25, None, 50.0,
                                             "delay:tandem/state@1.25=50"),
            "drop:tandem/setpoint@15+2=0.3": ("drop", "tandem/setpoint", 15.0, 2.0, 0.3,
                                              "drop:tandem/setpoint@15+2=0.3"),
            "corrupt:tandem/reference@0+.5": ("corrupt", "tandem/reference", 0.0, 0.5, None,
                                              "corrupt:tandem/reference@0+0.5"),
            # The parser reads a short topic name in full, and any decimal or exponent form.
            "corrupt:state@1e1+2.5e-1": ("corrupt", "tandem/state", 10.0, 0.25, None,
                                         "corrupt:tandem/state@10+0.25"),
        }
        for text, (kind, target, t_s, duration, value, canonical) in cases.items():
            with self.subTest(text=text):
                parsed = fault.parse(text, SERVICES)
                self.assertEqual((parsed.kind, parsed.target, parsed.t_s, parsed.duration_s,
                                  parsed.value), (kind, target, t_s, duration, value))
                self.assertEqual(parsed.canonical(), canonical)
        faults = fault.parse_all(["kill:ctrl@1", "delay:a@1=5", "corrupt:b@2+1"], SERVICES)
        self.assertEqual(fault.bus_env(faults), "delay:tandem/a@1=5;corrupt:tandem/b@2+1")
        self.assertIsNone(fault.bus_env(faults[:1]))

    def test_now_and_omitted_time_only_for_chaos(self):
        for text in ("kill:ctrl@now", "kill:ctrl"):
            self.assertIsNone(fault.parse(text, SERVICES, allow_now=True).t_s)
        stop = fault.parse("stop:agent-1+1.5", SERVICES, allow_now=True)
        self.assertEqual((stop.target, stop.t_s, stop.duration_s), ("agent-1", None, 1.5))
        with self.assertRaisesRegex(UsageError, "only for 'tandem chaos'"):
            fault.parse("kill:ctrl@now", SERVICES)
        with self.assertRaisesRegex(UsageError, "no '@' after the service"):
            fault.parse("kill:ctrl", SERVICES)
        with self.assertRaisesRegex(UsageError, "bus-level fault"):
            fault.parse("delay:a@1=5", SERVICES, allow_now=True, process_only=True)

    def test_invalid_specs_name_the_spec_and_the_expected_form(self):
        cases = [
            # The parser's messages (bus::parse_fault_spec, through tandem-faultspec).
            ("explode:ctrl@1", "unknown kind 'explode': expected delay, drop, corrupt, kill, "
                               "stop, restart, netem or partition"),
            ("kill", "no ':' after the kind: expected delay:TOPIC@T=MS"),
            ("kill:@1", "service '' is not a valid name"),
            ("kill:ctrl@soon", "start time T 'soon' is not a finite number"),
            ("kill:ctrl@1.5.2", "start time T '1.5.2' is not a finite number"),
            ("kill:ctrl@-3", "start time T = -3 is negative"),
            ("kill:ctrl@3+1", "kill takes no '+D'"),
            ("kill:ctrl@3=1", "unexpected '=1'"),
            ("stop:ctrl@3", "no '+D' duration"),
            ("stop:ctrl@3+0", "duration D = 0 is not positive"),
            ("stop:ctrl@3+-1", "duration D = -1 is not positive"),
            ("drop:tandem/state@1+2", "no '=P' value"),
            ("drop:tandem/state@1+2=1.5", "fraction P = 1.5 is outside [0, 1]: expected "
                                          "drop:TOPIC@T+D=P"),
            ("drop:tandem/state@1+2=-0.1", "fraction P = -0.1"),
            ("delay:tandem/state@1=fast", "delay MS 'fast' is not a finite number"),
            ("delay:tandem/state@1=0", "delay MS = 0 is not positive"),
            ("delay:bad topic@1=5", "topic 'bad topic'"),
            ("corrupt:tandem/@1+1", "topic 'tandem/'"),
            ("corrupt:rotor-cmd@1+1", "topic 'rotor-cmd'"),
            # What the parser cannot know: the compose file's services.
            ("kill:ghost@1", "unknown service 'ghost'; services are: agent-1, agent-2, ctrl, "
                             "plant"),
        ]
        for text, message in cases:
            with self.subTest(text=text):
                with self.assertRaises(UsageError) as caught:
                    fault.parse(text, SERVICES)
                self.assertIn(message, str(caught.exception))
                self.assertIn(repr(text), str(caught.exception))

    def test_one_parser_call_for_all_specs_names_the_bad_one(self):
        with self.assertRaises(UsageError) as caught:
            fault.parse_all(["kill:ctrl@1", "drop:state@1+1=2", "kill:ghost@1"], SERVICES)
        self.assertIn("--fault: fault spec 'drop:state@1+1=2'", str(caught.exception))

    def test_table_pairs_each_fault_with_the_next_failsafe(self):
        records = [
            {"kind": "kill", "target": "ctrl", "t_s": 5.0, "fired_t_s": 5.02, "detail": "x",
             "wall_time": 1.0, "recovered_s": 2.5},
            {"kind": "drop", "target": "tandem/state", "t_s": 7.0, "fired_t_s": None,
             "wall_time": None, "detail": "passed to every service"},
            {"kind": "stop", "target": "ctrl", "t_s": 50.0, "fired_t_s": None,
             "wall_time": None, "detail": "not fired: ..."},
        ]
        summary = {"failsafe_events": [
            {"t_s": 7.5, "service": "agent-1", "from": "active", "to": "hold", "reason": "r"},
            {"t_s": 5.27, "service": "allocator", "from": "active", "to": "standby"}]}
        text = fault_table.table(records, summary)
        self.assertRegex(text, r"KIND\s+TARGET\s+T \(s\)\s+FIRED AT \(s\)\s+FAILSAFE AT \(s\)"
                               r"\s+SERVICE\s+TO\s+DELAY \(s\)")
        self.assertRegex(text, r"kill\s+ctrl\s+5\.000\s+5\.020\s+5\.270\s+allocator\s+standby"
                               r"\s+0\.250\s+2\.500")
        self.assertRegex(text, r"drop\s+tandem/state\s+7\.000\s+\(bus\)\s+7\.500\s+agent-1\s+"
                               r"hold\s+0\.500")
        self.assertRegex(text, r"stop\s+ctrl\s+50\.000\s+not fired\s+-")
        self.assertIn("RECOVERED (s)", text)
        self.assertNotIn("FAILSAFE", fault_table.table(records, {}))


class DetectionTest(unittest.TestCase):
    """The keys summary.json `faults` shares with tandem-sim's: effective, detected, latency,
    and the last answered step derived by the stale rule."""

    EVENTS = [{"t_s": 5.203, "service": "agent-1", "from": "normal", "to": "emergency"},
              {"t_s": 9.0, "service": "agent-1", "from": "emergency", "to": "normal"}]

    def test_process_and_bus_faults(self):
        kill = {"kind": "kill", "t_s": 5.0, "fired_t_s": 5.02, "detail": "SIGKILL to pid 1"}
        self.assertEqual(fault_table.detection(kill, self.EVENTS, 0.001, 3),
                         {"requested_t_s": 5.0, "effective_t_s": 5.02, "detected_t_s": 5.203,
                          "detection_latency_s": 0.183, "last_answered_step": 5200})
        delay = {"kind": "delay", "t_s": 6.0, "fired_t_s": None, "detail": "passed to ..."}
        found = fault_table.detection(delay, self.EVENTS, 0.001, 3)
        self.assertEqual((found["effective_t_s"], found["detected_t_s"],
                          found["last_answered_step"]), (6.0, 9.0, None))
        unfired = {"kind": "stop", "t_s": 50.0, "fired_t_s": None, "detail": "not fired: x"}
        self.assertEqual(fault_table.detection(unfired, self.EVENTS, 0.001, 3),
                         {"requested_t_s": 50.0, "effective_t_s": None, "detected_t_s": None,
                          "detection_latency_s": None, "last_answered_step": None})

    def test_timing_from_the_defaults(self):
        self.assertEqual(fault_table.failsafe_timing(None), (0.001, 3))


class RecoveryTest(unittest.TestCase):
    """recovered_s from (t_s, position error, control_mode) rows at 100 Hz."""

    @staticmethod
    def rows(spans):
        out, t = [], 0.0
        for duration, error, mode in spans:
            for _ in range(round(duration * 100)):
                out.append((round(t, 2), error, mode))
                t += 0.01
        return out

    def test_failsafe_then_chain_back(self):
        # fault at 1.0; the agents fly on their own for 1.2 s, then the chain is back.
        rows = self.rows([(1.0, 0.01, 0), (0.02, 0.01, 0), (1.2, 0.0, 1), (2.0, 0.02, 0)])
        self.assertAlmostEqual(recovery.recovered_after(rows, 1.0), 1.22, places=6)

    def test_large_error_then_settles(self):
        rows = self.rows([(1.0, 0.0, 0), (0.3, 0.2, 0), (0.3, 0.01, 0), (0.1, 0.07, 0),
                          (1.0, 0.01, 0)])
        # 0.3 s under the limit is not enough: recovery is after the second excursion.
        self.assertAlmostEqual(recovery.recovered_after(rows, 1.0), 0.7, places=6)

    def test_never_back_and_never_disturbed(self):
        landing = self.rows([(1.0, 0.0, 0), (3.0, 0.0, 1)])
        self.assertIsNone(recovery.recovered_after(landing, 1.0))
        calm = self.rows([(3.0, 0.01, 0)])
        self.assertEqual(recovery.recovered_after(calm, 1.0), 0.0)
        self.assertIsNone(recovery.recovered_after(None, 1.0))
        self.assertIsNone(recovery.recovered_after(calm, None))


class RunFaultTest(FaultCase):
    def test_usage_errors_exit_2_before_anything_starts(self):
        services = {"ctrl": fake("ctrl"), "plant": plant(depends_on=["ctrl"])}
        cases = [("kill:ghost@3", "--fault 'kill:ghost@3': unknown service 'ghost'; services "
                                  "are: ctrl, plant"),
                 ("drop:tandem/state@1+1=2", "tandem run: --fault: fault spec "
                                             "'drop:tandem/state@1+1=2': fraction P = 2"),
                 ("kill:ctrl@-1", "start time T = -1 is negative"),
                 ("nap:ctrl@1", "unknown kind 'nap'")]
        for spec, message in cases:
            with self.subTest(spec=spec):
                result = self.run_system(services, "--fault", spec)
                self.assertEqual(result.returncode, 2, result.stderr)
                self.assertIn(message, result.stderr)
                self.assertNotIn("Traceback", result.stderr)
        self.assertEqual(self.recorded(), {}, "a service started despite a bad --fault")

    def test_kill_restart_and_bus_faults(self):
        summary = {"scenario": "fake", "failsafe_events": [
            {"t_s": 8.9, "service": "ctrl-watch", "from": "active", "to": "standby",
             "reason": "ctrl silent"},
            {"t_s": 12.0, "service": "agent-1-watch", "from": "active", "to": "hold",
             "reason": "agent silent"}]}
        services = {
            "agent-1": fake("agent-1", restart="on-failure"),
            "agent-2": fake("agent-2", restart="no"),
            "ctrl": fake("ctrl", restart="no"),
            "plant": plant("--sim-end", 25, "--summary", json.dumps(summary),
                           depends_on=["agent-1", "agent-2", "ctrl"]),
        }
        bus = "delay:tandem/state@2=50;drop:tandem/setpoint@3+1s=0.25"
        result = self.run_system(
            services, "--fault", "kill:agent-1@10", "--fault", "kill:agent-2@6.5s",
            "--fault", "restart:ctrl@8", *[arg for spec in bus.split(";")
                                           for arg in ("--fault", spec)])
        self.assertEqual(result.returncode, 0, result.stderr)
        runs = self.recorded()
        table = self.processes()

        # Every service got the bus faults (canonical form) and the clock file.
        for name, starts in runs.items():
            for record in starts:
                self.assertEqual(record["env"]["TANDEM_FAULTS"],
                                 "delay:tandem/state@2=50;drop:tandem/setpoint@3+1=0.25", name)
                self.assertEqual(record["env"]["TANDEM_SIM_CLOCK_FILE"],
                                 os.path.join(self.out, ".sim_clock"), name)

        faults = self.faults_by_target()
        self.assertEqual(set(faults), {"agent-1", "agent-2", "ctrl", "tandem/state",
                                       "tandem/setpoint"})
        for target, t_s in (("agent-1", 10.0), ("agent-2", 6.5), ("ctrl", 8.0)):
            entry = faults[target]
            self.assertEqual(entry["t_s"], t_s)
            self.assertGreaterEqual(entry["fired_t_s"], t_s, target)
            self.assertLess(entry["fired_t_s"], t_s + 1.0, f"{target} fired late: {entry}")
            self.assertIsInstance(entry["wall_time"], float)
        self.assertIsNone(faults["tandem/state"]["fired_t_s"])
        self.assertEqual(faults["tandem/setpoint"]["spec"], "drop:tandem/setpoint@3+1=0.25")
        # The plant's own keys are kept.
        self.assertEqual(self.summary()["scenario"], "fake")

        # on-failure: the killed agent came back; its first process is gone.
        self.assertEqual(len(runs["agent-1"]), 2)
        self.assertEqual(table["agent-1"]["restarts"], 1)
        self.assertEqual(table["agent-1"]["pid"], runs["agent-1"][1]["pid"])
        self.assertIn(f"SIGKILL to pid {runs['agent-1'][0]['pid']}", faults["agent-1"]["detail"])
        # policy "no": killed and not restarted, and the run still succeeded.
        self.assertEqual(len(runs["agent-2"]), 1)
        self.assertEqual(table["agent-2"]["signal"], "SIGKILL")
        self.assertIn("service 'agent-2' killed by signal SIGKILL by an injected fault; "
                      "not restarted (policy no)", result.stderr)
        # restart: a new pid although the policy is "no".
        self.assertEqual(len(runs["ctrl"]), 2)
        old, new = runs["ctrl"][0]["pid"], runs["ctrl"][1]["pid"]
        self.assertNotEqual(old, new)
        self.assertEqual(table["ctrl"]["pid"], new)
        self.assertIn(f"SIGTERM to pid {old}; restarted as pid {new}", faults["ctrl"]["detail"])
        # The restart is the fault's: about T on the plant's clock (10x wall time).
        since_plant = (runs["ctrl"][1]["started"] - runs["plant"][0]["started"]) * 10
        self.assertGreater(since_plant, 8.0)
        self.assertLess(since_plant, 12.0)

        # The end table: each fault with the first failsafe transition after it.
        self.assertRegex(result.stdout, r"KIND\s+TARGET\s+T \(s\)\s+FIRED AT \(s\)\s+"
                                        r"FAILSAFE AT \(s\)\s+SERVICE\s+TO\s+DELAY \(s\)")
        self.assertRegex(result.stdout, r"\nrestart\s+ctrl\s+8\.000\s+8\.\d{3}\s+8\.900\s+"
                                        r"ctrl-watch\s+standby\s+0\.\d{3}\n")
        self.assertRegex(result.stdout, r"\nkill\s+agent-1\s+10\.000\s+1[01]\.\d{3}\s+12\.000"
                                        r"\s+agent-1-watch\s+hold\s+[12]\.\d{3}\n")
        self.assertRegex(result.stdout, r"\ndelay\s+tandem/state\s+2\.000\s+\(bus\)\s+8\.900")
        # The fake plant writes no trajectory: recovery is unknown (no column in the table).
        self.assertIsNone(self.summary()["recovered_s"])
        self.assertNotIn("RECOVERED", result.stdout)
        self.assert_all_gone()

    def test_stop_suspends_then_resumes(self):
        services = {"agent-1": fake("agent-1"),
                    "plant": plant("--sim-end", 50, depends_on=["agent-1"])}
        compose_file = self.write_compose(services)
        runner = subprocess.Popen(
            [self.tandem, "run", "--scenario", self.scenario, "--params", self.params,
             "--out", self.out, "--compose", compose_file, "--fault", "stop:agent-1@10+1.5"],
            env=self.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.addCleanup(runner.kill)
        self.wait_for(lambda: "agent-1" in self.recorded() and "plant" in self.recorded(),
                      "the fakes to start")
        pid = self.recorded()["agent-1"][0]["pid"]
        seen = []  # (monotonic, state) on every change
        while runner.poll() is None:
            state = proc_state(pid)
            if not seen or seen[-1][1] != state:
                seen.append((time.monotonic(), state))
            time.sleep(0.01)
        stdout, stderr = runner.communicate(timeout=RUN_LIMIT_S)
        self.assertEqual(runner.returncode, 0, stderr)
        states = [state for _, state in seen]
        self.assertIn("T", states, f"never seen stopped: {seen}")
        stopped_at = next(when for when, state in seen if state == "T")
        resumed = [(when, state) for when, state in seen if when > stopped_at and state != "T"]
        self.assertTrue(resumed and resumed[0][1] in ("S", "R"), f"not resumed: {seen}")
        self.assertGreater(resumed[0][0] - stopped_at, 1.2, "the window is 1.5 s of wall time")
        self.assertLess(resumed[0][0] - stopped_at, 3.0)
        entry = self.faults_by_target()["agent-1"]
        self.assertGreaterEqual(entry["fired_t_s"], 10.0)
        self.assertIn(f"SIGSTOP to pid {pid} for 1.5 s (wall time); SIGCONT", entry["detail"])
        self.assertEqual(self.processes()["agent-1"]["restarts"], 0)
        self.assertRegex(stdout, r"\nstop\s+agent-1\s+10\.000\s+1\d\.\d{3}\n")

    def test_without_a_clock_process_faults_are_not_fired(self):
        services = {"ctrl": fake("ctrl"),
                    "plant": plant("--no-clock", "--sim-end", 5, depends_on=["ctrl"])}
        result = self.run_system(services, "--fault", "kill:ctrl@0.1")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertEqual(len(self.recorded()["ctrl"]), 1)
        self.assertEqual(self.processes()["ctrl"]["stopped_with"], "SIGINT")
        # No summary.json from the plant: the runner creates one.
        (entry,) = self.summary()["faults"]
        self.assertIsNone(entry["fired_t_s"])
        self.assertIsNone(entry["wall_time"])
        self.assertIn("never appeared", entry["detail"])
        self.assertRegex(result.stdout, r"\nkill\s+ctrl\s+0\.100\s+not fired\n")
        self.assertIn("fault kill:ctrl@0.1 not fired: the sim clock file", result.stderr)

    def test_a_summary_that_is_not_an_object_is_left_alone(self):
        services = {"plant": plant("--sim-end", 5, "--summary", "[1, 2]")}
        result = self.run_system(services, "--fault", "restart:plant@100")
        self.assertEqual(result.returncode, 0, result.stderr)
        with open(os.path.join(self.out, "summary.json")) as handle:
            self.assertEqual(json.load(handle), [1, 2])
        with open(os.path.join(self.out, "faults.json")) as handle:
            (entry,) = json.load(handle)["faults"]
        self.assertEqual((entry["kind"], entry["fired_t_s"]), ("restart", None))
        # The last clock the runner saw: the fake plant ends at 5 s, but it writes its clock
        # every 10 ms of wall time at 10x, so a descheduled moment (a real-time flight of a
        # test beside it) moves its last value past 5 s; it stays far below the fault's 100 s.
        match = re.fullmatch(r"not fired: sim time reached only (\d+\.\d{3}) s", entry["detail"])
        self.assertIsNotNone(match, entry["detail"])
        self.assertTrue(5.0 <= float(match.group(1)) < 100.0, entry["detail"])
        self.assertIn("summary.json is not a JSON object; the faults are in", result.stderr)

    def test_an_untargeted_crash_still_fails_the_run(self):
        services = {"ctrl": fake("ctrl", restart="no"),
                    "agent-1": fake("agent-1", "--exit-after", 0.3, "--exit-code", 3,
                                    "--message", "agent-1: motor fault"),
                    "plant": plant("--sim-end", 50, depends_on=["ctrl", "agent-1"])}
        result = self.run_system(services, "--fault", "kill:ctrl@1")
        self.assertEqual(result.returncode, 1, result.stderr)
        self.assertIn("service 'agent-1' failed (exit code 3): agent-1: motor fault",
                      result.stderr)
        self.assert_all_gone()


class ChaosTest(FaultCase):
    def test_chaos_against_up(self):
        services = {"agent-1": fake("agent-1", restart="on-failure"),
                    "agent-2": fake("agent-2", restart="no"),
                    "plant": plant("--sim-end", 100000, depends_on=["agent-1", "agent-2"])}
        compose_file = self.write_compose(services)
        nothing = self.tandem_cmd("chaos", "kill:agent-1", compose_file=compose_file)
        self.assertEqual(nothing.returncode, 1)
        self.assertIn("nothing is up", nothing.stderr)
        up = self.tandem_cmd("up", "--scenario", self.scenario, "--params", self.params,
                             "--out", self.out, compose_file=compose_file)
        self.assertEqual(up.returncode, 0, up.stderr)
        self.addCleanup(self.tandem_cmd, "down", compose_file=compose_file)
        clock = os.path.join(self.env["TANDEM_STATE_DIR"], ".sim_clock")
        self.wait_for(lambda: fault.read_clock(clock) is not None, "the plant's sim clock")
        # agent-1 is started before the plant, but nothing orders its first write (its start
        # record) before the plant's clock: wait for it too.
        self.wait_for(lambda: "agent-1" in self.recorded(), "agent-1's start record")
        self.assertEqual(self.recorded()["agent-1"][0]["env"]["TANDEM_SIM_CLOCK_FILE"], clock)

        for spec, message in (("kill:ghost", "unknown service 'ghost'; services are: agent-1, "
                                             "agent-2, plant"),
                              ("delay:tandem/state@1=5", "bus-level fault"),
                              ("stop:agent-1@now", "no '+D' duration")):
            with self.subTest(spec=spec):
                bad = self.tandem_cmd("chaos", spec, compose_file=compose_file)
                self.assertEqual(bad.returncode, 2, bad.stderr)
                self.assertIn(message, bad.stderr)
                self.assertNotIn("Traceback", bad.stderr)

        # Immediately: agent-1 is killed and its on-failure policy restarts it.
        first = self.recorded()["agent-1"][0]["pid"]
        killed = self.tandem_cmd("chaos", "kill:agent-1", compose_file=compose_file)
        self.assertEqual(killed.returncode, 0, killed.stderr)
        self.assertRegex(killed.stdout, r"\nkill\s+agent-1\s+now\s+\d+\.\d{3}\n")
        self.wait_for(lambda: len(self.recorded()["agent-1"]) == 2, "agent-1 to restart")
        self.assertFalse(procinfo.is_alive(first))

        # At a sim time a little ahead: the command waits until it has fired.
        at = fault.read_clock(clock) + 5.0
        restarted = self.tandem_cmd("chaos", f"restart:agent-2@{at:.3f}",
                                    compose_file=compose_file)
        self.assertEqual(restarted.returncode, 0, restarted.stderr)
        match = re.search(r"\nrestart\s+agent-2\s+([\d.]+)\s+([\d.]+)\n", restarted.stdout)
        self.assertTrue(match, restarted.stdout)
        self.assertGreaterEqual(float(match.group(2)), at)
        self.wait_for(lambda: len(self.recorded()["agent-2"]) == 2, "agent-2 to restart")
        ps = json.loads(self.tandem_cmd("ps", "--json", compose_file=compose_file).stdout)
        status = {entry["name"]: entry for entry in ps["services"]}
        self.assertEqual(status["agent-2"]["status"], "running")
        self.assertEqual(status["agent-2"]["pid"], self.recorded()["agent-2"][1]["pid"])

        # Stop without @T, and --no-wait: the command returns once the supervisor has it.
        pid = self.recorded()["agent-1"][1]["pid"]
        stopped = self.tandem_cmd("chaos", "stop:agent-1+1.5", "--no-wait",
                                  compose_file=compose_file)
        self.assertEqual(stopped.returncode, 0, stopped.stderr)
        self.wait_for(lambda: proc_state(pid) == "T", "agent-1 to be stopped", timeout=5)
        self.wait_for(lambda: proc_state(pid) in ("S", "R"), "agent-1 to resume", timeout=5)

        down = self.tandem_cmd("down", compose_file=compose_file)
        self.assertEqual(down.returncode, 0, down.stderr)
        self.assert_all_gone()
        faults = self.summary()["faults"]
        self.assertEqual([(f["kind"], f["target"]) for f in faults],
                         [("kill", "agent-1"), ("restart", "agent-2"), ("stop", "agent-1")])
        self.assertTrue(all(f["wall_time"] for f in faults), faults)

    def test_chaos_after_the_plant_ended_does_not_wait(self):
        services = {"agent-1": fake("agent-1"),
                    "plant": plant("--sim-end", 3, depends_on=["agent-1"])}
        compose_file = self.write_compose(services)
        up = self.tandem_cmd("up", "--scenario", self.scenario, "--params", self.params,
                             "--out", self.out, compose_file=compose_file)
        self.assertEqual(up.returncode, 0, up.stderr)
        self.addCleanup(self.tandem_cmd, "down", compose_file=compose_file)

        def plant_status():
            shown = json.loads(self.tandem_cmd("ps", "--json", compose_file=compose_file).stdout)
            return {entry["name"]: entry["status"] for entry in shown["services"]}["plant"]

        self.wait_for(lambda: plant_status() == "exited (0)", "the plant to finish")
        started = time.monotonic()
        late = self.tandem_cmd("chaos", "kill:agent-1@50", compose_file=compose_file)
        self.assertEqual(late.returncode, 1, late.stderr)
        self.assertLess(time.monotonic() - started, 10)
        self.assertIn("not fired: kill:agent-1@50: the plant has exited (sim time is 3.",
                      late.stderr)
        self.assertRegex(late.stdout, r"\nkill\s+agent-1\s+50\.000\s+not fired\n")
        # A time already passed fires at once.
        early = self.tandem_cmd("chaos", "kill:agent-1@1", compose_file=compose_file)
        self.assertEqual(early.returncode, 0, early.stderr)
        self.assertRegex(early.stdout, r"\nkill\s+agent-1\s+1\.000\s+3\.\d{3}\n")


if __name__ == "__main__":
    unittest.main()
