"""No data lost when a run ends badly (docs/runner.md, "How a run ends"), lockstep on Cyclone DDS:

- every actuator agent SIGKILLed by the runner's fault specs: the plant holds their last
  commands, gives up after its peer timeout (exit code 3), and still writes trajectory.csv and
  summary.json; `tandem run` fails with `end.reason` peer-timeout;
- a controller SIGKILLed from outside the runner (a crash, not an injected fault): the runner
  fails the run (`end.reason` service-failed, naming the service and its signal) and stops the
  plant, which writes its record on the way out (`end.plant.reason` signal).

In both the record holds every step flown: summary.json's counts agree, trajectory.csv has the
row of every logged step (one per 10 ms) from t = 0 without a gap up to the last step flown, and
the rows before the fault are the fault-free flight's (tandem-sim) bit for bit."""
import os
import signal
import subprocess
import time
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: run-end
duration_s: 30.0
takeoff: {altitude_m: 1.5, duration_s: 2.0}
forces:
  - {start_s: 2.0, duration_s: 1.0, force_n: [2.0, 0.0, 0.0]}
"""
# Above the plant's detection of a lost agent: stale_after_periods (3) steps of its lockstep wait,
# 4 x lockstep_input_timeout_ms (docs/failsafe.md, "Lockstep waits"): 2.4 s by default.
PEER_TIMEOUT_S = 4.0
DT_S = 0.001


class RunEnd(t.AgainstTheSimulator):
    SCENARIO = SCENARIO

    def command(self, out: Path, *extra: str) -> list[str]:
        return [str(t.BIN / "tandem"), "run", "--scenario", str(self.scenario), "--out", str(out),
                "--mode", "lockstep", "--dds", "cyclonedds", *extra]

    def assert_every_step_flown(self, out: Path, summary: dict, before_s: float):
        """summary.json counts the steps flown consistently (end, end.plant, steps), and
        trajectory.csv holds the row of every logged step of them (one every
        log_every_steps, from step 0, none missing, no partial row); the rows before
        `before_s` are tandem-sim's lines exactly."""
        end = summary["end"]
        plant = end["plant"]
        steps = plant["steps_flown"]
        self.assertEqual(end["steps_flown"], steps, end)
        self.assertEqual(summary["steps"], steps, "summary.json counts other steps than its end")
        self.assertLess(steps, plant["steps_planned"], "the flight was not cut short")
        every = plant["log_every_steps"]
        lines = (out / "trajectory.csv").read_text().split("\n")
        self.assertEqual(lines[-1], "", "the last row is not complete")
        header, rows = lines[0], lines[1:-1]
        self.assertEqual(len(rows), -(-steps // every), f"{steps} steps logged every {every}")
        self.assertEqual(len(rows), end["trajectory_rows"], end)
        self.assertEqual(len(rows), plant["trajectory_rows"], end)
        times = [float(r.split(",", 1)[0]) for r in rows]
        gaps = [(j, s) for j, s in enumerate(times) if abs(s - j * every * DT_S) > DT_S / 2]
        self.assertEqual(gaps, [], "rows missing or out of order (row, t_s)")
        reference = self.reference.read_text().split("\n")
        self.assertEqual(header, reference[0])
        compared = sum(1 for s in times if s < before_s)
        self.assertGreater(compared, 50, f"too few rows before the fault at {before_s} s")
        for j in range(compared):
            self.assertEqual(rows[j], reference[1 + j], f"row {j} differs from the fault-free flight")
        return steps

    def test_every_agent_killed_the_plant_times_out(self):
        out = self.root / "agents-killed"
        res = t.run(self.command(out, "--fault", "kill:agent-1@1.0", "--fault", "kill:agent-2@1.0"),
                    timeout=300, env={"TANDEM_PEER_TIMEOUT_S": str(PEER_TIMEOUT_S)})
        self.assertEqual(res.returncode, 1, res.stdout[-3000:] + res.stderr[-3000:])
        self.assertIn("service 'plant' failed (exit code 3)", res.stderr)
        summary = t.load_json(out / "summary.json")
        end = summary["end"]
        self.assertEqual(end["reason"], "peer-timeout", end)
        self.assertEqual(end["exit_code"], 1)
        self.assertEqual(end["service"]["name"], "plant")
        self.assertEqual(end["service"]["exit_code"], 3)
        self.assertEqual(end["plant"]["reason"], "peer-timeout", end)
        self.assertEqual(end["plant"]["exit_code"], 3)
        self.assertIn("no rotor command from any agent", end["plant"]["detail"])
        fired = [f["fired_t_s"] for f in summary["faults"]]
        self.assertTrue(all(f is not None for f in fired), summary["faults"])
        # The plant noticed the agents gone and held their commands before it gave up.
        self.assertGreater(summary["missing_rotor_commands"], 0)
        holds = [e for e in summary["failsafe_events"] if e["to"] == "hold-command"]
        self.assertEqual(len(holds), 2, summary["failsafe_events"])
        steps = self.assert_every_step_flown(out, summary, min(fired))
        print(f"agents killed at {fired}: plant gave up after {steps} steps "
              f"({end['plant']['detail']})")

    def test_a_crashed_controller_fails_the_run_and_the_record_is_kept(self):
        out = self.root / "controller-crashed"
        runner = subprocess.Popen(self.command(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.addCleanup(runner.kill)
        clock = out / ".sim_clock"   # the runner's sim clock file (tandem_cli.fault.CLOCK_FILE_NAME)
        # The attitude controller's pid from the runner's process table, then wait for sim time.
        victim, crashed_at = None, None
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and runner.poll() is None:
            if victim is None and (out / "processes.json").exists():
                procs = {p["name"]: p for p in t.load_json(out / "processes.json")}
                victim = procs["attitude-ctrl"]["pid"]
            sim_s = read_clock(clock)
            if victim and sim_s is not None and sim_s >= 1.0:
                crashed_at = sim_s
                os.kill(victim, signal.SIGKILL)
                break
            time.sleep(0.02)
        self.assertIsNotNone(crashed_at, f"never reached 1 s of sim time (clock {clock})")
        stdout, stderr = runner.communicate(timeout=300)
        self.assertEqual(runner.returncode, 1, stdout[-3000:] + stderr[-3000:])
        self.assertIn("service 'attitude-ctrl' failed (killed by signal SIGKILL)", stderr)
        summary = t.load_json(out / "summary.json")
        end = summary["end"]
        self.assertEqual(end["reason"], "service-failed", end)
        self.assertEqual(end["exit_code"], 1)
        self.assertEqual(end["service"]["name"], "attitude-ctrl")
        self.assertEqual(end["service"]["signal"], "SIGKILL")
        self.assertEqual(end["plant"]["reason"], "signal", end)
        self.assertEqual(end["plant"]["signal"], "SIGINT", end)
        self.assertEqual(end["plant"]["exit_code"], 0)
        steps = self.assert_every_step_flown(out, summary, crashed_at)
        print(f"attitude-ctrl killed at {crashed_at} s: the plant was stopped after {steps} steps")

    def test_a_killed_plant_leaves_every_row_it_had_logged(self):
        out = self.root / "plant-killed"
        res = t.run(self.command(out, "--fault", "kill:plant@1.0"), timeout=300)
        self.assertEqual(res.returncode, 1, res.stdout[-3000:] + res.stderr[-3000:])
        self.assertIn("service 'plant' failed (killed by signal SIGKILL)", res.stderr)
        summary = t.load_json(out / "summary.json")
        end = summary["end"]
        self.assertEqual(end["reason"], "service-failed", end)
        self.assertEqual(end["service"]["name"], "plant")
        self.assertEqual(end["service"]["signal"], "SIGKILL")
        self.assertNotIn("plant", end, "a SIGKILLed plant wrote an end")
        self.assertIsNone(end["steps_flown"])
        self.assertTrue(end["detail"].endswith("; the plant wrote no flight record (summary.json missing)"), end)
        fired = summary["faults"][0]["fired_t_s"]
        self.assertIsNotNone(fired, summary["faults"])
        # Streamed: every row logged before the kill is there, complete, in order, and equal
        # to the fault-free flight's (nothing was wrong with the flight until the kill).
        text = (out / "trajectory.csv").read_text()
        complete = text.split("\n")[1:-1]   # the last piece is "" or a row the kill cut off
        self.assertEqual(len(complete), end["trajectory_rows"])
        reference = self.reference.read_text().split("\n")
        self.assertGreaterEqual(float(complete[-1].split(",", 1)[0]), fired - 0.05,
                                "rows logged before the kill are missing")
        for j, row in enumerate(complete):
            self.assertEqual(row, reference[1 + j], f"row {j} differs from the fault-free flight")
        print(f"plant killed at {fired} s: {len(complete)} rows kept")


def read_clock(path: Path):
    """The sim time the plant last wrote to the clock file, None before the first."""
    try:
        return float(path.read_text())
    except (OSError, ValueError):
        return None


if __name__ == "__main__":
    t.main()
