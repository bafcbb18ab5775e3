"""tandem bench: measure the middleware baseline, the distributed loop and the simulator in one
run, side by side, and write DIR/bench.json and DIR/bench.md (docs/benchmarks.md explains the
figures). A benchmark, never a test: nothing here asserts a speed.

Sections (every one is in bench.json; a measurement that failed carries an "error"):
  machine      CPU, cores, kernel, vendor versions, QoS and publication modes, load average
  baseline     ping-pong of a PlantState on each vendor's own API, through Tandem's bus, and
               Cyclone's ddsperf: round trips and the bus overhead ratio per vendor
  lockstep     the 8-process closed loop on Fast, Cyclone and mixed: steps/s, chain time per
               step, its ratio to hops x raw one-way latency, the per-hop breakdown
  realtime     1 kHz: state -> rotor command latency, deadline misses, CPU % and RSS per process
  scaling      N = 2, 4, 8 quadrotors: lockstep steps/s, realtime p99 at 500 Hz and 1 kHz
  allocation   allocation compute time against N
  world        the plant's compute time per step in each world (built-in, DART)
  sim          tandem-sim on the paper mission in each world, simulated seconds per wall second
  optimisation the same lockstep and realtime runs with the hot-path changes off and on
  scheduling   the same realtime and lockstep runs with the normal scheduler and with the
               runtime's SCHED_FIFO (config/scheduling.yaml), interleaved
  recording    the same lockstep and realtime runs without and with `--record` (MCAP), and
               with a Foxglove bridge and a client on every channel, interleaved; how much of
               the flight the recording holds and the client received
"""

import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

SOURCE_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import yaml

TOOLS_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPO_DIR = os.path.dirname(TOOLS_DIR)
SECTIONS = ("machine", "baseline", "lockstep", "realtime", "scaling", "allocation", "world", "sim",
            "optimisation", "scheduling", "recording")
# The environment switch of real-time scheduling (common/runtime, docs/realtime.md).
SCHED_ENV = "TANDEM_SCHED_POLICY"
VENDORS = ("fastdds", "cyclonedds")
# The worlds the plant flies (plant.engine; docs/worlds.md).
ENGINES = ("builtin", "dart")
# The critical path of a lockstep step (ft_raw, human_wrench, reference, setpoint, wrench_cmd,
# allocation, rotor_cmd; docs/architecture.md): its segments and the DDS hops in each come from
# the plant, which measures them (summary.json timing.hops_us.<segment>.hops, timing.chain_hops).
MIXED = ("position-ctrl", "allocator", "agent-2")  # on Cyclone; everything else on Fast DDS
# The environment switch of the hot-path optimisations (common/runtime, docs/benchmarks.md).
LEGACY_ENV = "TANDEM_LEGACY_HOT_PATH"


class Durations:
    """How long each measurement runs: --quick keeps the whole bench near 2 minutes."""

    def __init__(self, quick):
        self.pingpong_samples = 2000 if quick else 20000
        self.pingpong_warmup = 200 if quick else 2000
        # Raw and bus alternate this many times; the ratio is of the medians of their p50s
        # (Fast DDS's reliable round trip is bimodal from one pair of processes to the next).
        self.pingpong_repeats = 1 if quick else 3
        self.ddsperf_s = 3 if quick else 10
        self.lockstep_s = 2.0 if quick else 9.0
        self.realtime_s = 3.0 if quick else 60.0
        # 2 s: a quick N = 2 run on an idle machine lasts about a second of wall time, which
        # must hold several process samples for a CPU-per-step figure.
        self.scaling_lockstep_s = 2.0 if quick else 9.0
        self.scaling_realtime_s = 2.0 if quick else 20.0
        self.allocation_iterations = 20000 if quick else 500000
        self.sim_runs = 1 if quick else 5
        self.world_steps = 2000 if quick else 20000
        self.world_repeats = 1 if quick else 5
        self.optimisation_repeats = 1 if quick else 2   # before/after pairs per case
        self.scheduling_repeats = 1 if quick else 2     # other/fifo pairs per case
        self.scheduling_realtime_s = 3.0 if quick else 30.0


class Progress:
    """One self-overwriting status line on a terminal; silent otherwise."""

    def __init__(self, total, stream=sys.stderr):
        self.total, self.done, self.stream = total, 0, stream
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.started = time.monotonic()

    def step(self, what):
        self.done += 1
        if self.tty:
            elapsed = time.monotonic() - self.started
            line = f"tandem bench [{self.done}/{self.total}] {elapsed:5.0f} s  {what}"
            self.stream.write("\r\033[K" + line[:120])
            self.stream.flush()

    def close(self):
        if self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()


class Bench:
    def __init__(self, bin_dir, out_dir, quick, domain, sections, progress=None):
        self.bin = bin_dir
        self.out = out_dir
        self.quick = quick
        self.domain = domain
        self.sections = sections
        self.d = Durations(quick)
        self.progress = progress or Progress(0, stream=open(os.devnull, "w"))
        self.failures = []
        self.result = {"quick": quick}

    # ------------------------------------------------------------------ helpers

    def exe(self, name):
        path = os.path.join(self.bin, name)
        if not os.access(path, os.X_OK):
            raise BenchError(f"{name} not found in {self.bin} (build the project)")
        return path

    def fail(self, where, error):
        self.failures.append(f"{where}: {error}")
        return {"error": str(error)}

    def scenario(self, name, duration_s):
        """A take-off and a push, so that every stage computes a real flight."""
        path = os.path.join(self.out, "scenarios", f"{name}.yaml")
        os.makedirs(os.path.dirname(path), exist_ok=True)
        takeoff = min(2.0, 0.3 * duration_s)
        push_at = takeoff + 0.2 * (duration_s - takeoff)
        text = {"name": name, "duration_s": duration_s,
                "takeoff": {"altitude_m": 1.0, "duration_s": round(takeoff, 3)},
                "forces": [{"start_s": round(push_at, 3),
                            "duration_s": round(0.3 * (duration_s - takeoff), 3),
                            "force_n": [3.0, 0.0, 0.0]}]}
        with open(path, "w") as f:
            yaml.safe_dump(text, f, sort_keys=False)
        return path

    def vehicle_files(self, n):
        """(params, compose) for N quadrotors: the beam's attachment points spread evenly,
        the sensor lists of N entries, the inertia derived from the geometry, and one agent
        service per UAV (copies of agent-1 of deploy/compose.yaml)."""
        if n == 2:
            return None, None
        with open(os.path.join(REPO_DIR, "config", "default.yaml")) as f:
            defaults = yaml.safe_load(f)["plant"]["sensors"]
        points = [[0.0, round(1.0 - 2.0 * i / (n - 1), 6), 0.0] for i in range(n)]
        fb, tb = defaults["force_bias_n"], defaults["torque_bias_nm"]
        params = {"plant": {"attachment_points_m": points, "inertia_kgm2": "derived",
                            "sensors": {"force_bias_n": [fb[i % 2] for i in range(n)],
                                        "torque_bias_nm": [tb[i % 2] for i in range(n)],
                                        "mounting_yaw_deg": [0.0 if i % 2 == 0 else 180.0
                                                             for i in range(n)]}}}
        with open(os.path.join(REPO_DIR, "deploy", "compose.yaml")) as f:
            compose = yaml.safe_load(f)
        services = compose["services"]
        template = services["agent-1"]
        for key in [k for k in services if k.startswith("agent-")]:
            del services[key]
        plant = services.pop("plant")
        for i in range(1, n + 1):
            agent = json.loads(json.dumps(template))
            command = agent["command"]
            command[command.index("--uav") + 1] = str(i)
            agent["x-tandem"] = {"role": "agent", "uav": i}
            services[f"agent-{i}"] = agent
        plant["depends_on"] = [k for k in services]
        services["plant"] = plant
        directory = os.path.join(self.out, "vehicles")
        os.makedirs(directory, exist_ok=True)
        params_path = os.path.join(directory, f"params-n{n}.yaml")
        compose_path = os.path.join(directory, f"compose-n{n}.yaml")
        # The compose file's own comments say what each field is for; here it is generated.
        with open(params_path, "w") as f:
            f.write(f"# {n} quadrotors on the beam (generated by tandem bench)\n")
            yaml.safe_dump(params, f, sort_keys=False, default_flow_style=None)
        with open(compose_path, "w") as f:
            f.write(f"# deploy/compose.yaml with {n} actuator agents (generated by tandem bench)\n")
            yaml.safe_dump(compose, f, sort_keys=False)
        return params_path, compose_path

    def tandem_run(self, label, duration_s, mode, dds="cyclonedds", dds_of=(), sets=(),
                   params=None, compose=None, env=None, sample_processes=False, record=False, watch=False):
        """One `tandem run`; returns the plant's timing plus, when asked, CPU % and RSS. watch:
        with a Foxglove bridge on the domain and a client subscribed to every channel."""
        out = os.path.join(self.out, "runs", label)
        shutil.rmtree(out, ignore_errors=True)
        scenario = self.scenario(f"{label}", duration_s)
        cmd = [self.exe("tandem"), "run", "--scenario", scenario, "--out", out, "--mode", mode,
               "--dds", dds, "--domain", str(self.domain), "--quiet",
               "--timeout-s", str(max(120.0, 20 * duration_s))]
        for service in dds_of:
            cmd += ["--dds-of", f"{service}=cyclonedds"]
        for pair in sets:
            cmd += ["--set", pair]
        if params:
            cmd += ["--params", params]
        if compose:
            cmd += ["--compose", compose]
        if record:
            cmd += ["--record", os.path.join(out, "recording.mcap")]
        full_env = {**os.environ, **(env or {})}
        full_env["TANDEM_BIN_DIR"] = self.bin
        watcher = FoxgloveWatcher(self.exe("tandem"), self.domain, SOURCE_DIR, full_env) if watch else None
        started = time.monotonic()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=full_env)
        rate_hz = next((float(p.split("=", 1)[1]) for p in sets if p.startswith("control.rate_hz=")), 1000.0)
        usage = ProcessSampler(out, rate_hz, proc.pid) if sample_processes else None
        while proc.poll() is None:
            if usage:
                usage.sample()
            time.sleep(0.2)
        stdout, stderr = proc.communicate()
        wall = time.monotonic() - started
        watched = watcher.stop() if watcher else None
        if proc.returncode != 0:
            last = (stderr.strip().splitlines() or ["(no output)"])[-1]
            raise BenchError(f"tandem run exited {proc.returncode}: {last} (logs in {out}/logs)")
        foreign = foreign_state(os.path.join(out, "logs"))
        if foreign:
            # position-ctrl restores a TRANSIENT_LOCAL state it finds on the domain: in a fresh
            # run that is another system's, and the figures would be that mix's.
            raise BenchError(f"another Tandem system is on DDS domain {self.domain} ({foreign}); "
                             f"run the bench on a free domain (--domain)")
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        with open(os.path.join(out, "processes.json")) as f:
            processes = json.load(f)
        timing = summary["timing"]
        result = {"mode": mode, "steps": timing["steps"], "run_wall_s": round(wall, 2),
                  "vendors": {p["name"]: p["vendor"] for p in processes},
                  "dds_libraries": sorted({os.path.basename(p["dds_library"] or "?")
                                           for p in processes}),
                  "timing": timing,
                  # What the kernel said (processes.json `scheduling`), e.g. "SCHED_FIFO 50".
                  "policies": {f"{p['scheduling']['policy']} {p['scheduling']['priority']}"
                               for p in processes if p.get("scheduling")},
                  # The flight itself: a benchmark of a system that fell is no benchmark.
                  "flight": {k: summary.get(k) for k in ("crashed", "diverged", "max_tilt_deg",
                                                          "rms_position_error_m")}}
        if usage:
            result["processes"] = usage.report()
        if record:
            result["recording"] = self.recording_counts(os.path.join(out, "recording.mcap"), timing["steps"])
        if watched is not None:
            result["bridge_client"] = watched
        return result

    def recording_counts(self, path, steps):
        """What `tandem record info` says the recording holds of the flight."""
        info = subprocess.run([self.exe("tandem"), "record", "info", path, "--json"],
                              capture_output=True, text=True, timeout=300)
        if info.returncode != 0:
            raise BenchError(f"tandem record info {path}: {info.stderr.strip()}")
        described = json.loads(info.stdout)
        counts = {t["name"]: t["count"] for t in described["topics"]}
        state = counts.get("tandem/state", 0)
        return {"messages": described["messages"], "complete": described["complete"],
                "state_samples": state, "state_fraction": round(state / steps, 4) if steps else None,
                "bytes": os.path.getsize(path)}

    def pingpong(self, program, extra, best_effort):
        """One ping-pong pair on this bench's domain; the ping's JSON."""
        common = ["--samples", str(self.d.pingpong_samples), "--warmup",
                  str(self.d.pingpong_warmup), "--domain", str(self.domain), "--timeout-s", "60"]
        if best_effort:
            common.append("--best-effort")
        pong_cmd, ping_cmd = (program[1], program[0]) if isinstance(program, tuple) else (program, program)
        pong_extra, ping_extra = (extra[1], extra[0]) if isinstance(extra, tuple) else (extra, extra)
        pong = subprocess.Popen([pong_cmd, *pong_extra, "--role", "pong", *common],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            ping = subprocess.run([ping_cmd, *ping_extra, "--role", "ping", *common],
                                  capture_output=True, text=True, timeout=90)
        finally:
            try:
                pong.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pong.kill()
                pong.wait()
        if ping.returncode != 0:
            raise BenchError(f"{os.path.basename(ping_cmd)} ping exited {ping.returncode}: "
                             f"{ping.stderr.strip()[-300:]}")
        return json.loads(ping.stdout)

    # ------------------------------------------------------------------ sections

    def machine(self):
        cpu = "unknown"
        try:
            with open("/proc/cpuinfo") as f:
                for line in f:
                    if line.startswith("model name"):
                        cpu = line.split(":", 1)[1].strip()
                        break
        except OSError:
            pass
        return {
            "cpu": cpu, "cores": os.cpu_count(), "kernel": platform.release(),
            "os": _os_release(), "python": platform.python_version(),
            "load_average_at_start": list(os.getloadavg()),
            "commit": _git("rev-parse", "--short", "HEAD"),
            "commit_dirty": bool(_git("status", "--porcelain", "--untracked-files=no")),
            "vendor_packages": _packages(),
            "qos": {
                "lockstep": "reliable, KEEP_LAST 64, volatile, no deadline (every topic of the chain)",
                "realtime": "best-effort, KEEP_LAST 1, volatile, no DDS deadline (the 1 kHz streams)",
                "heartbeat": "reliable, KEEP_LAST 1, 10 Hz",
                "fastdds": "SYNCHRONOUS_PUBLISH_MODE, data sharing off, intra-process off, "
                           "UDPv4 on 127.0.0.1 only (deploy/fast/localhost.xml), listener delivery",
                "cyclonedds": "synchronous write, UDP on lo only, no multicast, no shared memory "
                              "(deploy/cyclone/localhost.xml), listener delivery",
            },
            "message": "tandem::PlantState, 201 bytes of CDR payload",
        }

    def baseline(self):
        raw = {"fastdds": self.exe("tandem-bench-raw-fastdds"),
               "cyclonedds": self.exe("tandem-bench-raw-cyclonedds")}
        bus = self.exe("tandem-bench-bus-pingpong")
        out = {"pingpong": {}, "bus_overhead_ratio": {}}
        for qos, best_effort in (("reliable", False), ("best_effort", True)):
            for vendor in VENDORS:
                runs = {"raw": [], "bus": []}
                for repeat in range(self.d.pingpong_repeats):
                    for kind, program, extra in (("raw", raw[vendor], []),
                                                 ("bus", bus, ["--dds", vendor])):
                        key = f"{kind}_{vendor}_{qos}"
                        self.progress.step(f"baseline: ping-pong {key} ({repeat + 1})")
                        try:
                            runs[kind].append(self.pingpong(program, extra, best_effort))
                        except BenchError as error:
                            out["pingpong"][key] = self.fail(f"baseline {key}", error)
                for kind, results in runs.items():
                    key = f"{kind}_{vendor}_{qos}"
                    if key in out["pingpong"] or not results:
                        continue
                    # The run with the median p50 stands for all; every p50 is kept.
                    results.sort(key=lambda e: e["rtt_us"]["p50"])
                    chosen = dict(results[len(results) // 2])
                    chosen["rtt_p50_each_run_us"] = [e["rtt_us"]["p50"] for e in results]
                    out["pingpong"][key] = chosen
                r, b = out["pingpong"].get(f"raw_{vendor}_{qos}", {}), out["pingpong"].get(f"bus_{vendor}_{qos}", {})
                if "rtt_us" in r and "rtt_us" in b:
                    out["bus_overhead_ratio"][f"{vendor}_{qos}"] = round(
                        b["rtt_us"]["p50"] / r["rtt_us"]["p50"], 3)
        self.progress.step("baseline: ping-pong bus fastdds <-> cyclonedds")
        try:
            cross = self.pingpong(bus, (["--dds", "fastdds"], ["--dds", "cyclonedds"]), False)
            cross["what"] = "tandem bus fastdds ping, cyclonedds pong"
            out["pingpong"]["bus_cross_vendor_reliable"] = cross
        except BenchError as error:
            out["pingpong"]["bus_cross_vendor_reliable"] = self.fail("baseline cross-vendor", error)
        self.progress.step("baseline: ddsperf")
        try:
            out["ddsperf"] = self.ddsperf()
        except BenchError as error:
            out["ddsperf"] = self.fail("baseline ddsperf", error)
        return out

    def ddsperf(self):
        ddsperf = shutil.which("ddsperf")
        if not ddsperf:
            raise BenchError("ddsperf not found (Debian package cyclonedds-tools; "
                             "tools/install-deps.sh installs it)")
        env = {**os.environ, "CYCLONEDDS_URI":
               "file://" + os.path.join(REPO_DIR, "deploy", "cyclone", "localhost.xml")}
        base = [ddsperf, "-i", str(self.domain), "-D", str(self.d.ddsperf_s + 1)]
        pong = subprocess.Popen([*base, "pong"], env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            ping = subprocess.run([*base[:-1], str(self.d.ddsperf_s), "ping", "size", "201"],
                                  env=env, capture_output=True, text=True,
                                  timeout=self.d.ddsperf_s + 30)
        finally:
            try:
                pong.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pong.kill()
                pong.wait()
        rows = [parse_ddsperf_line(line) for line in ping.stdout.splitlines()]
        rows = [r for r in rows if r]
        if not rows:
            raise BenchError(f"ddsperf printed no latency line (exit {ping.returncode}): "
                             f"{(ping.stdout + ping.stderr).strip()[-300:]}")
        # ddsperf prints one line per second; the median of its per-second figures.
        keys = rows[0].keys()
        return {"command": " ".join(os.path.basename(a) if i == 0 else a
                                    for i, a in enumerate(ping.args)),
                "seconds": len(rows), "size_bytes": 201, "qos": "reliable, KEEP_LAST 1 (ddsperf's own)",
                # ddsperf prints half the round trip (update_roundtrip((tnow - tsent) / 2)).
                "one_way_us": {k: round(statistics.median(r[k] for r in rows), 2) for k in keys},
                "rtt_us": {k: round(2 * statistics.median(r[k] for r in rows), 2) for k in keys}}

    def lockstep(self, baseline):
        out = {}
        configs = (("cyclonedds", "cyclonedds", ()), ("fastdds", "fastdds", ()),
                   ("mixed", "fastdds", MIXED))
        for name, dds, dds_of in configs:
            self.progress.step(f"lockstep: {name}")
            try:
                run = self.tandem_run(f"lockstep-{name}", self.d.lockstep_s, "lockstep", dds, dds_of,
                                      sample_processes=True)
            except BenchError as error:
                out[name] = self.fail(f"lockstep {name}", error)
                continue
            out[name] = lockstep_figures(run, raw_one_way(baseline, name))
        return out

    def realtime(self):
        out = {}
        for vendor in ("cyclonedds", "fastdds"):
            self.progress.step(f"realtime 1 kHz: {vendor} ({self.d.realtime_s:g} s)")
            try:
                run = self.tandem_run(f"realtime-{vendor}", self.d.realtime_s, "realtime", vendor,
                                      sample_processes=True)
            except BenchError as error:
                out[vendor] = self.fail(f"realtime {vendor}", error)
                continue
            out[vendor] = realtime_figures(run)
        return out

    def scaling(self, lockstep, realtime):
        # On the default vendor, Cyclone DDS: the faster one in every full run so far
        # (docs/benchmarks.md); choosing by this run's figures would make a loaded machine
        # pick at random.
        vendor = "cyclonedds"
        out = {"vendor": vendor, "n": {}}
        for n in (2, 4, 8):
            params, compose = self.vehicle_files(n)
            entry = {"processes": 6 + n}
            self.progress.step(f"scaling: N={n} lockstep")
            reuse = lockstep.get(vendor, {}) if n == 2 else {}
            if "steps_per_s" in reuse:
                # N = 2 is the lockstep section's run on this vendor: the same system.
                entry["lockstep_steps_per_s"] = reuse["steps_per_s"]
                entry["lockstep_cpu"] = lockstep_cpu(reuse.get("processes", {}))
                entry["lockstep_flight"] = reuse.get("flight")
                entry["lockstep_from"] = f"lockstep.{vendor}"
            else:
                try:
                    run = self.tandem_run(f"scaling-n{n}-lockstep", self.d.scaling_lockstep_s, "lockstep",
                                          vendor, params=params, compose=compose, sample_processes=True)
                    entry["lockstep_steps_per_s"] = round(run["timing"]["steps_per_s"], 1)
                    entry["lockstep_cpu"] = lockstep_cpu(run.get("processes", {}))
                    entry["lockstep_flight"] = run["flight"]
                except BenchError as error:
                    entry["lockstep"] = self.fail(f"scaling N={n} lockstep", error)
            for rate in (500, 1000):
                self.progress.step(f"scaling: N={n} realtime {rate} Hz")
                if n == 2 and rate == 1000 and "latency_us" in realtime.get(vendor, {}):
                    entry["realtime_1000hz"] = {k: v for k, v in realtime[vendor].items()
                                                if k not in ("latency_percentiles_us", "processes")}
                    entry["realtime_1000hz"]["from"] = f"realtime.{vendor}"
                    continue
                try:
                    run = self.tandem_run(f"scaling-n{n}-realtime-{rate}hz", self.d.scaling_realtime_s,
                                          "realtime", vendor, params=params, compose=compose,
                                          sets=[f"control.rate_hz={rate}"])
                    entry[f"realtime_{rate}hz"] = realtime_figures(run, with_percentiles=False)
                except BenchError as error:
                    entry[f"realtime_{rate}hz"] = self.fail(f"scaling N={n} {rate} Hz", error)
            out["n"][str(n)] = entry
        return out

    def allocation(self):
        self.progress.step("allocation compute time")
        res = subprocess.run([self.exe("tandem-bench-allocation"), "--n", "2,4,8,16",
                              "--iterations", str(self.d.allocation_iterations)],
                             capture_output=True, text=True, timeout=120)
        if res.returncode != 0:
            raise BenchError(f"tandem-bench-allocation exited {res.returncode}: {res.stderr.strip()}")
        return json.loads(res.stdout)

    def sim(self):
        """tandem-sim on the paper mission in each world (plant.engine)."""
        return sim_speeds(self.exe("tandem-sim"), os.path.join(REPO_DIR, "scenarios", "paper-mission.yaml"),
                          self.d.sim_runs, ENGINES, self.progress.step)

    def world(self):
        """The plant's compute time per step in each world (tandem-bench-world: chain::PlantStage,
        no DDS), hovering in the air and resting on the ground."""
        self.progress.step("plant step in each world")
        res = subprocess.run([self.exe("tandem-bench-world"), "--steps", str(self.d.world_steps),
                              "--repeats", str(self.d.world_repeats)],
                             capture_output=True, text=True, timeout=300)
        if res.returncode != 0:
            raise BenchError(f"tandem-bench-world exited {res.returncode}: {res.stderr.strip()}")
        return json.loads(res.stdout)

    def optimisation(self, baseline):
        """The same runs with the hot-path changes off (TANDEM_LEGACY_HOT_PATH=1) and on,
        interleaved so that the machine's load drifts over both alike."""
        out = {"switch": f"{LEGACY_ENV}=1 restores the previous hot path", "runs": {}}
        cases = [("lockstep_cyclonedds", "lockstep", "cyclonedds")]
        if not self.quick:
            cases += [("lockstep_fastdds", "lockstep", "fastdds"),
                      ("realtime_cyclonedds", "realtime", "cyclonedds")]
        # ABBA...: each variant runs as often first as second, so that a drifting load
        # favours neither; every run is kept, the entry is the run with the median rate.
        order = ["before", "after", "after", "before"][:2 * self.d.optimisation_repeats]
        envs = {"before": {LEGACY_ENV: "1"}, "after": {LEGACY_ENV: "0"}}
        for name, mode, vendor in cases:
            results = {"before": [], "after": []}
            duration = self.d.lockstep_s if mode == "lockstep" else min(self.d.realtime_s, 20.0)
            for i, variant in enumerate(order):
                self.progress.step(f"optimisation: {name} {variant}")
                try:
                    run = self.tandem_run(f"opt-{name}-{variant}-{i}", duration, mode, vendor,
                                          env=envs[variant], sample_processes=True)
                except BenchError as error:
                    results[variant].append(self.fail(f"optimisation {name} {variant}", error))
                    continue
                results[variant].append(lockstep_figures(run, raw_one_way(baseline, vendor))
                                        if mode == "lockstep" else realtime_figures(run, with_percentiles=False))
            entry = {}
            for variant, runs in results.items():
                key = (lambda r: r["steps_per_s"]) if mode == "lockstep" else (lambda r: r["latency_us"]["p50"])
                chosen, good = median_run(runs, key)
                entry[variant] = chosen
                if not good:
                    continue
                chosen["cpu_us_per_step_each_run"] = [(r.get("process_totals") or {}).get("cpu_us_per_step")
                                                      for r in good]
                if mode == "lockstep":
                    chosen["steps_per_s_each_run"] = [r["steps_per_s"] for r in good]
            out["runs"][name] = entry
        return out

    def scheduling(self):
        """Realtime on each vendor and lockstep on Cyclone DDS, with the normal scheduler
        (TANDEM_SCHED_POLICY=other) and with the runtime's plan (fifo), interleaved ABBA so that
        a drifting load favours neither. Each variant's entry is its run with the median
        deadline misses (realtime) or rate (lockstep); every run's figures are kept; what the
        kernel reported for each process is checked, so that a fifo run that did not get
        SCHED_FIFO shows."""
        out = {"switch": f"{SCHED_ENV}=other|fifo", "runs": {}}
        cases = [("realtime_cyclonedds", "realtime", "cyclonedds"),
                 ("realtime_fastdds", "realtime", "fastdds"),
                 ("lockstep_cyclonedds", "lockstep", "cyclonedds")]
        order = ["other", "fifo", "fifo", "other"][:2 * self.d.scheduling_repeats]
        for name, mode, vendor in cases:
            results = {"other": [], "fifo": []}
            duration = self.d.lockstep_s if mode == "lockstep" else self.d.scheduling_realtime_s
            for i, variant in enumerate(order):
                self.progress.step(f"scheduling: {name} {variant}")
                try:
                    run = self.tandem_run(f"sched-{name}-{variant}-{i}", duration, mode, vendor,
                                          env={SCHED_ENV: variant}, sample_processes=True)
                except BenchError as error:
                    results[variant].append(self.fail(f"scheduling {name} {variant}", error))
                    continue
                figures = (lockstep_figures(run, None) if mode == "lockstep"
                           else realtime_figures(run, with_percentiles=False))
                figures["policies"] = sorted(run["policies"])
                results[variant].append(figures)
            entry = {}
            for variant, runs in results.items():
                key = ((lambda r: -r["steps_per_s"]) if mode == "lockstep"
                       else (lambda r: r["deadline_miss_percent"]))
                chosen, good = median_run(runs, key)
                entry[variant] = chosen
                if not good:
                    continue
                if mode == "lockstep":
                    chosen["steps_per_s_each_run"] = [r["steps_per_s"] for r in good]
                else:
                    chosen["deadline_miss_percent_each_run"] = [r["deadline_miss_percent"] for r in good]
                    chosen["p99_us_each_run"] = [r["latency_us"]["p99"] for r in good]
                    chosen["max_us_each_run"] = [r["latency_us"]["max"] for r in good]
            out["runs"][name] = entry
        return out

    def recording(self):
        """Lockstep and realtime on Cyclone DDS without the recorder, with it (MCAP), and with a
        Foxglove bridge and a client subscribed to every channel, interleaved (A B C C B A):
        what recording and watching cost the control loop (they stay off the control path), how
        much of the flight the file holds and how much the client received."""
        out = {"switch": "--record DIR/recording.mcap; bridge: tandem monitor foxglove + a client on every channel",
               "runs": {}}
        cases = [("lockstep_cyclonedds", "lockstep"), ("realtime_cyclonedds", "realtime")]
        order = ["off", "mcap", "bridge", "bridge", "mcap", "off"][:3 * self.d.scheduling_repeats]
        for name, mode in cases:
            results = {"off": [], "mcap": [], "bridge": []}
            duration = self.d.lockstep_s if mode == "lockstep" else self.d.scheduling_realtime_s
            for i, variant in enumerate(order):
                self.progress.step(f"recording: {name} {variant}")
                try:
                    run = self.tandem_run(f"rec-{name}-{variant}-{i}", duration, mode, "cyclonedds",
                                          record=variant == "mcap", watch=variant == "bridge")
                except BenchError as error:
                    results[variant].append(self.fail(f"recording {name} {variant}", error))
                    continue
                figures = (lockstep_figures(run, None) if mode == "lockstep"
                           else realtime_figures(run, with_percentiles=False))
                for key in ("recording", "bridge_client"):
                    if key in run:
                        figures[key] = run[key]
                results[variant].append(figures)
            entry = {}
            for variant, runs in results.items():
                key = ((lambda r: -r["steps_per_s"]) if mode == "lockstep"
                       else (lambda r: r["latency_us"]["p99"]))
                chosen, good = median_run(runs, key)
                entry[variant] = chosen
                if good and mode == "lockstep":
                    chosen["steps_per_s_each_run"] = [r["steps_per_s"] for r in good]
                elif good:
                    chosen["p99_us_each_run"] = [r["latency_us"]["p99"] for r in good]
            out["runs"][name] = entry
        return out

    # ------------------------------------------------------------------ all

    def steps(self):
        """The number of progress steps, for the progress line."""
        count = 0
        if "baseline" in self.sections:
            count += 4 * 2 * self.d.pingpong_repeats + 2
        count += 3 * ("lockstep" in self.sections) + 2 * ("realtime" in self.sections)
        count += 9 * ("scaling" in self.sections) + ("allocation" in self.sections)
        count += ("world" in self.sections) + self.d.sim_runs * len(ENGINES) * ("sim" in self.sections)
        count += (1 if self.quick else 3) * 2 * self.d.optimisation_repeats * ("optimisation" in self.sections)
        count += 3 * 2 * self.d.scheduling_repeats * ("scheduling" in self.sections)
        count += 2 * 3 * self.d.scheduling_repeats * ("recording" in self.sections)
        return count

    def run(self):
        r = self.result
        r["machine"] = self.machine()
        r["durations"] = vars(self.d)
        baseline = {}
        if "baseline" in self.sections:
            baseline = r["baseline"] = self.baseline()
        if "lockstep" in self.sections:
            r["lockstep"] = self.lockstep(baseline)
        if "realtime" in self.sections:
            r["realtime"] = self.realtime()
        if "scaling" in self.sections:
            r["scaling"] = self.scaling(r.get("lockstep", {}), r.get("realtime", {}))
        for name in ("allocation", "world", "sim"):
            if name in self.sections:
                try:
                    r[name] = getattr(self, name)()
                except (BenchError, subprocess.TimeoutExpired, ValueError) as error:
                    r[name] = self.fail(name, error)
        if "optimisation" in self.sections:
            r["optimisation"] = self.optimisation(baseline)
        if "scheduling" in self.sections:
            r["scheduling"] = self.scheduling()
        if "recording" in self.sections:
            r["recording"] = self.recording()
        r["machine"]["load_average_at_end"] = list(os.getloadavg())
        r["failures"] = self.failures
        return r


class BenchError(Exception):
    pass


def sim_speeds(tandem_sim, scenario, runs, engines, step=lambda what: None):
    """tandem-sim on `scenario` `runs` times in each world of `engines` (plant.engine), the
    engines' runs interleaved so that the machine's load drifts over all alike: per engine the
    world it flew and the median, min and max of the simulator's own speed (x real time)."""
    flown = {engine: {"speeds": [], "walls": [], "world": None} for engine in engines}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs):
            for engine in engines:
                step(f"tandem-sim {engine} {i + 1}/{runs}")
                res = subprocess.run([tandem_sim, "--scenario", scenario, "--out", tmp, "--quiet",
                                      "--set", f"plant.engine={engine}"], capture_output=True, text=True, timeout=300)
                if res.returncode != 0:
                    raise BenchError(f"tandem-sim --set plant.engine={engine} exited {res.returncode}: "
                                     f"{res.stderr.strip()}")
                with open(os.path.join(tmp, "summary.json")) as f:
                    summary = json.load(f)
                flown[engine]["speeds"].append(summary["sim_speed_x_realtime"])
                flown[engine]["walls"].append(summary["sim_wall_s"])
                flown[engine]["world"] = summary["world"]
    result = {}
    for engine, r in flown.items():
        speeds = r["speeds"]
        result[engine] = {"world": r["world"], "runs": len(speeds),
                          "sim_speed_x_realtime": {"median": round(statistics.median(speeds), 1),
                                                   "min": round(min(speeds), 1), "max": round(max(speeds), 1)},
                          "sim_wall_s_median": round(statistics.median(r["walls"]), 4)}
    return {"scenario": os.path.splitext(os.path.basename(scenario))[0], "engines": result}


class FoxgloveWatcher:
    """`tandem monitor foxglove` on the bench's domain (loopback, a free port) and a client
    (tools/bench/foxglove_watch.cjs, @foxglove/ws-protocol from build/js) that subscribes to
    every channel; stop() returns what the client received."""

    def __init__(self, tandem, domain, source, env):
        modules = os.path.join(os.path.dirname(os.path.dirname(tandem)), "js", "node_modules")
        node = shutil.which("node")
        if not node or not os.path.isdir(os.path.join(modules, "@foxglove", "ws-protocol")):
            raise BenchError(f"the bridge variant needs node and {modules}/@foxglove/ws-protocol "
                             f"(tools/test.sh installs tests/js/package.json into build/js)")
        self.bridge = subprocess.Popen([tandem, "monitor", "--dds", "cyclonedds", "--domain", str(domain),
                                        "foxglove", "--port", "0"], stdout=subprocess.PIPE,
                                       stderr=subprocess.DEVNULL, text=True, env=env)
        line = self.bridge.stdout.readline()
        if "listening on ws://" not in line:
            self.bridge.kill()
            raise BenchError(f"tandem monitor foxglove did not start: {line.strip() or 'no output'}")
        url = line.split("listening on ")[1].split()[0]
        self.client = subprocess.Popen([node, os.path.join(source, "tools", "bench", "foxglove_watch.cjs"), url],
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                       env={**env, "NODE_PATH": modules})

    def stop(self):
        self.client.terminate()
        out, err = self.client.communicate(timeout=30)
        self.bridge.terminate()
        self.bridge.communicate(timeout=30)
        try:
            seen = json.loads(out.strip().splitlines()[-1])
        except (ValueError, IndexError):
            raise BenchError(f"the Foxglove client printed nothing: {err.strip()[-200:]}") from None
        if seen.get("error"):
            raise BenchError(f"the Foxglove client: {seen['error']}")
        return {"channels": seen["channels"], "messages": seen["messages"], "bytes": seen["bytes"],
                "state_messages": seen["by_topic"].get("tandem/state", 0),
                "scene_messages": seen["by_topic"].get("/scene", 0)}


def median_run(runs, key):
    """(the run with the median `key` among those without an error, with `runs`: how many
    they were; those runs sorted by key). Without any: (the first error, or "not run"; [])."""
    good = sorted((r for r in runs if "error" not in r), key=key)
    if not good:
        return (runs[0] if runs else {"error": "not run"}), []
    chosen = dict(good[len(good) // 2])
    chosen["runs"] = len(good)
    return chosen, good


class ProcessSampler:
    """CPU %, CPU time and context switches per control step, and peak RSS of a run's
    services, from /proc, over the plant's running phase (from the first sim clock tick to the
    last sample before the end). CPU time and context switches per step hardly depend on the
    machine's load, unlike wall-clock rates: they compare hot paths on a busy machine."""

    def __init__(self, out_dir, rate_hz, runner_pid):
        self.out = out_dir
        self.rate_hz = rate_hz
        # The services are the runner's children. processes.json names them, but the runner
        # writes it only once every service's DDS library has been seen (half a second after
        # the last one): a short lockstep run may be nearly over by then.
        self.runner_pid = runner_pid
        self.first = {}   # pid -> (t, ticks, voluntary, involuntary)
        self.last = {}
        self.rss_kb = {}
        self.sim = [None, None]   # sim time at the first and the last sample
        self.tick = os.sysconf("SC_CLK_TCK")

    def sample(self):
        try:
            with open(os.path.join(self.out, ".sim_clock")) as f:
                sim_t = float(f.read().strip())
        except (OSError, ValueError):
            return   # not running yet: start-up and discovery are not the loop's cost
        now = time.monotonic()
        sampled = False
        for pid in children_of(self.runner_pid):
            try:
                with open(f"/proc/{pid}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                ticks = int(fields[11]) + int(fields[12])   # utime + stime
                status = {}
                with open(f"/proc/{pid}/status") as f:
                    for line in f:
                        key, _, value = line.partition(":")
                        status[key] = value.split()
                rss = int(status["VmRSS"][0])
                switches = thread_switches(pid)
            except (OSError, KeyError, ValueError, IndexError):
                continue
            sampled = True
            self.first.setdefault(pid, (now, ticks, *switches))
            self.last[pid] = (now, ticks, *switches)
            self.rss_kb[pid] = max(self.rss_kb.get(pid, 0), rss)
        if sampled:
            if self.sim[0] is None:
                self.sim[0] = sim_t
            self.sim[1] = sim_t

    def report(self):
        steps = (self.sim[1] - self.sim[0]) * self.rate_hz if self.sim[0] is not None else 0
        try:
            with open(os.path.join(self.out, "processes.json")) as f:
                names = {p["pid"]: p["name"] for p in json.load(f)}
        except (OSError, ValueError):
            names = {}
        out = {}
        for pid in self.first:
            name = names.get(pid)
            if name is None:
                continue   # a helper of the runner, not a service
            (t0, c0, v0, i0), (t1, c1, v1, i1) = self.first[pid], self.last[pid]
            entry = {"cpu_percent": round(100.0 * (c1 - c0) / self.tick / (t1 - t0), 1) if t1 > t0 else None,
                     "rss_mb": round(self.rss_kb[pid] / 1024.0, 1)}
            # The plant writes its sim clock every 20 steps: a shorter window measured nothing.
            # (A --quick run of a slow system, N = 8 say, may see only a few hundred steps.)
            if steps >= 20:
                entry["cpu_us_per_step"] = round(1e6 * (c1 - c0) / self.tick / steps, 1)
                entry["context_switches_per_step"] = round((v1 - v0 + i1 - i0) / steps, 2)
            out[name] = entry
        return out


def children_of(parent_pid):
    """The pids of the running processes whose parent is parent_pid."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                if int(f.read().rsplit(")", 1)[1].split()[1]) == parent_pid:
                    pids.append(int(entry))
        except (OSError, ValueError, IndexError):
            continue   # a process that ended meanwhile
    return pids


def foreign_state(logs_dir):
    """The position controller's 'resuming from the published state' line, if it logged one."""
    try:
        with open(os.path.join(logs_dir, "position-ctrl.log"), errors="replace") as f:
            for line in f:
                if "resuming from the published state" in line:
                    return line.split("] ")[-1].strip()
    except OSError:
        pass
    return None


def thread_switches(pid):
    """(voluntary, involuntary) context switches of every thread of a process: the status of
    the process itself counts only its main thread, not the middleware's threads."""
    voluntary = involuntary = 0
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{task}/status") as f:
                for line in f:
                    if line.startswith("voluntary_ctxt_switches:"):
                        voluntary += int(line.split()[1])
                    elif line.startswith("nonvoluntary_ctxt_switches:"):
                        involuntary += int(line.split()[1])
        except OSError:
            continue   # a thread that ended meanwhile
    return voluntary, involuntary


def process_totals(processes):
    """Sums over the processes of a run (None where a figure is missing)."""
    out = {}
    for key in ("cpu_percent", "cpu_us_per_step", "context_switches_per_step"):
        values = [p.get(key) for p in processes.values()]
        out[key] = round(sum(values), 2) if values and all(v is not None for v in values) else None
    return out


def parse_ddsperf_line(line):
    """'... size 201 mean 16.4us min 10.7us 50% 11.8us 90% 13.2us 99% 28.1us max 13260.0us cnt N'"""
    words = line.split()
    if "mean" not in words or "50%" not in words:
        return None
    out = {}
    for key, name in (("mean", "mean"), ("min", "min"), ("50%", "p50"), ("90%", "p90"),
                      ("99%", "p99"), ("max", "max")):
        try:
            out[name] = float(words[words.index(key) + 1].rstrip("us"))
        except (ValueError, IndexError):
            return None
    return out


def raw_one_way(baseline, config):
    """The raw reliable one-way latency (half the p50 round trip) a lockstep hop is bounded by;
    for the mixed system the mean of both vendors'."""
    ping = baseline.get("pingpong", {})
    values = {v: ping.get(f"raw_{v}_reliable", {}).get("one_way_us_p50") for v in VENDORS}
    if config == "mixed":
        known = [v for v in values.values() if v]
        return statistics.mean(known) if len(known) == 2 else None
    return values.get(config)


def lockstep_figures(run, one_way_us):
    timing = run["timing"]
    steps_per_s = timing["steps_per_s"]
    chain_us = 1e6 / steps_per_s if steps_per_s > 0 else None
    hops = {}
    chain_hops = timing.get("chain_hops")
    for name, seg in sorted(timing.get("hops_us", {}).items(), key=lambda item: item[1]["index"]):
        count = seg["hops"]
        hops[name] = {"hops": count, "p50_us": seg.get("p50"), "p99_us": seg.get("p99"),
                      "mean_us": round(seg["mean"], 1) if seg.get("mean") else None,
                      "per_hop_p50_us": round(seg["p50"] / count, 1) if seg.get("p50") else None}
        if one_way_us and seg.get("p50"):
            hops[name]["per_hop_over_raw"] = round(seg["p50"] / count / one_way_us, 2)
    out = {"steps": run["steps"], "steps_per_s": round(steps_per_s, 1),
           "chain_time_us": round(chain_us, 1) if chain_us else None,
           "hops": chain_hops, "raw_one_way_us": round(one_way_us, 2) if one_way_us else None,
           "vendors": run["vendors"], "dds_libraries": run["dds_libraries"], "flight": run["flight"],
           "segments": hops}
    p50s = [h["p50_us"] for h in hops.values()]
    if all(p50s):
        # The step as the sum of its segments' medians: what a step costs without the
        # scheduling outliers that the mean (1 / steps_per_s) includes.
        out["chain_time_p50_sum_us"] = round(sum(p50s), 1)
    if chain_us and one_way_us and chain_hops:
        out["raw_bound_us"] = round(chain_hops * one_way_us, 1)
        out["chain_over_raw_bound"] = round(chain_us / (chain_hops * one_way_us), 2)
        if all(p50s):
            out["chain_p50_over_raw_bound"] = round(sum(p50s) / (chain_hops * one_way_us), 2)
    if "processes" in run:
        out["processes"] = run["processes"]
        out["process_totals"] = process_totals(run["processes"])
    return out


def lockstep_cpu(processes):
    """CPU time per lockstep step: all processes, the agents (mean of one), the allocator."""
    def per_step(names):
        values = [processes[n].get("cpu_us_per_step") for n in names]
        return values if values and all(v is not None for v in values) else None
    agents = per_step([n for n in processes if n.startswith("agent-")])
    total = per_step(list(processes))
    allocator = per_step(["allocator"]) if "allocator" in processes else None
    return {"all_us_per_step": round(sum(total), 1) if total else None,
            "agent_mean_us_per_step": round(statistics.mean(agents), 1) if agents else None,
            "allocator_us_per_step": allocator[0] if allocator else None}


def realtime_figures(run, with_percentiles=True):
    timing = run["timing"]
    lat = dict(timing["state_to_rotor_cmd_latency_us"])
    percentiles = lat.pop("percentiles", None)
    steps = max(1, timing["steps"])
    out = {"rate_hz": timing.get("rate_hz"), "steps": timing["steps"],
           "latency_us": {k: round(v, 1) if isinstance(v, float) else v for k, v in lat.items()},
           "deadline_misses": timing["deadline_misses"],
           "deadline_miss_percent": round(100.0 * timing["deadline_misses"] / steps, 3),
           "late_commands": timing.get("late_commands"),
           "missing_commands": timing.get("missing_commands"),
           "dds_libraries": run["dds_libraries"], "flight": run["flight"]}
    if with_percentiles and percentiles:
        out["latency_percentiles_us"] = [round(v, 1) for v in percentiles]
    if "processes" in run:
        out["processes"] = run["processes"]
        out["process_totals"] = process_totals(run["processes"])
        out["cpu_percent_total"] = out["process_totals"]["cpu_percent"]
    return out


def _git(*args):
    try:
        return subprocess.run(["git", "-C", REPO_DIR, *args], capture_output=True, text=True,
                              timeout=10).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return ""


def _os_release():
    try:
        with open("/etc/os-release") as f:
            for line in f:
                if line.startswith("PRETTY_NAME="):
                    return line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    return platform.platform()


def _packages():
    try:
        res = subprocess.run(["dpkg-query", "-W", "-f", "${Package} ${Version}\\n",
                              "libfastrtps*", "libfastcdr*", "libddsc*", "cyclonedds-tools"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return {}
    out = {}
    for line in res.stdout.splitlines():
        name, _, version = line.partition(" ")
        if version:
            out[name] = version
    return out
