"""The progress line (tools/tandem_cli/progress.py): drawn on a terminal, silent otherwise, both
for the helper itself and for `tandem run`, whose fake plant advances the sim clock file. The
terminal is a real pseudo-terminal (pty)."""

import io
import os
import pty
import select
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import yaml

SOURCE_DIR = os.environ.get("TANDEM_SOURCE_DIR") or os.path.abspath(
    os.path.join(os.path.dirname(__file__), "..", ".."))
TOOLS_DIR = os.path.join(SOURCE_DIR, "tools")
sys.path.insert(0, TOOLS_DIR)

from tandem_cli.progress import Progress, interactive  # noqa: E402

# Advances TANDEM_SIM_CLOCK_FILE from 0 to 2 s of sim time over about 1.5 s, then exits 0.
FAKE_PLANT = """\
#!{python} -S
import os, sys, time
if "--check" in sys.argv:  # the runner's check before it starts anything
    sys.exit(0)
clock = os.environ["TANDEM_SIM_CLOCK_FILE"]
for i in range(1, 31):
    with open(clock + ".tmp", "w") as f:
        f.write("%.6f\\n" % (i * 2.0 / 30))
    os.rename(clock + ".tmp", clock)
    time.sleep(0.05)
"""


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class Helper(unittest.TestCase):
    def test_silent_when_not_a_terminal(self):
        stream = io.StringIO()
        self.assertFalse(interactive(stream))
        with Progress(total=10, unit="s", stream=stream) as bar:
            for i in range(5):
                bar.update(i, force=True)
        self.assertEqual(stream.getvalue(), "")

    def test_draws_one_line_with_derived_rate_and_erases_it(self):
        stream = io.StringIO()
        clock = FakeClock()
        bar = Progress(total=10, unit="s", label="sim", stream=stream, enabled=True,
                       rate_scale=1000, rate_unit="steps/s", clock=clock, min_interval_s=0.2)
        bar.update(0.0)
        clock.now = 1.0
        bar.update(2.5)   # 2.5 sim s in 1 wall s at 1000 steps per sim s
        clock.now = 1.1
        bar.update(2.6)   # within min_interval_s: not drawn
        text = stream.getvalue()
        self.assertEqual(text.count("\r"), 2, repr(text))
        self.assertIn("sim 2.5 / 10.0 s   25%  2500 steps/s", text)
        self.assertNotIn("2.6", text)
        self.assertNotIn("\n", text)
        bar.close()
        self.assertTrue(stream.getvalue().endswith("\r\x1b[K"))

    def test_pty_is_interactive(self):
        master, slave = pty.openpty()
        try:
            with os.fdopen(slave, "w", closefd=False) as stream:
                self.assertTrue(interactive(stream))
        finally:
            os.close(master)
            os.close(slave)


class TandemRun(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="tandem-progress-test-")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)
        bin_dir = os.path.join(self.tmp, "bin")
        os.makedirs(bin_dir)
        plant = os.path.join(bin_dir, "fake-plant")
        with open(plant, "w") as handle:
            handle.write(FAKE_PLANT.format(python=sys.executable))
        os.chmod(plant, 0o755)
        self.tandem = os.path.join(bin_dir, "tandem")
        os.symlink(os.path.join(TOOLS_DIR, "tandem"), self.tandem)
        self.files = {}
        for name, content in (("scenario.yaml", {"duration_s": 2.0}),
                              ("params.yaml", {"control": {"rate_hz": 1000}}),
                              ("compose.yaml", {"name": "progress-test", "services": {
                                  "plant": {"command": ["fake-plant"],
                                            "x-tandem": {"role": "plant"}}}})):
            self.files[name] = os.path.join(self.tmp, name)
            with open(self.files[name], "w") as handle:
                yaml.safe_dump(content, handle)
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("TANDEM_")}
        self.env["TANDEM_STATE_DIR"] = os.path.join(self.tmp, "state")
        self.env["TERM"] = "xterm"

    def argv(self, out):
        return [self.tandem, "run", "--compose", self.files["compose.yaml"], "--scenario",
                self.files["scenario.yaml"], "--params", self.files["params.yaml"],
                "--out", os.path.join(self.tmp, out)]

    def test_progress_on_a_terminal(self):
        master, slave = pty.openpty()
        proc = subprocess.Popen(self.argv("tty"), stdin=subprocess.DEVNULL, stdout=slave,
                                stderr=slave, env=self.env, close_fds=True)
        os.close(slave)
        output = b""
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    chunk = os.read(master, 4096)
                except OSError:  # EIO: every writer has closed the terminal
                    break
                if not chunk:
                    break
                output += chunk
            elif proc.poll() is not None:
                break
        os.close(master)
        self.assertEqual(proc.wait(timeout=30), 0, output.decode(errors="replace"))
        text = output.decode(errors="replace")
        self.assertIn("\rtandem run: sim ", text)
        self.assertIn(" / 2.0 s", text)
        self.assertIn("steps/s", text)
        self.assertIn("tandem run: finished", text)

    def test_quiet_when_not_on_a_terminal(self):
        res = subprocess.run(self.argv("pipe"), stdin=subprocess.DEVNULL, capture_output=True,
                             text=True, env=self.env, timeout=90)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertIn("tandem run: finished", res.stdout)
        for stream in (res.stdout, res.stderr):
            self.assertNotIn("steps/s", stream)
            self.assertNotIn("\r", stream)


if __name__ == "__main__":
    unittest.main(verbosity=2)
