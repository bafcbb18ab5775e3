"""tandem-faultspec, the fault grammar's one parser on the command line (tools/faultspec):
good specs as JSON, bad ones with exit code 2 and the parser's message (the spec, the wrong
part and the expected form)."""

import json
import os
import subprocess
import unittest

from runner_test import FAULTSPEC


def faultspec(*args):
    return subprocess.run([FAULTSPEC, *args], capture_output=True, text=True, timeout=60,
                          check=False)


@unittest.skipUnless(os.path.exists(FAULTSPEC), f"{FAULTSPEC} is not built")
class FaultspecTest(unittest.TestCase):
    def parsed(self, *args):
        done = faultspec(*args)
        self.assertEqual(done.returncode, 0, done.stderr)
        return json.loads(done.stdout)

    def test_every_kind(self):
        plan = self.parsed("--dt", "0.001", "kill:agent-1@12", "stop:position-ctrl@12.5+2s",
                           "restart:allocator@3", "delay:state@1.25=50ms",
                           "drop:tandem/setpoint@15+2=0.3", "corrupt:reference@0+.5",
                           "netem:uav-1@4s=5ms,jitter=1,loss=2%", "partition:uav-2@1e1+0.5")
        self.assertEqual(plan["dt_s"], 0.001)
        rows = [(f["kind"], f["layer"], f["target_type"], f["target"], f["t_s"],
                 f["duration_s"], f["value"], f["canonical"]) for f in plan["faults"]]
        self.assertEqual(rows, [
            ("kill", "process", "service", "agent-1", 12.0, None, None, "kill:agent-1@12"),
            ("stop", "process", "service", "position-ctrl", 12.5, 2.0, None,
             "stop:position-ctrl@12.5+2"),
            ("restart", "process", "service", "allocator", 3.0, None, None,
             "restart:allocator@3"),
            ("delay", "bus", "topic", "tandem/state", 1.25, None, 50.0,
             "delay:tandem/state@1.25=50"),
            ("drop", "bus", "topic", "tandem/setpoint", 15.0, 2.0, 0.3,
             "drop:tandem/setpoint@15+2=0.3"),
            ("corrupt", "bus", "topic", "tandem/reference", 0.0, 0.5, None,
             "corrupt:tandem/reference@0+0.5"),
            ("netem", "link", "host", "uav-1", 4.0, None, 5.0,
             "netem:uav-1@4=5,jitter=1,loss=2"),
            ("partition", "link", "host", "uav-2", 10.0, 0.5, None, "partition:uav-2@10+0.5"),
        ])
        netem = plan["faults"][6]
        self.assertEqual((netem["jitter_ms"], netem["loss_percent"]), (1.0, 2.0))
        # --dt: the control steps each spec covers, by the bus layer's window rule.
        stop, drop = plan["faults"][1], plan["faults"][4]
        self.assertEqual((stop["begin_step"], stop["end_step"]), (12500, 14500))
        self.assertEqual((drop["begin_step"], drop["end_step"]), (15000, 17000))
        self.assertIsNone(plan["faults"][0]["end_step"])
        self.assertEqual(plan["faults"][0]["spec"], "kill:agent-1@12")

    def test_now_only_when_allowed(self):
        plan = self.parsed("--allow-now", "kill:ctrl", "kill:ctrl@now", "stop:agent-1+1.5")
        self.assertEqual([(f["t_s"], f["duration_s"], f["canonical"]) for f in plan["faults"]],
                         [(None, None, "kill:ctrl@now"), (None, None, "kill:ctrl@now"),
                          (None, 1.5, "stop:agent-1@now+1.5")])
        done = faultspec("kill:ctrl@now")
        self.assertEqual(done.returncode, 2)
        self.assertIn("only for 'tandem chaos'", done.stderr)

    def test_bad_specs_exit_2_naming_the_spec_the_part_and_the_form(self):
        cases = {
            "drop:state@1+2=1.5": "tandem-faultspec: fault spec 'drop:state@1+2=1.5': fraction "
                                  "P = 1.5 is outside [0, 1]: expected drop:TOPIC@T+D=P",
            "explode:x@1": "unknown kind 'explode': expected delay, drop, corrupt, kill, stop, "
                           "restart, netem or partition",
            "kill": "no ':' after the kind",
            "kill:agent-1": "no '@' after the service",
            "stop:agent-1@3": "no '+D' duration after the start time: expected stop:SERVICE@T+D",
            "delay:state@1+2=5": "a delay has no duration",
            "delay:state@1=0": "delay MS = 0 is not positive",
            "corrupt:rotor-cmd@1+1": "topic 'rotor-cmd' is not a valid name",
            "kill:agent 1@1": "service 'agent 1' is not a valid name",
            "kill:agent-1@-2": "start time T = -2 is negative",
            "netem:uav-1@1=0": "a netem of 0 ms without jitter or loss does nothing",
            "netem:uav-1@1=5,loss=101": "loss PCT = 101 is outside [0, 100]",
            "partition:uav-1@1+1=3": "unexpected '=3'",
        }
        for spec, message in cases.items():
            with self.subTest(spec=spec):
                done = faultspec("kill:agent-1@1", spec)
                self.assertEqual(done.returncode, 2, done.stdout)
                self.assertIn(message, done.stderr)
                self.assertEqual(len(done.stderr.strip().splitlines()), 1, done.stderr)
                error = json.loads(done.stdout)
                self.assertEqual((error["index"], error["spec"]), (1, spec))
                self.assertIn(f"'{spec}'", error["error"])

    def test_usage(self):
        help_ = faultspec("--help")
        self.assertEqual(help_.returncode, 0)
        self.assertIn("netem:HOST@T=MS[,jitter=MS][,loss=PCT]", help_.stdout)
        for args, message in ((("--dt", "0", "kill:a@1"), "--dt '0' is not a control period"),
                              ((), "SPEC is required"),
                              (("--bogus", "kill:a@1"), "tandem-faultspec:")):
            with self.subTest(args=args):
                done = faultspec(*args)
                self.assertEqual(done.returncode, 2)
                self.assertIn(message, done.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
