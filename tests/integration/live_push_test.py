"""Push it yourself (docs/monitoring.md): in a realtime flight with no pushes in its scenario,
a person pushes the beam live -- with `tandem push` in a terminal (tmux drives the keys: Up
held for 2 s) along +x, and through the Foxglove bridge's clientPublish with a Teleop-style
geometry_msgs/msg/Twist (an independent client from npm, tests/js/foxglove_push.cjs) along +y.
The plant applies both on top of the scenario (summary.json live_push: commands, sources, the
impulse it applied); the vehicle moves by the admittance's impulse over the virtual damping on
each axis; a command above the plant's bound is applied at the bound and counted; the client's
bad requests get the protocol's error status while its pushes go on; nothing trips a failsafe."""
import json
import os
import shutil
import subprocess
import time
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: live-push
duration_s: 16.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces: []
"""
DAMPING_NSPM = 1.54
PUSH_N = 4.0
TMUX_SOCKET = f"tandem-push-test-{os.getpid()}"


def tmux(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["tmux", "-L", TMUX_SOCKET, *args], capture_output=True, text=True, timeout=30)


class LivePush(unittest.TestCase):
    def setUp(self):
        self.assertIsNotNone(shutil.which("tmux"), "tmux is not installed (tools/install-deps.sh installs it)")
        self.node = shutil.which("node")
        self.assertIsNotNone(self.node, "node is not installed (tools/install-deps.sh installs it)")
        self.modules = t.BUILD / "js" / "node_modules"
        self.assertTrue((self.modules / "@foxglove" / "ws-protocol").is_dir(),
                        f"{self.modules}: no @foxglove/ws-protocol (tools/test.sh installs tests/js/package.json there)")

    def push_in_a_terminal(self, seconds: float) -> str:
        """`tandem push` in a tmux pane; Up held for `seconds` (the key repeating every 50 ms)."""
        res = tmux("new-session", "-d", "-s", "push", "-x", "200", "-y", "5",
                   f"{t.BIN / 'tandem'} push --dds cyclonedds --force-n {PUSH_N}; sleep 30")
        self.assertEqual(res.returncode, 0, res.stderr)
        self.addCleanup(lambda: tmux("kill-server"))
        deadline = time.monotonic() + 20
        pane = ""
        # The status line shows the state, and that the plant has matched the pushes' writer.
        while "plant listening" not in pane and time.monotonic() < deadline:
            time.sleep(0.2)
            pane = tmux("capture-pane", "-p", "-t", "push").stdout
        self.assertIn("position [", pane, f"tandem push never showed the state:\n{pane}")
        self.assertIn("plant listening", pane, f"the plant never matched tandem push's writer:\n{pane}")
        end = time.monotonic() + seconds
        pushing_seen = ""
        while time.monotonic() < end:
            tmux("send-keys", "-t", "push", "Up")
            time.sleep(0.05)
            if not pushing_seen:
                shown = tmux("capture-pane", "-p", "-t", "push").stdout
                if f"force [  {PUSH_N:.1f}" in shown:
                    pushing_seen = shown
        tmux("send-keys", "-t", "push", "Space")
        time.sleep(0.3)
        tmux("send-keys", "-t", "push", "q")
        return pushing_seen

    def start_bridge(self) -> str:
        """The bridge, started with the system: its push writer is matched by the plant long
        before the client pushes (as a bridge a person opens Foxglove on would be)."""
        bridge = subprocess.Popen([str(t.BIN / "tandem"), "monitor", "--dds", "fastdds", "foxglove", "--port", "0",
                                   "--teleop-force-n", str(PUSH_N)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        def stop():
            bridge.terminate()
            bridge.communicate(timeout=30)
        self.addCleanup(stop)
        self.bridge = bridge
        line = bridge.stdout.readline()
        self.assertIn("listening on ws://127.0.0.1:", line)
        return line.split("listening on ")[1].split()[0]

    def push_from_foxglove(self, url: str, seconds: float) -> dict:
        client = subprocess.run([self.node, str(t.SOURCE / "tests" / "js" / "foxglove_push.cjs"), url, str(seconds),
                                 "1.0", "20"], capture_output=True, text=True, timeout=60,
                                env={**os.environ, "NODE_PATH": str(self.modules)})
        self.assertEqual(client.returncode, 0, client.stdout + client.stderr)
        self.assertIsNone(self.bridge.poll(), "the bridge exited")
        return json.loads(client.stdout.strip().splitlines()[-1])

    def test_push_from_a_terminal_and_from_foxglove_in_realtime(self):
        with t.tempdir() as tmp:
            root = Path(tmp)
            scenario = t.write_scenario(root, SCENARIO)
            out = root / "out"
            up = t.run([str(t.BIN / "tandem"), "up", "--scenario", str(scenario), "--out", str(out),
                        "--mode", "realtime", "--dds", "cyclonedds"], timeout=120)
            self.assertEqual(up.returncode, 0, f"tandem up failed:\n{up.stdout}\n{up.stderr}")
            try:
                url = self.start_bridge()
                time.sleep(4.0)   # past the take-off
                pane = self.push_in_a_terminal(2.0)
                time.sleep(1.0)
                fox = self.push_from_foxglove(url, 2.0)
                deadline = time.monotonic() + 60
                while not (out / "summary.json").exists() and time.monotonic() < deadline:
                    time.sleep(0.5)
                summary = t.load_json(out / "summary.json")
            finally:
                down = t.run([str(t.BIN / "tandem"), "down"], timeout=60)
                if down.returncode != 0:
                    print(f"tandem down: {down.stdout}\n{down.stderr}")
        # The terminal showed the push while the key was held.
        self.assertTrue(pane, "the status line never showed the 4 N push")
        self.assertRegex(pane, r"position \[ *-?\d+\.\d{3} +-?\d+\.\d{3} +1\.\d{3}\] m \| normal, interactive")
        # The client: clientPublish offered, its pushes sent, each bad request answered.
        self.assertIn("clientPublish", fox["server_info"]["capabilities"])
        self.assertIn("json", fox["server_info"]["supportedEncodings"])
        self.assertGreater(fox["twists_sent"], 30)
        errors = [s["message"] for s in fox["statuses"] if s["level"] == 2]
        self.assertTrue(any("encoding 'cdr' is not supported" in m for m in errors), errors)
        self.assertTrue(any("channel 777, which this client did not advertise" in m for m in errors), errors)
        self.assertTrue(any('linear.x = "fast": expected a finite number' in m for m in errors), errors)
        self.assertEqual(len(errors), 3, errors)
        self.assertEqual([s for s in fox["statuses"] if s["level"] == 1], [], "a warning: no plant took the pushes?")
        # The plant applied both, from both sources, the bound once.
        live = summary["live_push"]
        self.assertEqual(sorted(live["sources"]), ["foxglove:/cmd_vel", "foxglove:/tandem_push", "tandem-push"], live)
        self.assertEqual(live["rejected"], 0, live)
        self.assertEqual(live["limited"], 1, live)
        impulse = live["impulse_ns"]
        # Up held 2 s (plus the 40 ms hold of the last command) at 4 N; the Twist 2 s at 4 N.
        self.assertGreater(impulse[0], PUSH_N * 1.8, live)
        self.assertLess(impulse[0], PUSH_N * 2.4, live)
        self.assertGreater(impulse[1], PUSH_N * 1.8, live)
        self.assertLess(impulse[1], PUSH_N * 2.8, live)
        self.assertAlmostEqual(impulse[2], 20.0 * 0.001, delta=1e-9)   # 500 N cut to 20 N for one step
        # The vehicle moved as the admittance says: its impulse over the damping, on each axis.
        gated = summary["force_impulse_ns"]
        for axis in (0, 1):
            self.assertGreater(gated[axis], 3.0, f"axis {axis}: the push did not reach the admittance: {gated}")
            self.assertAlmostEqual(summary["final_position_m"][axis], gated[axis] / DAMPING_NSPM, delta=0.02,
                                   msg=f"axis {axis}")
        self.assertAlmostEqual(summary["final_position_m"][2], 1.5, delta=0.03)
        self.assertEqual(summary["failsafe_events"], [], summary["failsafe_events"])
        print(f"live push: applied impulse {impulse} N s, gated {gated} N s, final {summary['final_position_m']} m, "
              f"{live['commands']} commands")


if __name__ == "__main__":
    t.main()
