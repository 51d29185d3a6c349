"""The flight targets over more than 100 simulated flights (seeded): landing accuracy, tracking,
no collisions, separation kept, geofence kept, flight time close to Ruckig's time optimum."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.arena import load_arena
from swarmplay_rt.flight import DronePhase
from swarmplay_rt.flight.trajectory import landing_plan, plan_duration_s
from swarmplay_rt.sim.runner import FlightRun

ROUNDS = 10  # 5 flights out, 5 back per round: 100 flights


@pytest.fixture(scope="module")
def campaign():
    arena = load_arena()
    rng = np.random.default_rng(2024)
    run = FlightRun(arena, 5, seed=11)
    run.run_s(0.5)
    s = run.stack
    landing_err = []
    min_sep = np.inf
    for _ in range(ROUNDS):
        cells = rng.choice(np.arange(1, 10), size=5, replace=False)
        # All five are commanded at once: the scheduler must stagger or layer them.
        for drone, cell in enumerate(cells):
            assert s.fly_to_cell(drone, int(cell))
        assert run.until(lambda: all(s.phase(d) is DronePhase.LANDED for d in range(5)), timeout_s=90)
        for drone, cell in enumerate(cells):
            landing_err.append(
                float(np.hypot(*(run.sim.positions_m[drone, :2] - arena.cell_center(int(cell))[:2])))
            )
        assert s.return_all_to_pads() == 5
        assert run.until(s.all_on_pads, timeout_s=90)
        for drone in range(5):
            landing_err.append(float(np.hypot(*(run.sim.positions_m[drone, :2] - arena.pads_m[drone, :2]))))
        min_sep = min(min_sep, run.sim.min_separation_m)
    return run, np.array(landing_err)


@pytest.mark.slow  # the 100-flight campaign: about 20-30 s of CPU at 1 kHz physics
def test_more_than_100_flights_land_within_3_cm(campaign):
    _, err = campaign
    assert len(err) >= 100
    assert np.percentile(err, 99) <= 0.03
    assert err.max() < 0.05


@pytest.mark.slow  # the 100-flight campaign: about 20-30 s of CPU at 1 kHz physics
def test_tracking_error_rms_at_most_5_cm(campaign):
    run, _ = campaign
    assert run.err_count > 10_000
    assert run.rms_tracking_error_m() <= 0.05


@pytest.mark.slow  # the 100-flight campaign: about 20-30 s of CPU at 1 kHz physics
def test_no_collision_no_separation_loss_no_geofence_breach(campaign):
    run, _ = campaign
    sim = run.sim
    assert sim.collisions == 0
    assert sim.separation_violations == 0
    assert sim.geofence_violations == 0
    assert sim.min_separation_m >= sim.arena.separation_horizontal_m
    assert run.stack.internal_errors == 0


def test_flight_to_the_farthest_cell_within_10_percent_of_the_time_optimum():
    arena = load_arena()
    for drone in range(5):
        run = FlightRun(arena, 5, seed=100 + drone)
        run.run_s(0.5)
        pad = arena.pads_m[drone]
        far = int(np.argmax(np.hypot(*(arena.cells_m[:, :2] - pad[:2]).T))) + 1
        s = run.stack
        assert s.fly_to_cell(drone, far)
        assert run.until(lambda d=drone, s=s: s.phase(d) is DronePhase.LANDED, timeout_s=30)
        flown_s = (s.mission_end_ns[drone] - s.takeoff_ns[drone]) * 1e-9
        # The plan is one blended Ruckig flight (time-optimal under the arena's limits, no stop on
        # the way): never slower than the cornered path at cruise altitude, rest to rest at every
        # corner, touching down at the resting height.
        start = arena.pads_m[drone] + np.array([0.0, 0.0, arena.rest_offset_m])
        segs = landing_plan(
            arena,
            start,
            arena.cell_center(far),
            arena.cruise_altitude_m,
            goal_on_board=True,
            touchdown_depth_m=0.0,
        )
        cornered_s = plan_duration_s(start, segs)
        optimum_s = s.planned_duration_s[drone]
        assert optimum_s <= cornered_s
        assert flown_s <= 1.10 * optimum_s
        assert flown_s >= 0.85 * optimum_s  # it did fly the plan, not a shortcut
