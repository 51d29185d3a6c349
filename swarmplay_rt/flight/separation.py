"""Separation of planned flights: the check that runs before any take-off.

Every scheduled flight is kept as positions sampled every `dt_s` from its planned start (a
`PlannedFlight`). A candidate flight is clear when, at every sample time, it keeps either the
horizontal or the vertical separation from every other planned flight and from every drone that is
not flying, and when its level transit does not cross another transit at the same altitude while
both could be in the air. `first_clear_start` tries start delays and transit layers in order and
returns the first clear combination.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class PlannedFlight:
    drone: int
    t0_s: float  # planned start of the first sample (loop time, seconds)
    samples_m: np.ndarray  # (K, 3) positions every dt_s
    layer_z_m: float
    transit_xy: np.ndarray  # (2, 2) start and end of the level transit

    @property
    def t_end_s(self) -> float:
        return self.t0_s + (len(self.samples_m) - 1) * DT_S


DT_S = 0.05


def _segment_distance(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> float:
    """Smallest distance between two 2-D segments."""

    def point_seg(p: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> float:
        d = s1 - s0
        L = float(d @ d)
        t = 0.0 if L == 0.0 else min(max(float((p - s0) @ d) / L, 0.0), 1.0)
        return float(np.hypot(*(p - (s0 + t * d))))

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    d1, d2 = cross(b0, b1, a0), cross(b0, b1, a1)
    d3, d4 = cross(a0, a1, b0), cross(a0, a1, b1)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0
    return min(point_seg(a0, b0, b1), point_seg(a1, b0, b1), point_seg(b0, a0, a1), point_seg(b1, a0, a1))


class _Packed:
    """The other flights as arrays, for checking many candidate starts against them at once."""

    def __init__(self, others: list[PlannedFlight]) -> None:
        self.drones = np.array([o.drone for o in others], dtype=np.int64)
        self.t0 = np.array([o.t0_s for o in others])
        self.t_end = np.array([o.t_end_s for o in others])
        self.last = np.array([len(o.samples_m) - 1 for o in others], dtype=np.int64)
        m = int(self.last.max()) + 1 if others else 1
        self.samples = np.zeros((len(others), m, 3))
        for k, o in enumerate(others):
            self.samples[k, : len(o.samples_m)] = o.samples_m
        self.others = others


def _crossing_blocked(cand: PlannedFlight, packed: _Packed, v_sep_m: float, h_sep_m: float) -> np.ndarray:
    """Per other flight: True where its transit is on the candidate's layer and comes within h_sep_m."""
    out = np.zeros(len(packed.others), dtype=bool)
    for k, o in enumerate(packed.others):
        if abs(o.layer_z_m - cand.layer_z_m) < v_sep_m:
            gap = _segment_distance(cand.transit_xy[0], cand.transit_xy[1], o.transit_xy[0], o.transit_xy[1])
            out[k] = gap < h_sep_m
    return out


def _blocked_by_statics(cand: PlannedFlight, statics_m: np.ndarray, h_sep_m: float, v_sep_m: float) -> bool:
    """The candidate comes inside both separations of a resting drone (at any start time)."""
    if not statics_m.size:
        return False
    d = cand.samples_m[:, None, :] - statics_m[None, :, :]
    h = np.hypot(d[..., 0], d[..., 1])
    close = (h < h_sep_m) & (np.abs(d[..., 2]) < v_sep_m)
    # A drone that came down too close to a resting one can only leave: it may, as long as it
    # never comes closer to it than where it starts (waiting would never clear that start).
    close &= ~(close[0][None, :] & (h >= h[0][None, :] - 1e-9))
    return bool(np.any(close))


def _conflicts_packed(
    cand: PlannedFlight,
    packed: _Packed,
    crossing: np.ndarray,
    statics_m: np.ndarray,
    *,
    h_sep_m: float,
    v_sep_m: float,
) -> bool:
    k = len(cand.samples_m)
    c = cand.samples_m
    if _blocked_by_statics(cand, statics_m, h_sep_m, v_sep_m):
        return True
    if not len(packed.others):
        return False
    mine = packed.drones != cand.drone
    t = cand.t0_s + np.arange(k) * DT_S
    idx = np.rint((t[None, :] - packed.t0[:, None]) / DT_S).astype(np.int64)
    np.clip(idx, 0, packed.last[:, None], out=idx)
    o = packed.samples[np.arange(len(packed.others))[:, None], idx]  # (O, K, 3)
    d = c[None, :, :] - o
    close = (np.hypot(d[..., 0], d[..., 1]) < h_sep_m) & (np.abs(d[..., 2]) < v_sep_m)
    if np.any(close.any(axis=1) & mine):
        return True
    overlap = (cand.t0_s <= packed.t_end) & (packed.t0 <= cand.t_end_s)
    return bool(np.any(overlap & crossing & mine))


def conflicts(
    cand: PlannedFlight,
    others: list[PlannedFlight],
    statics_m: np.ndarray,
    h_sep_m: float,
    v_sep_m: float,
) -> bool:
    """True if the candidate comes inside both separations of another flight or a resting drone,
    or crosses another transit at its altitude while both may be flying."""
    packed = _Packed(others)
    return _conflicts_packed(
        cand,
        packed,
        _crossing_blocked(cand, packed, v_sep_m, h_sep_m),
        statics_m,
        h_sep_m=h_sep_m,
        v_sep_m=v_sep_m,
    )


def first_clear_start(
    candidates: list[PlannedFlight],
    others: list[PlannedFlight],
    statics_m: np.ndarray,
    h_sep_m: float,
    v_sep_m: float,
    *,
    now_s: float,
    delay_step_s: float = 0.25,
    max_delay_s: float = 40.0,
) -> tuple[int, float] | None:
    """(index of the candidate, start time) of the earliest clear start, lower layers first at
    equal delay; None if nothing is clear within max_delay_s. Candidates' t0_s are overwritten."""
    packed = _Packed(others)
    crossing = [_crossing_blocked(c, packed, v_sep_m, h_sep_m) for c in candidates]
    # A resting drone in the way blocks a candidate at every start: it is left out of the search.
    free = [not _blocked_by_statics(c, statics_m, h_sep_m, v_sep_m) for c in candidates]
    if not any(free):
        return None
    none = np.zeros((0, 3))
    n_steps = int(max_delay_s / delay_step_s) + 1
    for s in range(n_steps):
        t0 = now_s + s * delay_step_s
        for ci, cand in enumerate(candidates):
            if not free[ci]:
                continue
            cand.t0_s = t0
            if not _conflicts_packed(cand, packed, crossing[ci], none, h_sep_m=h_sep_m, v_sep_m=v_sep_m):
                return ci, t0
    return None


def soonest_clear_end(
    durations_s: Sequence[float],
    others: list[PlannedFlight],
    statics_m: np.ndarray,
    h_sep_m: float,
    v_sep_m: float,
    *,
    plan: Callable[[int], PlannedFlight],
    now_s: float,
    delay_step_s: float = 0.25,
    max_delay_s: float = 40.0,
) -> tuple[int, float] | None:
    """(index of the candidate, start time) of the clear start that ends soonest (start plus the
    candidate's duration), earlier candidates first at equal end; None if nothing is clear within
    max_delay_s. plan(k) builds candidate k's PlannedFlight (sampled only when it has to be
    checked: a candidate that cannot end sooner than the best so far is never looked at, so
    candidates in order of duration cost a check or two). The chosen one's t0_s is its start."""
    packed = _Packed(others)
    built: dict[int, tuple[PlannedFlight, np.ndarray] | None] = {}  # None: a resting drone in the way
    none = np.zeros((0, 3))
    n_steps = int(max_delay_s / delay_step_s) + 1
    best: tuple[float, int, float] | None = None  # (end, candidate, start)
    quickest = min(durations_s) if len(durations_s) else 0.0
    for s in range(n_steps):
        t0 = now_s + s * delay_step_s
        if best is not None and t0 + quickest >= best[0] - 1e-9:
            break  # no later start can end sooner
        for ci, duration in enumerate(durations_s):
            if best is not None and t0 + duration >= best[0] - 1e-9:
                continue
            if ci not in built:
                cand = plan(ci)
                blocked = _blocked_by_statics(cand, statics_m, h_sep_m, v_sep_m)
                built[ci] = None if blocked else (cand, _crossing_blocked(cand, packed, v_sep_m, h_sep_m))
            entry = built[ci]
            if entry is None:
                continue
            cand, crossing = entry
            cand.t0_s = t0
            if not _conflicts_packed(cand, packed, crossing, none, h_sep_m=h_sep_m, v_sep_m=v_sep_m):
                best = (t0 + duration, ci, t0)
        if best is None and len(built) == len(durations_s) and all(e is None for e in built.values()):
            return None  # every candidate has a resting drone in its way
    if best is None:
        return None
    chosen = built[best[1]]
    assert chosen is not None
    chosen[0].t0_s = best[2]
    return best[1], best[2]
