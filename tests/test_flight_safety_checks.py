"""The safety conditions on their own."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.arena import load_arena
from swarmplay_rt.flight.safety import (
    BATTERY_CRITICAL,
    FENCE_BREACH,
    LINK_LOST,
    OUTSIDE_FENCE,
    POSE_LOST,
    POSE_STALE,
    TUMBLE,
    SafetyLimits,
    condition_flags,
    separation_yield,
    separation_yield_floats,
)


def test_condition_flags_name_each_cause_and_nothing_else():
    arena = load_arena()
    pos = np.tile([0.0, 0.0, 0.7], (7, 1))
    pos[1, 0] = 5.0  # far outside the geofence
    pos[6, 2] = arena.geofence_max_m[2] + 0.1  # just outside
    tilt = np.zeros(7)
    tilt[2] = np.radians(70.0)
    link = np.ones(7, dtype=bool)
    link[3] = False
    batt = np.array([4.0, 4.0, 4.0, 4.0, 2.9, 4.0, 4.0])  # under load, below the firmware's 3.0 V
    health = np.array([0, 0, 0, 0, 0, 2, 1])
    got = condition_flags(
        arena, SafetyLimits(), pos_m=pos, tilt_rad=tilt, link_ok=link, battery_v=batt, health=health
    )
    assert got.tolist() == [
        0,
        FENCE_BREACH | OUTSIDE_FENCE,
        TUMBLE,
        LINK_LOST,
        BATTERY_CRITICAL,
        POSE_LOST,
        OUTSIDE_FENCE | POSE_STALE,
    ]
    batt[4] = np.nan  # unknown is not critical
    got = condition_flags(
        arena, SafetyLimits(), pos_m=pos, tilt_rad=tilt, link_ok=link, battery_v=batt, health=health
    )
    assert got[4] == 0


def test_the_later_drone_yields_and_vertical_spacing_counts():
    pos = np.array([[0.0, 0.0, 0.7], [0.1, 0.0, 0.7], [0.1, 0.0, 1.3]])
    vel = np.zeros((3, 3))
    got = separation_yield(pos, vel, np.array([5, 9, 1]), h_sep_m=0.25, v_sep_m=0.4, lookahead_s=0.3)
    assert got.tolist() == [False, True, False]
    # closing fast: the look-ahead sees it before it happens
    pos = np.array([[0.0, 0.0, 0.7], [0.6, 0.0, 0.7]])
    vel = np.array([[0.0, 0.0, 0.0], [-1.2, 0.0, 0.0]])
    got = separation_yield(pos, vel, np.array([0, 1]), h_sep_m=0.25, v_sep_m=0.4, lookahead_s=0.3)
    assert got.tolist() == [False, True]


def test_a_drone_pushed_towards_another_stops_both_while_they_close_in():
    # References 0.5 m apart (planned clear); a gust has pushed drone 1 to 0.15 m of drone 0 and it
    # is still moving towards it: both stop, whoever was scheduled first.
    ref = np.array([[0.0, 0.0, 0.6], [0.5, 0.0, 0.6]])
    ref_v = np.zeros((2, 3))
    est = np.array([[0.0, 0.0, 0.6], [0.15, 0.0, 0.6]])
    est_v = np.array([[0.0, 0.0, 0.0], [-0.5, 0.0, 0.0]])
    kw = dict(h_sep_m=0.25, v_sep_m=0.4, lookahead_s=0.3)
    assert separation_yield(ref, ref_v, np.array([0, 1]), **kw).tolist() == [False, False]
    got = separation_yield(ref, ref_v, np.array([0, 1]), est_pos_m=est, est_vel_m_s=est_v, **kw)
    assert got.tolist() == [True, True]
    # Going back to its reference (moving apart): the later-scheduled one stays stopped while near.
    est_v[1, 0] = 0.1
    got = separation_yield(ref, ref_v, np.array([0, 1]), est_pos_m=est, est_vel_m_s=est_v, **kw)
    assert got.tolist() == [False, True]
    got = separation_yield(ref, ref_v, np.array([1, 0]), est_pos_m=est, est_vel_m_s=est_v, **kw)
    assert got.tolist() == [True, False]
    # Pushed the same way but one layer up (0.5 m above): no conflict.
    est[1, 2] = 1.1
    est_v[1, 0] = -0.5
    got = separation_yield(ref, ref_v, np.array([0, 1]), est_pos_m=est, est_vel_m_s=est_v, **kw)
    assert got.tolist() == [False, False]


def test_condition_flags_agree_with_the_array_expressions_on_random_states():
    """The flags are computed per drone in plain floats; the same conditions written as array
    comparisons (the geofence shrunk or grown by a margin) must give the same flags, NaN included."""
    arena = load_arena()
    limits = SafetyLimits()
    rng = np.random.default_rng(7)
    lo, hi = arena.geofence_min_m, arena.geofence_max_m
    for _ in range(200):
        n = int(rng.integers(1, 12))
        pos = rng.uniform(lo - 0.6, hi + 0.6, (n, 3))
        pos[rng.random((n, 3)) < 0.05] = np.nan
        tilt = rng.uniform(0.0, 1.5, n)
        link = rng.random(n) < 0.8
        batt = rng.uniform(3.0, 4.2, n)
        batt[rng.random(n) < 0.2] = np.nan
        health = rng.integers(0, 3, n).astype(np.int8)

        def inside(p, margin):
            return np.all((p >= lo + margin) & (p <= hi - margin), axis=-1)

        want = (tilt > np.radians(limits.max_tilt_fault_deg)) * TUMBLE
        want |= ~inside(pos, -limits.geofence_hard_margin_m) * FENCE_BREACH
        want |= ~inside(pos, 0.0) * OUTSIDE_FENCE
        want |= ~link * LINK_LOST
        want |= (batt < limits.critical_battery_v) * BATTERY_CRITICAL
        want |= (health == 2) * POSE_LOST
        want |= (health == 1) * POSE_STALE
        got = condition_flags(
            arena, limits, pos_m=pos, tilt_rad=tilt, link_ok=link, battery_v=batt, health=health
        )
        assert got.tolist() == want.tolist()


@pytest.mark.parametrize("seed", range(4))
def test_the_separation_guard_in_floats_gives_the_arrays_verdicts(seed):
    """`separation_yield_floats` decides in plain floats for a few drones: wherever it decides
    (not None), every verdict must be `separation_yield`'s, on random swarms packed near the
    separations, with drones right on a limit (where it must leave the verdict to the arrays)."""
    rng = np.random.default_rng(seed)
    kw = {"h_sep_m": 0.29, "v_sep_m": 0.25, "lookahead_s": 0.3}
    decided = 0
    for _ in range(400):
        k = int(rng.integers(2, 6))
        ref = rng.uniform(-0.4, 0.4, (k, 3))
        ref_v = rng.normal(0.0, 0.5, (k, 3))
        if rng.random() < 0.3:  # a pair exactly one separation apart, looked ahead
            ref_v[1] = ref_v[0]
            ref[1] = ref[0] + (kw["h_sep_m"], 0.0, 0.0)
        est = ref + rng.normal(0.0, 0.05, (k, 3))
        est_v = ref_v + rng.normal(0.0, 0.3, (k, 3))
        prio = rng.integers(0, 3, k)
        for with_est in (False, True):
            extra = {"est_pos_m": est, "est_vel_m_s": est_v} if with_est else {}
            want = separation_yield(ref, ref_v, prio, **kw, **extra).tolist()
            extra_l = {"est_pos_m": est.tolist(), "est_vel_m_s": est_v.tolist()} if with_est else {}
            got = separation_yield_floats(ref.tolist(), ref_v.tolist(), prio.tolist(), **kw, **extra_l)
            if got is not None:
                decided += 1
                assert got == want
    assert decided > 400
