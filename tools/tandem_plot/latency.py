"""Latency per hop of the chain, from a recording: for every control step, the source stamp
(header.stamp_ns, CLOCK_REALTIME at publication) of a stage's output minus that of its input
at the same step. The processes share one clock (one machine), so the difference is the time
the sample took to arrive plus the stage's computation."""
from __future__ import annotations

import numpy as np

# (label, upstream topic, downstream topic); keyed topics are matched per UAV (uav_id)
HOPS = [
    ("state \u2192 human_wrench (force-bridge)", "tandem/state", "tandem/human_wrench"),
    ("human_wrench \u2192 reference (admittance)", "tandem/human_wrench", "tandem/reference"),
    ("reference \u2192 setpoint (position-ctrl)", "tandem/reference", "tandem/setpoint"),
    ("setpoint \u2192 wrench_cmd (attitude-ctrl)", "tandem/setpoint", "tandem/wrench_cmd"),
    ("wrench_cmd \u2192 allocation (allocator)", "tandem/wrench_cmd", "tandem/allocation"),
    ("allocation \u2192 rotor_cmd (agents)", "tandem/allocation", "tandem/rotor_cmd"),
]
CONTROL_TOPICS = ["tandem/state", "tandem/ft_raw", "tandem/human_wrench", "tandem/reference",
                  "tandem/setpoint", "tandem/wrench_cmd", "tandem/allocation", "tandem/rotor_cmd"]


def _stamps(rec, topic):
    """{step: [stamp_ns]} or, for a keyed topic, {(step, uav): stamp_ns} (first received)."""
    names, rows = rec.table(topic)
    if not names:
        return {}, False
    step, stamp = names.index("header.step"), names.index("header.stamp_ns")
    key = names.index("uav_id") if "uav_id" in names else None
    out = {}
    for r in rows:
        out.setdefault(r[step] if key is None else (r[step], r[key]), r[stamp])
    return out, key is not None


def hop_latencies_us(rec) -> list[tuple[str, np.ndarray]]:
    """[(label, latencies in µs)] for every hop, then the whole chain (state to the last
    rotor command of the step) and publication to the recorder's receipt."""
    cache = {t: _stamps(rec, t) for t in CONTROL_TOPICS}
    result = []
    for label, up, down in HOPS:
        (a, a_keyed), (b, b_keyed) = cache[up], cache[down]
        if a_keyed and b_keyed:
            values = [b[k] - a[k] for k in b if k in a]
        elif b_keyed:
            values = [b[k] - a[k[0]] for k in b if k[0] in a]
        else:
            values = [b[k] - a[k] for k in b if k in a]
        result.append((label, np.asarray(values, dtype=float) / 1e3))
    states, _ = cache["tandem/state"]
    rotors, _ = cache["tandem/rotor_cmd"]
    last = {}
    for (step, _uav), stamp in rotors.items():
        last[step] = max(stamp, last.get(step, stamp))
    result.append(("state \u2192 last rotor_cmd (whole chain)",
                   np.asarray([last[k] - states[k] for k in last if k in states], float) / 1e3))
    transport = []
    for topic in CONTROL_TOPICS:
        names, rows = rec.table(topic)
        if names:
            stamp = names.index("header.stamp_ns")
            transport.extend(r[0] - r[stamp] for r in rows)   # receive_ns - stamp
    result.append(("publication \u2192 recorder (every control sample)",
                   np.asarray(transport, dtype=float) / 1e3))
    return result
