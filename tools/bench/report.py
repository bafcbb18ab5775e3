"""bench.json -> the markdown tables of bench.md (also printed by tandem bench) and the plots."""

import os


def _f(value, digits=1, unit=""):
    if value is None:
        return "—"
    if isinstance(value, (int, float)):
        return f"{value:.{digits}f}{unit}"
    return str(value)


def _err(entry):
    return isinstance(entry, dict) and "error" in entry


def markdown(r):
    m = r["machine"]
    lines = [f"# tandem bench{' --quick' if r.get('quick') else ''}", "",
             f"Commit {m['commit']}{' (modified)' if m['commit_dirty'] else ''}; {m['cpu']}, "
             f"{m['cores']} cores, kernel {m['kernel']}, {m['os']}.",
             "Vendors: " + ", ".join(f"{k} {v}" for k, v in sorted(m["vendor_packages"].items())) + ".",
             f"Load average at start {m['load_average_at_start'][0]:.2f}, at end "
             f"{m.get('load_average_at_end', [0])[0]:.2f} (a shared machine: figures vary between runs).",
             "QoS: lockstep " + m["qos"]["lockstep"] + "; realtime " + m["qos"]["realtime"] + ".",
             "Publication: Fast DDS " + m["qos"]["fastdds"] + "; Cyclone DDS " + m["qos"]["cyclonedds"] + ".",
             ""]
    b = r.get("baseline")
    if b:
        lines += ["## Ping-pong of a PlantState (201 B): raw vendor API against Tandem's bus", "",
                  "| Path | QoS | RTT p50 µs | p90 | p99 | max | one-way p50 µs |",
                  "|---|---|---|---|---|---|---|"]
        for key, e in b["pingpong"].items():
            if _err(e):
                lines.append(f"| {key} | | error: {e['error'][:80]} | | | | |")
                continue
            t = e["rtt_us"]
            lines.append(f"| {e['what']} | {e['qos']} | {_f(t['p50'])} | {_f(t['p90'])} | {_f(t['p99'])} | "
                         f"{_f(t['max'])} | {_f(e['one_way_us_p50'])} |")
        d = b.get("ddsperf", {})
        if d and not _err(d):
            t = d["rtt_us"]
            lines.append(f"| ddsperf ping/pong (Cyclone, its KS type, listener) | reliable | {_f(t['p50'])} | "
                         f"{_f(t['p90'])} | {_f(t['p99'])} | {_f(t['max'])} | {_f(d['one_way_us']['p50'])} |")
        elif _err(d):
            lines.append(f"| ddsperf | | error: {d['error'][:80]} | | | | |")
        lines += ["", "Bus overhead (bus RTT p50 / raw RTT p50): " +
                  ", ".join(f"{k} **{v:.2f}×**" for k, v in b["bus_overhead_ratio"].items()), ""]
    ls = r.get("lockstep")
    if ls:
        lines += ["## Lockstep closed loop (8 processes)", "",
                  "| Vendors | steps/s | chain µs/step (mean) | Σ segment p50 µs | 7 × raw one-way µs | "
                  "chain / raw bound (mean; p50) | CPU µs/step (all) |",
                  "|---|---|---|---|---|---|---|"]
        for name, e in ls.items():
            if _err(e):
                lines.append(f"| {name} | error: {e['error'][:100]} | | | | | |")
                continue
            lines.append(f"| {name} | **{_f(e['steps_per_s'], 0)}** | {_f(e['chain_time_us'])} | "
                         f"{_f(e.get('chain_time_p50_sum_us'))} | {_f(e.get('raw_bound_us'))} | "
                         f"{_f(e.get('chain_over_raw_bound'), 2)}; {_f(e.get('chain_p50_over_raw_bound'), 2)} | "
                         f"{_f((e.get('process_totals') or {}).get('cpu_us_per_step'))} |")
        good = [(n, e) for n, e in ls.items() if not _err(e)]
        if good:
            lines += ["", "Per hop (p50 of the step-indexed stamps, segment / hops; × = over raw one-way):", "",
                      "| Segment (hops) | " + " | ".join(n for n, _ in good) + " |",
                      "|---|" + "---|" * len(good)]
            for seg, e0 in good[0][1]["segments"].items():
                cells = []
                for _, e in good:
                    s = e["segments"][seg]
                    ratio = f" ({s['per_hop_over_raw']:.1f}×)" if s.get("per_hop_over_raw") else ""
                    cells.append(f"{_f(s['p50_us'], 0)} µs{ratio}")
                lines.append(f"| {seg} ({e0['hops']}) | " + " | ".join(cells) + " |")
        lines.append("")
    rt = r.get("realtime")
    if rt:
        lines += ["## Realtime 1 kHz: state → all rotor commands", "",
                  "| Vendor | steps | p50 µs | p99 µs | max µs | deadline misses | CPU % (all) |",
                  "|---|---|---|---|---|---|---|"]
        for vendor, e in rt.items():
            if _err(e):
                lines.append(f"| {vendor} | error: {e['error'][:100]} | | | | | |")
                continue
            t = e["latency_us"]
            lines.append(f"| {vendor} | {e['steps']} | {_f(t['p50'])} | **{_f(t['p99'])}** | {_f(t['max'])} | "
                         f"{e['deadline_misses']} ({e['deadline_miss_percent']:.2f} %) | {_f(e.get('cpu_percent_total'))} |")
        good = [(v, e) for v, e in rt.items() if not _err(e) and e.get("processes")]
        if good:
            names = list(good[0][1]["processes"])
            lines += ["", "CPU % / RSS MB per process:", "",
                      "| Process | " + " | ".join(v for v, _ in good) + " |", "|---|" + "---|" * len(good)]
            for name in names:
                cells = []
                for _, e in good:
                    p = e["processes"].get(name, {})
                    cells.append(f"{_f(p.get('cpu_percent'))} % / {_f(p.get('rss_mb'))} MB")
                lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    sc = r.get("scaling")
    if sc:
        lines += [f"## Scaling in N ({sc['vendor']}, one agent process per quadrotor)", "",
                  "| N | processes | lockstep steps/s | CPU µs/step: all / one agent | 500 Hz p99 µs (misses) | "
                  "1 kHz p99 µs (misses) |",
                  "|---|---|---|---|---|---|"]
        for n, e in sc["n"].items():
            cells = []
            for rate in (500, 1000):
                x = e.get(f"realtime_{rate}hz", {})
                if _err(x):
                    cells.append("error")
                elif not x["latency_us"].get("samples"):
                    cells.append(f"no step complete ({x['deadline_miss_percent']:.2f} %)")
                else:
                    cells.append(f"{_f(x['latency_us']['p99'])} ({x['deadline_miss_percent']:.2f} %)")
            steps = e.get("lockstep_steps_per_s")
            cpu = e.get("lockstep_cpu") or {}
            lines.append(f"| {n} | {e['processes']} | {_f(steps, 0) if steps else 'error'} | "
                         f"{_f(cpu.get('all_us_per_step'), 0)} / {_f(cpu.get('agent_mean_us_per_step'), 0)} | "
                         + " | ".join(cells) + " |")
        lines.append("")
    al = r.get("allocation")
    if al and not _err(al):
        lines += ["## Allocation compute time (control::Allocator::allocate)", "",
                  "| N | " + " | ".join(al["allocate_ns"]) + " |",
                  "|---|" + "---|" * len(al["allocate_ns"]),
                  "| ns per call | " + " | ".join(_f(v, 0) for v in al["allocate_ns"].values()) + " |", ""]
    world = r.get("world")
    if world and not _err(world):
        lines += ["## The plant's step in each world (chain::PlantStage, no DDS)", "",
                  f"µs per step: median of {world['repeats']} run(s) of {world['steps']} steps "
                  "(min–max); hovering at 20 m, and resting on the ground (contact active).", "",
                  "| World | hovering | resting |", "|---|---|---|"]
        for w in world["plant_step_us"].values():
            lines.append(f"| {w['world']} | " + " | ".join(
                f"{_f(w[case]['median'], 2)} ({_f(w[case]['min'], 2)}–{_f(w[case]['max'], 2)})"
                for case in ("hovering", "resting")) + " |")
        lines.append("")
    sim = r.get("sim")
    if sim and not _err(sim):
        lines += ["## In-process tandem-sim (paper mission), each world", "",
                  "| World | runs | median × real time | min | max | wall ms (median) |",
                  "|---|---|---|---|---|---|"]
        for e in sim["engines"].values():
            s = e["sim_speed_x_realtime"]
            lines.append(f"| {e['world']} | {e['runs']} | **{_f(s['median'], 0)}** | {_f(s['min'], 0)} | "
                         f"{_f(s['max'], 0)} | {e['sim_wall_s_median'] * 1000:.0f} |")
        lines.append("")
    op = r.get("optimisation")
    if op:
        lines += ["## Hot path before / after (same run, interleaved)", "",
                  f"Switch: {op['switch']}. CPU time and context switches per step are summed over all "
                  "processes; they depend little on the machine's load, the rates do.", "",
                  "| Run | variant | rate or latency | CPU µs/step (all) | context switches/step (all) |",
                  "|---|---|---|---|---|"]
        for name, e in op["runs"].items():
            for variant in ("before", "after"):
                x = e.get(variant, {})
                if _err(x) or not x:
                    lines.append(f"| {name} | {variant} | error | | |")
                    continue
                if "steps_per_s" in x:
                    rate = f"{_f(x['steps_per_s'], 0)} steps/s (p50 sum {_f(x.get('chain_time_p50_sum_us'), 0)} µs)"
                else:
                    rate = (f"p50 {_f(x['latency_us']['p50'])} / p99 {_f(x['latency_us']['p99'])} µs, "
                            f"{x['deadline_miss_percent']:.2f} % misses")
                t = x.get("process_totals", {})
                lines.append(f"| {name} | {variant} | {rate} | {_f(t.get('cpu_us_per_step'))} | "
                             f"{_f(t.get('context_switches_per_step'), 2)} |")
        lines.append("")
    sc = r.get("scheduling")
    if sc:
        lines += ["## Scheduling: normal / SCHED_FIFO (same run, interleaved)", "",
                  f"Switch: {sc['switch']}; policies as the kernel reported them for every process. "
                  "Realtime: the run with the median deadline misses of each variant, and every run's.", "",
                  "| Run | variant | policies | deadline misses | p50 / p99 / max µs | every run: misses %, p99 µs | lockstep steps/s |",
                  "|---|---|---|---|---|---|---|"]
        for name, e in sc["runs"].items():
            for variant in ("other", "fifo"):
                x = e.get(variant, {})
                if _err(x) or not x:
                    lines.append(f"| {name} | {variant} | error | | | | |")
                    continue
                policies = ", ".join(x.get("policies", []))
                if "steps_per_s" in x:
                    runs = ", ".join(_f(v, 0) for v in x.get("steps_per_s_each_run", []))
                    lines.append(f"| {name} | {variant} | {policies} | | | | {_f(x['steps_per_s'], 0)} ({runs}) |")
                else:
                    lat = x["latency_us"]
                    each = "; ".join(f"{m:.2f} %, {_f(p, 0)}" for m, p in
                                     zip(x.get("deadline_miss_percent_each_run", []), x.get("p99_us_each_run", [])))
                    lines.append(f"| {name} | {variant} | {policies} | {x['deadline_miss_percent']:.2f} % | "
                                 f"{_f(lat['p50'], 0)} / {_f(lat['p99'], 0)} / {_f(lat['max'], 0)} | {each} | |")
        lines.append("")
    rc = r.get("recording")
    if rc:
        lines += ["## Recording and watching: without, with `--record` (MCAP), with a Foxglove client "
                  "(same run, interleaved)", "",
                  "Lockstep: the run with the median rate; realtime: the run with the median p99. "
                  "`state held`: the recording's tandem/state samples over the flight's steps; for `bridge`, "
                  "the tandem/state messages the client (subscribed to every channel) received.", "",
                  "| Run | variant | lockstep steps/s | realtime p50 / p99 / max µs, misses | state held | file / received |",
                  "|---|---|---|---|---|---|"]
        for name, e in rc["runs"].items():
            for variant in ("off", "mcap", "bridge"):
                x = e.get(variant, {})
                if not x:
                    continue
                if _err(x):
                    lines.append(f"| {name} | {variant} | error | | | |")
                    continue
                held = x.get("recording", {})
                held_text = (f"{held['state_samples']} / {x['steps']} ({100 * held['state_fraction']:.1f} %)"
                             if held.get("state_fraction") is not None else "")
                size = f"{held['bytes'] / 1e6:.1f} MB" if held.get("bytes") else ""
                client = x.get("bridge_client")
                if client:
                    held_text = f"{client['state_messages']} / {x['steps']}"
                    size = f"{client['messages']} messages, {client['bytes'] / 1e6:.1f} MB, {client['channels']} channels"
                if "steps_per_s" in x:
                    runs = ", ".join(_f(v, 0) for v in x.get("steps_per_s_each_run", []))
                    lines.append(f"| {name} | {variant} | {_f(x['steps_per_s'], 0)} ({runs}) | | {held_text} | {size} |")
                else:
                    lat = x["latency_us"]
                    lines.append(f"| {name} | {variant} | | {_f(lat['p50'], 0)} / {_f(lat['p99'], 0)} / {_f(lat['max'], 0)}, "
                                 f"{x['deadline_miss_percent']:.2f} % | {held_text} | {size} |")
        lines.append("")
    if r.get("failures"):
        lines += ["## Failed measurements", ""] + [f"- {f}" for f in r["failures"]] + [""]
    return "\n".join(lines)


def plots(r, directory):
    """latency-cdf.png and steps-vs-n.png; returns the files written ([] without matplotlib)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    os.makedirs(directory, exist_ok=True)
    written = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    q = [i / 100 for i in range(101)]
    for vendor, e in (r.get("realtime") or {}).items():
        if not _err(e) and e.get("latency_percentiles_us"):
            ax1.plot([v / 1000 for v in e["latency_percentiles_us"]], q, label=vendor)
    ax1.set_xscale("log")
    ax1.set_xlabel("state → all rotor commands [ms]")
    ax1.set_ylabel("fraction of steps")
    ax1.set_title("Realtime 1 kHz latency CDF")
    ax1.axvline(1.0, color="grey", lw=0.8, ls="--")
    ax1.legend()
    ax1.grid(alpha=0.3)
    for key, e in ((r.get("baseline") or {}).get("pingpong") or {}).items():
        if not _err(e) and key.endswith("_reliable") and e.get("rtt_quantiles_us"):
            ax2.plot(e["rtt_quantiles_us"], q, label=e["what"], ls="-" if key.startswith("raw") else "--")
    ax2.set_xscale("log")
    ax2.set_xlabel("round trip [µs]")
    ax2.set_title("Ping-pong round trip CDF (reliable)")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    path = os.path.join(directory, "latency-cdf.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    sc = r.get("scaling")
    if sc:
        ns, steps, p500, p1k = [], [], [], []
        for n, e in sc["n"].items():
            ns.append(int(n))
            steps.append(e.get("lockstep_steps_per_s") or float("nan"))
            for rate, arr in ((500, p500), (1000, p1k)):
                x = e.get(f"realtime_{rate}hz", {})
                ok = not _err(x) and x["latency_us"].get("samples")
                arr.append(x["latency_us"]["p99"] / 1000 if ok else float("nan"))
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
        ax1.plot(ns, steps, "o-")
        ax1.set_xlabel("quadrotors N")
        ax1.set_ylabel("lockstep steps/s")
        ax1.set_xticks(ns)
        ax1.grid(alpha=0.3)
        ax1.set_title(f"Lockstep rate against N ({sc['vendor']})")
        ax2.plot(ns, p500, "o-", label="500 Hz")
        ax2.plot(ns, p1k, "s-", label="1 kHz")
        ax2.set_xlabel("quadrotors N")
        ax2.set_ylabel("realtime p99 [ms]")
        ax2.set_xticks(ns)
        ax2.set_yscale("log")
        ax2.legend()
        ax2.grid(alpha=0.3)
        ax2.set_title("Realtime p99 latency against N")
        fig.tight_layout()
        path = os.path.join(directory, "steps-vs-n.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
