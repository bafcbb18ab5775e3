"""Quantities derived from the logged columns: tracking errors, references, force intervals."""
from __future__ import annotations

import numpy as np

from .data import RunData

POSITION = ("x_m", "y_m", "z_m")
POSITION_REF = ("x_ref_m", "y_ref_m", "z_ref_m")
VELOCITY = ("vx_mps", "vy_mps", "vz_mps")
VELOCITY_REF = ("vx_ref_mps", "vy_ref_mps", "vz_ref_mps")
ATTITUDE = ("phi_rad", "theta_rad", "psi_rad")
ATTITUDE_DES = ("phi_des_rad", "theta_des_rad", "psi_des_rad")
HUMAN_FORCE = ("fh_x_n", "fh_y_n", "fh_z_n")

# Below this norm (N) the human force counts as zero when shading "force applied" intervals.
DEFAULT_FORCE_THRESHOLD_N = 1e-3


def stack(run: RunData, names) -> np.ndarray:
    """Columns as an (n, len(names)) array."""
    return np.column_stack([run.col(n) for n in names])


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def velocity_reference(run: RunData) -> tuple[np.ndarray, str]:
    """Desired velocity (n, 3) and where it came from.

    The logged vx_ref_mps/vy_ref_mps/vz_ref_mps when all three are present, otherwise the
    time derivative (central differences) of the position reference."""
    if all(run.has(n) for n in VELOCITY_REF):
        return stack(run, VELOCITY_REF), "logged"
    p_ref = stack(run, POSITION_REF)
    with np.errstate(divide="ignore", invalid="ignore"):
        v_ref = np.gradient(p_ref, run.t, axis=0)
    v_ref[~np.isfinite(v_ref)] = np.nan
    return v_ref, "d/dt of the position reference"


def position_error(run: RunData) -> np.ndarray:
    """|p_ref - p| (m) at every sample."""
    return np.linalg.norm(stack(run, POSITION_REF) - stack(run, POSITION), axis=1)


def velocity_error(run: RunData) -> np.ndarray:
    """|v_ref - v| (m/s) at every sample."""
    v_ref, _ = velocity_reference(run)
    return np.linalg.norm(v_ref - stack(run, VELOCITY), axis=1)


def orientation_error(run: RunData) -> np.ndarray:
    """|eta_des - eta| (rad) at every sample, each angle difference wrapped into [-pi, pi)."""
    return np.linalg.norm(wrap_angle(stack(run, ATTITUDE_DES) - stack(run, ATTITUDE)), axis=1)


def normalise(e: np.ndarray) -> tuple[np.ndarray, float]:
    """e / max(e) over the run (NaN samples ignored) and that maximum.

    The result lies in [0, 1] with 1 at the worst instant of the run. A run with no error
    (maximum 0) gives zeros and a maximum of 0."""
    e = np.asarray(e, dtype=float)
    finite = e[np.isfinite(e)]
    peak = float(finite.max()) if finite.size else 0.0
    if peak <= 0.0:
        return np.where(np.isfinite(e), 0.0, np.nan), 0.0
    return e / peak, peak


def human_force_intervals(t: np.ndarray, force: np.ndarray,
                          threshold_n: float = DEFAULT_FORCE_THRESHOLD_N) -> list[tuple[float, float]]:
    """Time intervals [t0, t1] during which |f_h| > threshold_n.

    force is (n, 3). Each interval runs from its first active sample to the sample after its
    last active one (so a single-sample push still has a width)."""
    t = np.asarray(t, dtype=float)
    magnitude = np.linalg.norm(np.asarray(force, dtype=float), axis=1)
    active = np.nan_to_num(magnitude, nan=0.0) > threshold_n
    if not active.any():
        return []
    edges = np.diff(active.astype(np.int8))
    starts = list(np.flatnonzero(edges == 1) + 1)
    ends = list(np.flatnonzero(edges == -1))
    if active[0]:
        starts.insert(0, 0)
    if active[-1]:
        ends.append(len(active) - 1)
    last = len(t) - 1
    return [(float(t[s]), float(t[min(e + 1, last)])) for s, e in zip(starts, ends)]
