"""Safety checks over the whole swarm, vectorised: which drones need a closer look this tick, and
which must stop to keep their separation. Pure functions of arrays; the pipeline decides what to do.

Behaviour the pipeline attaches (docs/ARCHITECTURE.md, safety rules): tumble -> motors off;
outside the geofence -> land in place, far outside -> motors off; link lost or battery critical ->
land in place (the setpoint stream goes on); pose stale -> hold, lost -> land blind; separation ->
the later-scheduled drone holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmplay_rt.arena import Arena


@dataclass(frozen=True)
class SafetyLimits:
    min_battery_v: float = 3.7  # below this a drone is not chosen for a flight
    critical_battery_v: float = 3.35  # below this a flying drone lands where it is
    max_tilt_fault_deg: float = 60.0  # more tilt than this is a tumble
    geofence_hard_margin_m: float = 0.3  # this far outside the geofence the motors stop
    lookahead_s: float = 0.3  # the separation guard looks this far ahead along the references


def raised_conditions(
    arena: Arena,
    limits: SafetyLimits,
    *,
    pos_m: np.ndarray,
    tilt_rad: np.ndarray,
    link_ok: np.ndarray,
    battery_v: np.ndarray,
) -> np.ndarray:
    """(n,) bool: tumble, outside the geofence, link lost or battery critical (NaN battery = unknown,
    not critical)."""
    raised: np.ndarray = (
        (tilt_rad > np.radians(limits.max_tilt_fault_deg))
        | ~arena.inside_geofence(pos_m)
        | ~link_ok
        | (battery_v < limits.critical_battery_v)
    )
    return raised


def separation_yield(
    ref_pos_m: np.ndarray,
    ref_vel_m_s: np.ndarray,
    priority: np.ndarray,
    *,
    h_sep_m: float,
    v_sep_m: float,
    lookahead_s: float,
) -> np.ndarray:
    """For k airborne drones (rows): True where a drone's reference, looked `lookahead_s` ahead,
    comes inside both separations of another's and that other has precedence (lower priority value,
    ties by row)."""
    k = len(ref_pos_m)
    if k < 2:
        return np.zeros(k, dtype=bool)
    ahead = ref_pos_m + lookahead_s * ref_vel_m_s
    d = ahead[:, None, :] - ahead[None, :, :]
    close = (np.hypot(d[..., 0], d[..., 1]) < h_sep_m) & (np.abs(d[..., 2]) < v_sep_m)
    rows = np.arange(k)
    later = (priority[:, None] > priority[None, :]) | (
        (priority[:, None] == priority[None, :]) & (rows[:, None] > rows[None, :])
    )
    conflicts: np.ndarray = (close & later).any(axis=1)
    return conflicts
