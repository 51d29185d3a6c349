"""One blended flight: the climb moves while it climbs, the descent takes over in motion, the
online follower flies exactly what the planner checked, and the low transit layer is used only
where separation allows."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from swarmplay_rt.arena import DEFAULT_ARENA_PATH, arena_from_mapping, load_arena
from swarmplay_rt.errors import InputError
from swarmplay_rt.flight import DronePhase
from swarmplay_rt.flight.separation import DT_S, PlannedFlight, conflicts
from swarmplay_rt.flight.trajectory import (
    PERIOD_S,
    SegmentKind,
    TrajectoryFollower,
    landing_plan,
    plan_duration_s,
    sample_plan,
)
from swarmplay_rt.sim.runner import FlightRun


def line(drone, a, b, z, seconds=4.0) -> PlannedFlight:
    """A level straight flight from a to b (x, y) at height z, sampled every DT_S."""
    s = np.linspace(0.0, 1.0, int(seconds / DT_S) + 1)[:, None]
    a3, b3 = np.array([*a, z]), np.array([*b, z])
    return PlannedFlight(drone, 0.0, a3 + s * (b3 - a3), z, np.array([a, b], dtype=float))


@pytest.fixture(scope="module")
def arena():
    return load_arena()


def _pad_start(arena, k=2):
    return arena.pads_m[k] + np.array([0.0, 0.0, arena.rest_offset_m])


def test_a_blended_flight_never_stops_before_its_touchdown(arena):
    start, goal = _pad_start(arena), arena.cell_center(9)
    z = arena.low_transit_altitude_m  # the layer a blended flight to a cell tries first
    segs = landing_plan(arena, start, goal, z, goal_on_board=True, blended=True)
    assert [s.kind for s in segs] == [SegmentKind.CLIMB, SegmentKind.DESCENT, SegmentKind.TOUCHDOWN]
    handoff = segs[0].handoff_s
    assert handoff is not None and round(handoff / PERIOD_S) * PERIOD_S == pytest.approx(handoff)
    samples = sample_plan(start, segs[:2], DT_S)
    speed = np.linalg.norm(np.diff(samples, axis=0), axis=1) / DT_S
    # From shortly after lift-off to shortly before the end of the descent: always moving.
    assert speed[2:-3].min() > 0.1
    # Straight over the ground: every sample on the line from the pad to the cell.
    d = goal[:2] - start[:2]
    rel = samples[:, :2] - start[:2]
    off_line = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) / np.hypot(*d)
    assert off_line.max() < 1e-3


def test_blended_and_low_are_faster_than_cornered_and_high(arena):
    start = _pad_start(arena)

    def duration(cell, z, blended):
        goal = arena.cell_center(cell)
        return plan_duration_s(
            start, landing_plan(arena, start, goal, z, goal_on_board=True, blended=blended)
        )

    # A near cell: the climb to the high layer and back down costs time.
    assert duration(7, 0.4, True) < duration(7, 0.7, True) < duration(7, 0.7, False)
    # A far one: the descent from the low layer fits inside the horizontal flight, the one from the
    # high layer nearly (0.97 m from the pads), and the cornered flight, rest to rest at every
    # corner, is far slower.
    low, high = duration(9, 0.4, True), duration(9, 0.7, True)
    assert low <= high + PERIOD_S and high - low < 0.05 and high < duration(9, 0.7, False) - 1.0


def test_a_flight_that_climbs_first_sets_off_still_climbing(arena):
    """climb_first_m: straight up that far, then on over the ground without stopping, and still
    sooner over the goal than the flight that stops at its corners."""
    start, goal = _pad_start(arena), arena.cell_center(9)
    z = float(arena.cruise_altitude_m)
    segs = landing_plan(arena, start, goal, z, goal_on_board=True, blended=True, climb_first_m=0.3)
    assert [s.kind for s in segs] == [
        SegmentKind.CLIMB,
        SegmentKind.CLIMB,
        SegmentKind.DESCENT,
        SegmentKind.TOUCHDOWN,
    ]
    up = segs[0]
    assert up.target_m[:2] == pytest.approx(start[:2]) and up.target_m[2] == pytest.approx(start[2] + 0.3)
    assert up.end_velocity_m_s[2] > 0.3 and segs[1].blended
    samples = sample_plan(start, segs[:3], DT_S)
    # Straight up until 0.3 m above the start, then moving all the way to the end of its descent.
    first = int(np.argmax(samples[:, 2] >= start[2] + 0.3 - 1e-6))
    assert first > 0 and np.abs(samples[:first, :2] - start[:2]).max() < 1e-9
    speed = np.linalg.norm(np.diff(samples, axis=0), axis=1) / DT_S
    assert speed[2:-3].min() > 0.1
    at_once = plan_duration_s(start, landing_plan(arena, start, goal, z, goal_on_board=True, blended=True))
    climbed = plan_duration_s(start, segs)
    cornered = plan_duration_s(start, landing_plan(arena, start, goal, z, goal_on_board=True))
    assert at_once < climbed < cornered - 0.8  # 2.84 s, 3.45 s, 4.72 s


def _fly(segs, start):
    """The follower's reference every DT_S, flown segment after segment as the mission does."""
    n = 1
    arrays = {k: np.zeros((n, 3)) for k in ("ref_pos", "ref_vel", "ref_acc", "ref_jerk")}
    follower = TrajectoryFollower(n, PERIOD_S, **arrays)
    pending = list(segs)
    follower.start(0, pending.pop(0), from_rest_at=start)
    flown = [start.copy()]
    for _ in range(2000):
        done = follower.step(0)
        flown.append(arrays["ref_pos"][0].copy())
        if pending and (done or follower.handoff_due(0)):
            follower.start(0, pending.pop(0))  # from the moving reference
        elif done:
            break
    return np.array(flown[:: round(DT_S / PERIOD_S)])


@pytest.mark.parametrize("climb_first_m", [0.15, 0.3, 0.45])
def test_the_follower_flies_a_climb_first_plan_as_planned(arena, climb_first_m):
    # Every pad to the far cells, on the cruise layer: the separation check's samples are what is flown.
    for k in range(5):
        start = _pad_start(arena, k)
        for cell in (3, 6, 9):
            segs = landing_plan(
                arena,
                start,
                arena.cell_center(cell),
                float(arena.cruise_altitude_m),
                goal_on_board=True,
                blended=True,
                climb_first_m=climb_first_m,
            )[:3]
            planned, flown = sample_plan(start, segs, DT_S), _fly(segs, start)
            n = min(len(flown), len(planned)) - 1
            # Within 2 cm: the online follower ends each segment on a whole period (up to 10 ms late).
            assert np.abs(flown[:n] - planned[:n]).max() < 0.02, (k, cell)


def test_the_follower_flies_the_plan_the_separation_check_saw(arena):
    start, goal = _pad_start(arena), arena.cell_center(6)
    # The blended climb and the descent it hands over to (the touchdown that follows starts from
    # rest, once the drone is over its spot).
    segs = landing_plan(arena, start, goal, 0.3, goal_on_board=True, blended=True)[:2]
    planned = sample_plan(start, segs, DT_S)
    flown_at_samples = _fly(segs, start)
    assert abs(len(flown_at_samples) - len(planned)) <= 1
    k = min(len(flown_at_samples), len(planned)) - 1  # the last sample is the end, off the grid
    assert np.abs(flown_at_samples[:k] - planned[:k]).max() < 1e-3


def test_a_drone_down_beside_a_resting_one_may_leave_but_not_come_closer():
    resting = np.array([[0.0, 0.0, 0.065]])
    away = line(0, (0.2, 0.0), (1.0, 0.0), 0.1)  # starts 0.2 m from it, inside 0.29 m
    assert not conflicts(away, [], resting, 0.29, 0.5)
    closer = line(0, (0.2, 0.0), (-1.0, 0.0), 0.1)
    assert conflicts(closer, [], resting, 0.29, 0.5)


def test_the_low_layer_is_taken_only_where_no_resting_drone_is_near_the_path(arena):
    run = FlightRun(arena, 5, seed=3)
    run.run_s(0.5)
    s = run.stack
    assert s.fly_to_cell(3, 4)  # pad 4 -> cell 4: nothing resting on the way
    assert s.plans[3].layer_z_m == pytest.approx(arena.low_transit_altitude_m)
    assert run.until(lambda: s.phase(3) is DronePhase.LANDED, timeout_s=15)
    assert s.fly_to_cell(3 + 1, 6)  # pad 5 -> cell 6 would pass over the drone on cell 4 ...
    assert s.plans[4].layer_z_m >= arena.cruise_altitude_m  # ... so it flies over it at cruise
    assert run.until(lambda: s.phase(4) is DronePhase.LANDED, timeout_s=15)
    assert run.sim.collisions == 0 and run.sim.separation_violations == 0


def _data() -> dict:
    with DEFAULT_ARENA_PATH.open("rb") as f:
        return tomllib.load(f)


def test_the_low_transit_altitude_is_optional_and_checked():
    data = copy.deepcopy(_data())
    data["flight"].pop("low_transit_altitude_m")
    assert arena_from_mapping(data, source="arena.toml").low_transit_altitude_m is None
    for bad in (0.8, 0.12):  # above the cruise altitude; too close to the surfaces
        data["flight"]["low_transit_altitude_m"] = bad
        with pytest.raises(InputError, match="low_transit_altitude_m"):
            arena_from_mapping(data, source="arena.toml")
