"""The vectorised safety conditions on their own."""

from __future__ import annotations

import numpy as np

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
