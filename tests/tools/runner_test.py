"""Tests of the `tandem` runner (tools/tandem, tools/tandem_cli) with fake services.

The fakes are small Python programs written into a temporary bin directory: they record
their argv, environment and pid, and then behave as their command line says (sleep, exit
with a code and a message, ignore SIGINT/SIGTERM, fail the first N starts, map a library)."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import yaml

SOURCE_DIR = os.environ.get("TANDEM_SOURCE_DIR") or os.path.abspath(
    os.path.join(os.path.dirname(__file__), "..", ".."))
TOOLS_DIR = os.path.join(SOURCE_DIR, "tools")
ENTRY = os.path.join(TOOLS_DIR, "tandem")
BUILD_DIR = os.environ.get("TANDEM_BUILD_DIR") or os.path.join(SOURCE_DIR, "build")
# The fault grammar's parser (tools/faultspec), which the runner runs: the fake bin
# directories get a link to it, and this process (tests that call tandem_cli.fault) its path.
FAULTSPEC = (os.environ.get("TANDEM_FAULTSPEC")
             or os.path.join(BUILD_DIR, "bin", "tandem-faultspec"))
os.environ["TANDEM_FAULTSPEC"] = FAULTSPEC
sys.path.insert(0, TOOLS_DIR)

from tandem_cli import compose, procinfo, run_end  # noqa: E402
from tandem_cli.errors import UsageError  # noqa: E402
from tandem_cli.interpolate import interpolate  # noqa: E402

# A run's generous wall-clock limit: the machine may be busy building C++ in parallel.
RUN_LIMIT_S = 90

FAKE_SERVICE = """\
#!{python} -S
import ctypes, json, os, signal, sys, time

args = sys.argv[1:]


def opt(name, default=None):
    return args[args.index(name) + 1] if name in args else default


name = opt("--name")
if "--check" in args:  # the runner's check of every service before it starts any
    if opt("--check-error"):
        print(f"{{name}}: " + opt("--check-error"), file=sys.stderr)
        sys.exit(2)
    sys.exit(0)
record_dir = os.environ["FAKE_RECORD_DIR"]
if "--ignore-int" in args:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
if "--ignore-term" in args:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
library = {{"fastdds": "libfastrtps.so.2.9", "cyclonedds": "libddsc.so.0"}}.get(opt("--dds"))
if os.environ.get("FAKE_LIB_DIR") and library:
    ctypes.CDLL(os.path.join(os.environ["FAKE_LIB_DIR"], library))
record = {{"name": name, "argv": sys.argv, "pid": os.getpid(), "pgid": os.getpgid(0),
          "started": time.monotonic(),
          "env": {{k: v for k, v in os.environ.items() if k.startswith(("TANDEM_", "FAKE_"))}}}}
path = os.path.join(record_dir, f"{{name}}-{{os.getpid()}}.json")
with open(path + ".tmp", "w") as handle:
    json.dump(record, handle)
os.rename(path + ".tmp", path)
print(f"{{name}} started", flush=True)
if opt("--fail-times"):
    counter = os.path.join(record_dir, f"{{name}}.count")
    starts = int(open(counter).read()) + 1 if os.path.exists(counter) else 1
    open(counter, "w").write(str(starts))
    if starts <= int(opt("--fail-times")):
        print(f"{{name}}: failing start {{starts}}", flush=True)
        sys.exit(5)
if opt("--after"):  # NAME=COUNT: wait until NAME has started COUNT times
    other, count = opt("--after").split("=")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and sum(
            entry.startswith(other + "-") and entry.endswith(".json")
            for entry in os.listdir(record_dir)) < int(count):
        time.sleep(0.05)
if opt("--record-rows"):  # a plant's flight record: trajectory.csv with N rows, summary.json
    out = os.environ["TANDEM_OUT"]
    with open(os.path.join(out, "trajectory.csv"), "w") as handle:
        handle.write("t_s,x_m\\n" + "".join(f"{{k * 0.001:.3f}},0\\n" for k in range(int(opt("--record-rows")))))
    with open(os.path.join(out, "summary.json"), "w") as handle:
        json.dump({{"scenario": "fake", "end": json.loads(opt("--plant-end", "{{}}"))}}, handle)
time.sleep(float(opt("--exit-after", "3600")))
if opt("--message"):
    print(opt("--message"), flush=True)
sys.exit(int(opt("--exit-code", "0")))
"""


def fake(name, *behaviour, program="fake-service", **fields):
    """A compose service running the fake program with a behaviour."""
    return {"image": "localhost/tandem:latest", "command": [program, "--name", name,
                                                            *map(str, behaviour)], **fields}


class RunnerCase(unittest.TestCase):
    """A temp dir with bin/ (fakes and a `tandem` symlink), a scenario, params and records."""

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="tandem-runner-test-")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)
        self.bin = os.path.join(self.tmp, "bin")
        self.records = os.path.join(self.tmp, "records")
        self.out = os.path.join(self.tmp, "out")
        os.makedirs(self.bin)
        os.makedirs(self.records)
        program = os.path.join(self.bin, "fake-service")
        with open(program, "w") as handle:
            handle.write(FAKE_SERVICE.format(python=sys.executable))
        os.chmod(program, 0o755)
        # Invoked through a symlink, as <build>/bin/tandem: services are found beside it.
        self.tandem = os.path.join(self.bin, "tandem")
        os.symlink(ENTRY, self.tandem)
        if os.path.exists(FAULTSPEC):
            os.symlink(FAULTSPEC, os.path.join(self.bin, "tandem-faultspec"))
        self.scenario = self._write("scenario.yaml", "duration_s: 1\n")
        self.params = self._write("params.yaml", "rate_hz: 1000\n")
        self.env = {key: value for key, value in os.environ.items()
                    if not key.startswith("TANDEM_")}
        self.env.update(FAKE_RECORD_DIR=self.records,
                        TANDEM_STATE_DIR=os.path.join(self.tmp, "state"))

    def _write(self, name, text):
        path = os.path.join(self.tmp, name)
        with open(path, "w") as handle:
            handle.write(text)
        return path

    def write_compose(self, services, name="runner-test"):
        return self._write("compose.yaml", yaml.safe_dump({"name": name, "services": services},
                                                          sort_keys=False))

    def tandem_cmd(self, *args, compose_file=None, timeout=RUN_LIMIT_S, env=None):
        argv = [self.tandem, *args]
        if compose_file:
            argv += ["--compose", compose_file]
        return subprocess.run(argv, capture_output=True, text=True, timeout=timeout,
                              env={**self.env, **(env or {})})

    def run_system(self, services, *extra, **kwargs):
        compose_file = self.write_compose(services)
        return self.tandem_cmd("run", "--scenario", self.scenario, "--params", self.params,
                               "--out", self.out, *extra, compose_file=compose_file, **kwargs)

    def recorded(self):
        """{service name: [records of each start]}, each list in start order."""
        records = []
        for entry in os.listdir(self.records):
            if entry.endswith(".json"):
                with open(os.path.join(self.records, entry)) as handle:
                    records.append(json.load(handle))
        result = {}
        for record in sorted(records, key=lambda r: r["started"]):
            result.setdefault(record["name"], []).append(record)
        return result

    def processes(self):
        with open(os.path.join(self.out, "processes.json")) as handle:
            return {entry["name"]: entry for entry in json.load(handle)}

    def end(self):
        """summary.json `end`: how the run ended."""
        with open(os.path.join(self.out, "summary.json")) as handle:
            return json.load(handle)["end"]

    def assert_all_gone(self):
        pids = [r["pid"] for runs in self.recorded().values() for r in runs]
        self.assertTrue(pids, "no fake service recorded its start")
        alive = [pid for pid in pids if procinfo.is_alive(pid)]
        self.assertEqual(alive, [], f"service processes left running: {alive}")

    def wait_for(self, predicate, what, timeout=RUN_LIMIT_S):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.05)
        self.fail(f"timed out waiting for {what}")


class InterpolationTest(unittest.TestCase):
    ENV = {"SET": "value", "EMPTY": ""}

    def test_plain_and_braced_variables(self):
        self.assertEqual(interpolate("a-$SET-${SET}-b", self.ENV), "a-value-value-b")
        self.assertEqual(interpolate("${UNSET}", self.ENV), "")

    def test_defaults_distinguish_unset_and_empty(self):
        self.assertEqual(interpolate("${UNSET:-d}", self.ENV), "d")
        self.assertEqual(interpolate("${EMPTY:-d}", self.ENV), "d")
        self.assertEqual(interpolate("${EMPTY-d}", self.ENV), "")
        self.assertEqual(interpolate("${UNSET-d}", self.ENV), "d")
        self.assertEqual(interpolate("${SET:-d}", self.ENV), "value")

    def test_nested_default_and_alternative(self):
        self.assertEqual(interpolate("${UNSET:-${SET}/x}", self.ENV), "value/x")
        self.assertEqual(interpolate("${SET:+alt}|${UNSET:+alt}", self.ENV), "alt|")

    def test_double_dollar_is_a_literal_dollar(self):
        self.assertEqual(interpolate("cost $$5 and $${SET}", self.ENV), "cost $5 and ${SET}")

    def test_required_variable_and_bad_syntax_are_usage_errors(self):
        with self.assertRaisesRegex(UsageError, "UNSET.*give a scenario"):
            interpolate("${UNSET:?give a scenario}", self.ENV)
        for bad in ("${SET", "$ x", "${SET!x}", "${}"):
            with self.assertRaises(UsageError, msg=bad):
                interpolate(bad, self.ENV)


class ComposeTest(RunnerCase):
    def test_dependency_order_and_cycles(self):
        order = compose.dependency_order({"plant": ["a", "b"], "b": ["a"], "a": [], "c": []})
        self.assertEqual(order, ["a", "b", "plant", "c"])
        with self.assertRaisesRegex(UsageError, "cycle: a -> b -> a"):
            compose.dependency_order({"a": ["b"], "b": ["a"]})

    def test_load_interpolates_commands_and_environment(self):
        path = self.write_compose({
            "plant": fake("plant", "--out", "${OUT:-/out}", "--lit", "$$HOME",
                          environment={"X": "${X_VALUE-fallback}", "Y": "${EMPTY:-y}"},
                          restart="on-failure:4")})
        loaded = compose.load_compose(path, {"EMPTY": ""})
        service = loaded.services["plant"]
        self.assertEqual(service.command[-4:], ["--out", "/out", "--lit", "$HOME"])
        self.assertEqual(service.environment, {"X": "fallback", "Y": "y"})
        self.assertEqual(service.restart, compose.RestartPolicy("on-failure", 4))
        self.assertEqual(loaded.project, "runner-test")

    def test_deploy_restart_policy_wins(self):
        path = self.write_compose({"plant": fake("plant", restart="no", deploy={
            "restart_policy": {"condition": "on-failure", "max_attempts": 2, "delay": "1m30s"}})})
        policy = compose.load_compose(path, {}).services["plant"].restart
        self.assertEqual(policy, compose.RestartPolicy("on-failure", 2, 90.0))
        self.assertTrue(policy.allows(failed=True, restarts_so_far=1))
        self.assertFalse(policy.allows(failed=True, restarts_so_far=2))
        self.assertFalse(policy.allows(failed=False, restarts_so_far=0))

    def test_invalid_compose_files_name_the_problem(self):
        cases = [({"plant": fake("plant", depends_on=["ghost"])}, "unknown service 'ghost'"),
                 ({"plant": fake("plant", restart="sometimes")}, "restart 'sometimes'"),
                 ({"a": fake("a", depends_on=["plant"]), "plant": fake("plant", depends_on=["a"])},
                  "cycle"),
                 ({"plant": {"image": "x"}}, "'command' must be")]
        for services, message in cases:
            with self.subTest(message=message):
                with self.assertRaisesRegex(UsageError, message):
                    compose.load_compose(self.write_compose(services), {})

    def test_project_compose_file(self):
        path = os.path.join(SOURCE_DIR, "deploy", "compose.yaml")
        loaded = compose.load_compose(path, {"TANDEM_SCENARIO": "/s.yaml"})
        self.assertEqual(loaded.project, "tandem")
        self.assertEqual(loaded.plant(), "plant")
        order = loaded.start_order()
        self.assertEqual(order[-1], "plant")
        self.assertEqual(len(order), 8)
        plant = loaded.services["plant"]
        self.assertIn("/s.yaml", plant.command)
        self.assertEqual(plant.command[plant.command.index("--out") + 1], "/out")
        self.assertEqual(plant.environment, {"TANDEM_DDS": "cyclonedds", "TANDEM_DOMAIN_ID": "0"})
        agent = loaded.services["agent-2"].command
        self.assertEqual(agent[agent.index("--uav") + 1], "2")
        with self.assertRaisesRegex(UsageError, "TANDEM_SCENARIO"):
            compose.load_compose(path, {})


class ProcInfoTest(unittest.TestCase):
    MAPS = [
        "7f00-7f01 r-xp 00000000 08:01 11 /usr/lib/x86_64-linux-gnu/libfastrtps.so.2.9.1\n",
        "7f01-7f02 r--p 00001000 08:01 11 /usr/lib/x86_64-linux-gnu/libfastrtps.so.2.9.1\n",
        "7f02-7f03 r-xp 00000000 08:01 12 /opt/lib/libddsc.so.0.10.2 (deleted)\n",
        "7f03-7f04 rw-p 00000000 00:00 0 [heap]\n",
        "7f04-7f05 rw-p 00000000 00:00 0\n",
        "7f05-7f06 r-xp 00000000 08:01 13 /usr/lib/libnot-libddsc.so\n",
    ]

    def test_paths_and_patterns_from_map_lines(self):
        paths = procinfo.mapped_paths(self.MAPS)
        self.assertEqual(paths, ["/usr/lib/x86_64-linux-gnu/libfastrtps.so.2.9.1",
                                 "/opt/lib/libddsc.so.0.10.2", "/usr/lib/libnot-libddsc.so"])
        found = procinfo.match_libraries(paths, procinfo.DDS_LIBRARY_PATTERNS)
        self.assertEqual(found, {"fastdds": [paths[0]], "cyclonedds": [paths[1]]})

    def test_live_process_maps_libc_and_not_dds(self):
        child = subprocess.Popen([sys.executable, "-S", "-c", "import time; time.sleep(30)"])
        self.addCleanup(child.wait)
        self.addCleanup(child.kill)
        time.sleep(0.3)
        found = procinfo.mapped_libraries(child.pid, {"libc": re.compile(r"^libc[.-]")})
        self.assertIn("libc", found)
        self.assertTrue(os.path.isfile(found["libc"][0]), found)
        self.assertEqual(procinfo.mapped_libraries(child.pid), {})
        self.assertTrue(procinfo.is_alive(child.pid, procinfo.start_ticks(child.pid)))
        self.assertFalse(procinfo.is_alive(child.pid, procinfo.start_ticks(child.pid) + 1))

    def test_gone_process(self):
        child = subprocess.Popen([sys.executable, "-S", "-c", "pass"])
        child.wait()
        self.assertEqual(procinfo.mapped_libraries(child.pid), {})
        self.assertFalse(procinfo.is_alive(child.pid))
        self.assertIsNone(procinfo.start_ticks(child.pid))


class CliTest(RunnerCase):
    def test_help_lists_commands_and_unknown_command_fails(self):
        result = self.tandem_cmd("--help")
        self.assertEqual(result.returncode, 0)
        for name in ("run", "up", "down", "ps", "logs"):
            self.assertRegex(result.stdout, rf"\n  {name} ")
        self.assertNotIn("_supervise", result.stdout)
        result = self.tandem_cmd("frobnicate")
        self.assertEqual(result.returncode, 2)
        self.assertIn("unknown command 'frobnicate'", result.stderr)
        for name in ("run", "up", "down", "ps", "logs"):
            self.assertEqual(self.tandem_cmd(name, "--help").returncode, 0, name)

    def test_usage_errors_exit_2_with_clear_messages(self):
        services = {"agent-1": fake("agent-1"), "plant": fake("plant", depends_on=["agent-1"])}
        cases = [(["--dds", "zenoh"], "unknown DDS vendor 'zenoh'"),
                 (["--dds-of", "ghost=fastdds"],
                  "unknown service 'ghost'; services are: agent-1, plant"),
                 (["--dds-of", "agent-1=opendds"], "unknown DDS vendor 'opendds'"),
                 (["--dds-of", "agent-1"], "expected SERVICE=VENDOR"),
                 (["--mode", "fast"], "--mode 'fast': expected lockstep or realtime"),
                 (["--set", "novalue"], "expected KEY=VALUE"),
                 (["--domain", "999"], "--domain '999'"),
                 (["--timeout-s", "-1"], "not a positive number")]
        for extra, message in cases:
            with self.subTest(extra=extra):
                result = self.run_system(services, *extra)
                self.assertEqual(result.returncode, 2, result.stderr)
                self.assertIn(message, result.stderr)
                self.assertNotIn("Traceback", result.stderr)
        self.assertEqual(self.recorded(), {}, "a service started despite a usage error")

    def test_missing_inputs_exit_2(self):
        services = {"plant": fake("plant")}
        self.scenario = os.path.join(self.tmp, "nope.yaml")
        result = self.run_system(services)
        self.assertEqual(result.returncode, 2)
        self.assertIn("--scenario", result.stderr)
        self.assertIn("nope.yaml", result.stderr)
        self.scenario = self.params
        result = self.run_system({"plant": fake("plant", program="tandem-missing")})
        self.assertEqual(result.returncode, 2)
        self.assertIn("service 'plant': executable 'tandem-missing' not found", result.stderr)
        result = self.tandem_cmd("run", "--scenario", self.scenario, "--params", self.params,
                                 "--out", self.out, compose_file=os.path.join(self.tmp, "x.yml"))
        self.assertEqual(result.returncode, 2)
        self.assertIn("x.yml", result.stderr)


class RunTest(RunnerCase):
    def test_order_vendors_arguments_and_process_table(self):
        lib_dir = os.path.join(self.tmp, "lib")
        self._fake_dds_libraries(lib_dir)
        services = {
            "plant": fake("plant", "--after", "agent-2=1", "--exit-after", 2,
                          depends_on=["agent-1", "agent-2", "controller"]),
            "agent-1": fake("agent-1", "--out", "${TANDEM_OUT}", depends_on=["controller"]),
            "agent-2": fake("agent-2", environment={"FAKE_MODE": "${TANDEM_MODE}-$${literal}"}),
            "controller": fake("controller"),
        }
        result = self.run_system(services, "--dds-of", "agent-2=fastdds", "--set", "k=v",
                                 "--set", "a.b=2", "--log-level", "debug", "--domain", "7",
                                 "--mode", "realtime", env={"FAKE_LIB_DIR": lib_dir})
        self.assertEqual(result.returncode, 0, result.stderr)
        table = self.processes()
        self.assertEqual(list(table), ["controller", "agent-1", "agent-2", "plant"])
        runs = self.recorded()
        for name, (record,) in runs.items():
            vendor = "fastdds" if name == "agent-2" else "cyclonedds"
            argv = record["argv"]
            self.assertEqual(argv[argv.index("--dds") + 1], vendor, name)
            self.assertEqual(argv[-6:], ["--set", "k=v", "--set", "a.b=2",
                                         "--log-level", "debug"], name)
            self.assertEqual(record["env"]["TANDEM_DDS"], vendor)
            self.assertEqual(record["env"]["TANDEM_DOMAIN_ID"], "7")
            self.assertEqual(table[name]["pid"], record["pid"])
            self.assertEqual(record["pgid"], record["pid"], "its own process group")
            self.assertEqual(table[name]["vendor"], vendor)
        agent1 = runs["agent-1"][0]["argv"]
        self.assertEqual(agent1[agent1.index("--out") + 1], self.out)
        self.assertEqual(runs["agent-2"][0]["env"]["FAKE_MODE"], "realtime-${literal}")
        self.assertEqual(len({entry["pid"] for entry in table.values()}), 4)
        self.assertEqual(table["plant"]["exit_code"], 0)
        # The maps were read while the fakes ran: each maps its own vendor's library only.
        self.assertTrue(table["agent-2"]["dds_library"].endswith("/libfastrtps.so.2.9"), table)
        self.assertEqual(len(table["agent-2"]["dds_libraries_mapped"]), 1)
        self.assertTrue(table["plant"]["dds_library"].endswith("/libddsc.so.0"))
        self.assertFalse(any("libfastrtps" in p for p in table["plant"]["dds_libraries_mapped"]))
        self.assertIn("SERVICE", result.stdout)
        self.assert_all_gone()

    def _fake_dds_libraries(self, lib_dir):
        """Copies of a small real library under the DDS vendors' names, for fakes to map."""
        import zlib  # noqa: F401  (maps libz into this process when zlib is a module)
        found = procinfo.mapped_libraries(os.getpid(), {"z": re.compile(r"^libz\.so")})
        candidates = found.get("z", []) + ["/lib/x86_64-linux-gnu/libz.so.1",
                                           "/usr/lib/x86_64-linux-gnu/libz.so.1"]
        source = next((path for path in candidates if os.path.isfile(path)), None)
        # zlib1g is part of every Debian system (Priority: required): not finding it is a failure.
        self.assertIsNotNone(source, f"no libz to stand in for the DDS libraries (looked at {candidates})")
        os.makedirs(lib_dir)
        for name in ("libfastrtps.so.2.9", "libddsc.so.0"):
            shutil.copy(source, os.path.join(lib_dir, name))

    def test_failing_service_is_reported_and_the_rest_stopped(self):
        services = {
            "allocator": fake("allocator", "--exit-after", 0.5, "--exit-code", 3,
                              "--message", "allocator: rotor table missing"),
            "agent-1": fake("agent-1"),
            "plant": fake("plant", depends_on=["allocator", "agent-1"]),
        }
        result = self.run_system(services)
        self.assertEqual(result.returncode, 1, result.stderr)
        self.assertIn("tandem run: service 'allocator' failed (exit code 3): "
                      "allocator: rotor table missing", result.stderr)
        table = self.processes()
        self.assertEqual(table["allocator"]["exit_code"], 3)
        self.assertEqual(table["agent-1"]["stopped_with"], "SIGINT")
        end = self.end()
        self.assertEqual(end["reason"], "service-failed")
        self.assertEqual(end["exit_code"], 1)
        self.assertEqual(end["service"], {"name": "allocator", "exit_code": 3, "signal": None,
                                          "restarts": 0})
        self.assertIn("service 'allocator' failed (exit code 3)", end["detail"])
        # This fake plant writes no flight record: the runner says so, and counts no rows.
        self.assertIn("the plant wrote no flight record", end["detail"])
        self.assertIsNone(end["steps_flown"])
        self.assertIsNone(end["trajectory_rows"])
        self.assert_all_gone()

    def test_a_service_that_refuses_its_configuration_starts_nothing(self):
        # Every service's own --check runs before any starts; the first refusal is the run's.
        services = {
            "allocator": fake("allocator", "--check-error", "--set: key 'control.rate_hz': value -1: expected > 0"),
            "agent-1": fake("agent-1"),
            "plant": fake("plant", depends_on=["allocator", "agent-1"]),
        }
        result = self.run_system(services)
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn("tandem run: service 'allocator' refuses its configuration: allocator: --set: key "
                      "'control.rate_hz': value -1: expected > 0", result.stderr)
        self.assertEqual(self.recorded(), {}, "a service was started")
        self.assertFalse(os.path.exists(os.path.join(self.out, "processes.json")))

    def test_plant_record_is_kept_and_the_end_says_why(self):
        plant_end = {"reason": "signal", "detail": "stopped by SIGINT", "exit_code": 0,
                     "steps_flown": 61}
        services = {
            "agent-1": fake("agent-1", "--exit-after", 0.3, "--exit-code", 9),
            "plant": fake("plant", "--record-rows", 7, "--plant-end", json.dumps(plant_end),
                          "--exit-after", 1.0, "--exit-code", 3, "--message",
                          "plant: no rotor command from any agent", depends_on=["agent-1"]),
        }
        # agent-1 fails first: the run ends as service-failed, the plant stopped by SIGINT.
        result = self.run_system(services)
        self.assertEqual(result.returncode, 1, result.stderr)
        end = self.end()
        self.assertEqual(end["reason"], "service-failed")
        self.assertEqual(end["service"]["name"], "agent-1")
        self.assertEqual(end["service"]["exit_code"], 9)
        self.assertEqual(end["steps_flown"], 61)
        self.assertEqual(end["trajectory_rows"], 7)
        self.assertEqual(end["plant"], plant_end)
        with open(os.path.join(self.out, "summary.json")) as handle:
            self.assertEqual(json.load(handle)["scenario"], "fake")

    def test_plant_exit_code_3_is_a_peer_timeout(self):
        plant_end = {"reason": "peer-timeout", "detail": "no rotor command", "exit_code": 3,
                     "steps_flown": 40}
        services = {
            "agent-1": fake("agent-1"),
            "plant": fake("plant", "--record-rows", 4, "--plant-end", json.dumps(plant_end),
                          "--exit-after", 0.3, "--exit-code", 3, "--message",
                          "plant: no rotor command from any agent", depends_on=["agent-1"]),
        }
        result = self.run_system(services)
        self.assertEqual(result.returncode, 1, result.stderr)
        end = self.end()
        self.assertEqual(end["reason"], "peer-timeout")
        self.assertEqual(end["exit_code"], 1)
        self.assertEqual(end["service"]["name"], "plant")
        self.assertEqual(end["service"]["exit_code"], 3)
        self.assertIn("plant: no rotor command from any agent", end["detail"])
        self.assertEqual((end["steps_flown"], end["trajectory_rows"]), (40, 4))
        self.assertEqual(end["plant"], plant_end)

    def test_completed_run_says_so(self):
        plant_end = {"reason": "completed", "detail": "", "exit_code": 0, "steps_flown": 30}
        services = {"plant": fake("plant", "--record-rows", 3, "--plant-end",
                                  json.dumps(plant_end), "--exit-after", 0.2)}
        result = self.run_system(services)
        self.assertEqual(result.returncode, 0, result.stderr)
        end = self.end()
        self.assertEqual((end["reason"], end["exit_code"], end["steps_flown"], end["trajectory_rows"]),
                         ("completed", 0, 30, 3))
        self.assertNotIn("service", end)
        self.assertEqual(end["plant"], plant_end)

    def test_stop_escalates_to_sigterm_and_sigkill(self):
        services = {
            "stubborn": fake("stubborn", "--ignore-int"),
            "deaf": fake("deaf", "--ignore-int", "--ignore-term"),
            "plant": fake("plant", "--exit-after", 1, depends_on=["stubborn", "deaf"]),
        }
        started = time.monotonic()
        result = self.run_system(services)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertGreaterEqual(time.monotonic() - started, 5.0, "3 s + 2 s of grace")
        table = self.processes()
        self.assertEqual(table["stubborn"]["stopped_with"], "SIGTERM")
        self.assertEqual(table["stubborn"]["signal"], "SIGTERM")
        self.assertEqual(table["deaf"]["stopped_with"], "SIGKILL")
        self.assertEqual(table["deaf"]["signal"], "SIGKILL")
        self.assertRegex(result.stderr, r"SIGKILL: deaf \(pid \d+\)")
        self.assertNotIn("stubborn", result.stderr)
        self.assert_all_gone()

    def test_on_failure_restarts_are_counted(self):
        services = {
            "flaky": fake("flaky", "--fail-times", 2, restart="on-failure",
                          deploy={"restart_policy": {"max_attempts": 3}}),
            "plant": fake("plant", "--after", "flaky=3", "--exit-after", 0.5,
                          depends_on=["flaky"]),
        }
        result = self.run_system(services)
        self.assertEqual(result.returncode, 0, result.stderr)
        table = self.processes()
        self.assertEqual(table["flaky"]["restarts"], 2)
        runs = self.recorded()["flaky"]
        self.assertEqual(len(runs), 3)
        self.assertEqual(table["flaky"]["pid"], runs[-1]["pid"])
        with open(table["flaky"]["log"]) as handle:
            log = handle.read()
        self.assertIn("failing start 1", log)
        self.assertIn("failing start 2", log)
        self.assert_all_gone()

    def test_restarts_stop_at_max_attempts(self):
        services = {
            "flaky": fake("flaky", "--fail-times", 10, restart="on-failure:1"),
            "plant": fake("plant", depends_on=["flaky"]),
        }
        result = self.run_system(services)
        self.assertEqual(result.returncode, 1, result.stderr)
        self.assertIn("service 'flaky' failed (exit code 5): flaky: failing start 2",
                      result.stderr)
        self.assertEqual(self.processes()["flaky"]["restarts"], 1)
        self.assert_all_gone()

    def test_early_clean_exit_of_another_service_fails_the_run(self):
        services = {"bridge": fake("bridge", "--exit-after", 0.2, "--message", "bye"),
                    "plant": fake("plant", depends_on=["bridge"])}
        result = self.run_system(services)
        self.assertEqual(result.returncode, 1)
        self.assertIn("service 'bridge' failed (exit code 0): bye (before the plant finished)",
                      result.stderr)
        self.assert_all_gone()

    def test_timeout_names_what_still_runs(self):
        services = {"agent-1": fake("agent-1"), "plant": fake("plant", depends_on=["agent-1"])}
        result = self.run_system(services, "--timeout-s", "1.5")
        self.assertEqual(result.returncode, 1)
        self.assertIn("timed out after 1.5 s; still running: agent-1, plant", result.stderr)
        end = self.end()
        self.assertEqual((end["reason"], end["exit_code"]), ("timeout", 1))
        self.assertIn("timed out after 1.5 s", end["detail"])
        self.assert_all_gone()

    def test_sigterm_to_the_runner_stops_every_service(self):
        services = {"agent-1": fake("agent-1", "--ignore-int"), "agent-2": fake("agent-2"),
                    "plant": fake("plant", depends_on=["agent-1", "agent-2"])}
        compose_file = self.write_compose(services)
        runner = subprocess.Popen(
            [self.tandem, "run", "--scenario", self.scenario, "--params", self.params,
             "--out", self.out, "--compose", compose_file, "--quiet"],
            env=self.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.addCleanup(runner.kill)
        self.wait_for(lambda: len(self.recorded()) == 3, "all three fakes to start")
        runner.send_signal(signal.SIGTERM)
        _, stderr = runner.communicate(timeout=RUN_LIMIT_S)
        self.assertEqual(runner.returncode, 128 + signal.SIGTERM, stderr)
        self.assertIn("interrupted by SIGTERM", stderr)
        self.assertEqual(self.processes()["agent-1"]["stopped_with"], "SIGTERM")
        end = self.end()
        self.assertEqual((end["reason"], end["exit_code"]), ("signal", 128 + signal.SIGTERM))
        self.assertEqual(end["detail"], "interrupted by SIGTERM; the plant wrote no flight record "
                                        "(trajectory.csv, summary.json missing)")
        self.assert_all_gone()


class UpDownTest(RunnerCase):
    def test_up_ps_logs_down_round_trip(self):
        services = {"agent-1": fake("agent-1"),
                    "flaky": fake("flaky", "--exit-after", 0.2, "--exit-code", 4,
                                  "--message", "flaky gave up"),
                    "plant": fake("plant", "--exit-after", 0.5,
                                  depends_on=["agent-1", "flaky"])}
        compose_file = self.write_compose(services)
        up_args = ("up", "--scenario", self.scenario, "--params", self.params, "--out", self.out)
        result = self.tandem_cmd(*up_args, compose_file=compose_file)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.addCleanup(self.tandem_cmd, "down", compose_file=compose_file)
        again = self.tandem_cmd(*up_args, compose_file=compose_file)
        self.assertEqual(again.returncode, 1)
        self.assertIn("already up", again.stderr)

        def states():
            shown = self.tandem_cmd("ps", "--json", compose_file=compose_file)
            self.assertEqual(shown.returncode, 0, shown.stderr)
            return json.loads(shown.stdout)

        # The plant's clean exit and flaky's failure leave agent-1 running until `down`.
        self.wait_for(lambda: [s["status"] for s in states()["services"]]
                      == ["running", "exited (4)", "exited (0)"], "the plant and flaky to exit")
        current = states()
        supervisor_pid = current["supervisor_pid"]
        self.assertTrue(procinfo.is_alive(supervisor_pid))
        table = self.tandem_cmd("ps", compose_file=compose_file).stdout
        self.assertRegex(table, r"SERVICE\s+PID\s+STATUS\s+VENDOR\s+RESTARTS\s+UPTIME")
        self.assertRegex(table, r"agent-1\s+\d+\s+running\s+cyclonedds\s+0\s+\d+s")
        logs = self.tandem_cmd("logs", "--tail", "1", compose_file=compose_file).stdout
        self.assertIn("flaky   | flaky gave up\n", logs)
        self.assertIn("agent-1 | agent-1 started\n", logs)
        bad = self.tandem_cmd("logs", "ghost", compose_file=compose_file)
        self.assertEqual(bad.returncode, 2)
        self.assertIn("unknown service 'ghost'", bad.stderr)

        down = self.tandem_cmd("down", compose_file=compose_file)
        self.assertEqual(down.returncode, 0, down.stderr)
        self.assertFalse(procinfo.is_alive(supervisor_pid))
        self.assert_all_gone()
        self.assertFalse(os.path.exists(self.env["TANDEM_STATE_DIR"]))
        gone = self.tandem_cmd("ps", compose_file=compose_file)
        self.assertEqual(gone.returncode, 1)
        self.assertIn("nothing is up", gone.stderr)
        self.assertIn("agent-1", self.processes())

    def test_up_with_a_usage_error_starts_nothing(self):
        compose_file = self.write_compose({"plant": fake("plant")})
        result = self.tandem_cmd("up", "--scenario", self.scenario, "--params", self.params,
                                 "--dds", "zenoh", compose_file=compose_file)
        self.assertEqual(result.returncode, 2)
        self.assertFalse(os.path.exists(self.env["TANDEM_STATE_DIR"]))
        self.assertEqual(self.recorded(), {})


class RunEndTest(unittest.TestCase):
    def test_a_row_cut_off_by_a_kill_is_not_counted(self):
        with tempfile.TemporaryDirectory() as out:
            self.assertIsNone(run_end.trajectory_rows(out))
            path = os.path.join(out, "trajectory.csv")
            with open(path, "w") as handle:
                handle.write("t_s,x_m\n")
            self.assertEqual(run_end.trajectory_rows(out), 0)
            with open(path, "a") as handle:
                handle.write("0,1\n0.01,2\n0.02,")
            self.assertEqual(run_end.trajectory_rows(out), 2)

    def test_a_summary_that_is_not_an_object_is_left_alone(self):
        with tempfile.TemporaryDirectory() as out:
            with open(os.path.join(out, "summary.json"), "w") as handle:
                handle.write("[1]")
            path, end = run_end.record(out, "timeout", "timed out", 1)
            self.assertEqual(os.path.basename(path), "end.json")
            with open(os.path.join(out, "summary.json")) as handle:
                self.assertEqual(handle.read(), "[1]")
            with open(path) as handle:
                self.assertEqual(json.load(handle), {"end": end})
            self.assertEqual(end, {"reason": "timeout", "detail": "timed out", "exit_code": 1,
                                   "steps_flown": None, "trajectory_rows": None})


class BuildTreeTest(unittest.TestCase):
    def test_build_bin_tandem_points_at_the_source_script(self):
        # CTest sets TANDEM_BUILD_DIR to the build that registered this test, where bin/tandem
        # exists (CMake makes it); by hand, without a build directory, there is nothing to check.
        build = os.environ.get("TANDEM_BUILD_DIR")
        if not build:
            self.skipTest("TANDEM_BUILD_DIR is not set (not run by CTest)")
        link = os.path.join(build, "bin", "tandem")
        self.assertTrue(os.path.islink(link) or os.path.exists(link), f"{link} is missing")
        self.assertEqual(os.path.realpath(link), os.path.realpath(ENTRY))


if __name__ == "__main__":
    unittest.main()
