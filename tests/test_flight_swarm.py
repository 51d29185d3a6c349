"""Swarm scheduling: the separation check over planned flights, layers, crossing paths, returns."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from swarmplay_rt.arena import load_arena
from swarmplay_rt.flight import DronePhase
from swarmplay_rt.flight.separation import (
    DT_S,
    PlannedFlight,
    _segment_distance,
    conflicts,
    first_clear_start,
    soonest_clear_end,
)
from swarmplay_rt.sim.runner import FlightRun


def line(drone, a, b, z, *, t0=0.0, seconds=4.0) -> PlannedFlight:
    k = int(seconds / DT_S) + 1
    s = np.linspace(0.0, 1.0, k)[:, None]
    a3, b3 = np.array([*a, z]), np.array([*b, z])
    return PlannedFlight(drone, t0, a3 + s * (b3 - a3), z, np.array([a, b], dtype=float))


def test_segment_distance():
    assert _segment_distance(np.array([0, 0]), np.array([1, 1]), np.array([0, 1]), np.array([1, 0])) == 0.0
    d = _segment_distance(
        np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, 0.5]), np.array([1.0, 0.5])
    )
    assert d == pytest.approx(0.5)


def test_crossing_paths_at_one_altitude_conflict_even_if_timing_would_miss():
    a = line(0, (0, 0), (1, 1), 0.7, seconds=4)
    b = line(1, (0, 1), (1, 0), 0.7, t0=1.5, seconds=4)  # crosses the middle 1.5 s apart
    assert conflicts(b, [a], np.zeros((0, 3)), 0.25, 0.4)
    b_high = line(1, (0, 1), (1, 0), 1.2, t0=1.5, seconds=4)
    assert not conflicts(b_high, [a], np.zeros((0, 3)), 0.25, 0.4)


def test_first_clear_start_prefers_a_free_layer_then_waits():
    a = line(0, (0, 0), (1, 1), 0.7)
    low = line(1, (0, 1), (1, 0), 0.7)
    high = line(1, (0, 1), (1, 0), 1.2)
    k, t0 = first_clear_start([low, high], [a], np.zeros((0, 3)), 0.25, 0.4, now_s=0.0)
    assert (k, t0) == (1, 0.0)
    k, t0 = first_clear_start([line(1, (0, 1), (1, 0), 0.7)], [a], np.zeros((0, 3)), 0.25, 0.4, now_s=0.0)
    assert k == 0 and t0 >= a.t_end_s


def test_soonest_clear_end_takes_a_later_start_that_lands_sooner():
    a = line(0, (0, 0.5), (1, 0.5), 0.7, seconds=1.0)  # crosses the candidates' path, gone after 1 s
    quick = line(1, (0.5, 0), (0.5, 1), 0.7, seconds=2.0)  # blocked until a has passed
    slow = line(1, (0.5, 0), (0.5, 1), 1.2, seconds=4.0)  # clear at once, on the layer above
    built = []

    def plan(k):
        built.append(k)
        return [quick, slow][k]

    none = np.zeros((0, 3))
    # The earliest start is the slow one now; the soonest end is the quick one a little later.
    assert first_clear_start([quick, slow], [a], none, 0.25, 0.4, now_s=0.0) == (1, 0.0)
    k, t0 = soonest_clear_end([2.0, 4.0], [a], none, 0.25, 0.4, plan=plan, now_s=0.0)
    assert k == 0 and a.t_end_s <= t0 < 2.0 and quick.t0_s == t0
    # Nothing is clear: None; a candidate that cannot end sooner than the best is never built.
    built.clear()
    assert soonest_clear_end([2.0], [a], none, 0.25, 0.4, plan=plan, now_s=0.0, max_delay_s=0.5) is None
    built.clear()

    def plan2(k):
        built.append(k)
        return [slow, quick][k]

    k, t0 = soonest_clear_end([4.0, 9.0], [], none, 0.25, 0.4, plan=plan2, now_s=3.0)
    assert (k, t0) == (0, 3.0) and built == [0]


def test_a_resting_drone_blocks_a_path_through_it():
    a = line(0, (0, 0), (1, 0), 0.1)
    assert conflicts(a, [], np.array([[0.5, 0.05, 0.1]]), 0.25, 0.4)
    assert not conflicts(a, [], np.array([[0.5, 0.05, 0.8]]), 0.25, 0.4)


@pytest.fixture(scope="module")
def five_at_once():
    """Five drones commanded to five cells in the same tick, then all sent home."""
    arena = load_arena()
    run = FlightRun(arena, 5, seed=21)
    run.run_s(0.5)
    s = run.stack
    cells = [3, 7, 1, 9, 5]
    plans = []
    for d, c in enumerate(cells):
        assert s.fly_to_cell(d, c)
        plans.append(s.plans[d])
    assert run.until(lambda: all(s.phase(d) is DronePhase.LANDED for d in range(5)), timeout_s=90)
    t_out = run.t_s
    assert s.return_all_to_pads() == 5
    back = [s.plans[d] for d in range(5)]
    t_back0 = run.t_s
    assert run.until(s.all_on_pads, timeout_s=90)
    return arena, run, plans, back, t_back0, t_out


def _check_plans(arena, plans):
    h = arena.separation_horizontal_m
    v = arena.separation_vertical_m
    for a, b in itertools.combinations(plans, 2):
        t = np.arange(min(a.t0_s, b.t0_s), max(a.t_end_s, b.t_end_s), DT_S)
        ia = np.clip(np.rint((t - a.t0_s) / DT_S).astype(int), 0, len(a.samples_m) - 1)
        ib = np.clip(np.rint((t - b.t0_s) / DT_S).astype(int), 0, len(b.samples_m) - 1)
        d = a.samples_m[ia] - b.samples_m[ib]
        assert not np.any((np.hypot(d[:, 0], d[:, 1]) < h) & (np.abs(d[:, 2]) < v))
        if abs(a.layer_z_m - b.layer_z_m) < v and a.t0_s <= b.t_end_s and b.t0_s <= a.t_end_s:
            gap = _segment_distance(a.transit_xy[0], a.transit_xy[1], b.transit_xy[0], b.transit_xy[1])
            assert gap >= h  # never crossing paths at one altitude


def test_simultaneous_commands_are_planned_apart(five_at_once):
    arena, _, plans, back, _, _ = five_at_once
    _check_plans(arena, plans)
    _check_plans(arena, back)


def test_the_swarm_flies_without_collision_or_loss_of_separation(five_at_once):
    _, run, *_ = five_at_once
    assert run.sim.collisions == 0
    assert run.sim.separation_violations == 0
    assert run.sim.geofence_violations == 0


def test_returns_overlap_in_time_on_several_layers(five_at_once):
    _, run, _, back, t0, _ = five_at_once
    layers = {round(p.layer_z_m, 2) for p in back}
    assert len(layers) >= 2
    sequential = sum(p.t_end_s - p.t0_s for p in back)
    assert run.t_s - t0 < 0.8 * sequential  # faster than one drone after another


def test_flights_held_by_a_hand_are_checked_again_when_released():
    arena = load_arena()
    run = FlightRun(arena, 5, seed=31)
    run.run_s(0.5)
    s = run.stack
    s.hold_takeoffs = True
    for d, c in enumerate([9, 1, 5, 3, 7]):
        assert s.fly_to_cell(d, c)
    run.run_s(3.0)
    assert all(s.phase(d) is DronePhase.WAITING for d in range(5))
    s.hold_takeoffs = False
    assert run.until(lambda: all(s.phase(d) is DronePhase.LANDED for d in range(5)), timeout_s=90)
    assert run.sim.collisions == 0
    assert run.sim.separation_violations == 0
