"""Landings that hold when the drone is not the nominal one: heavy on a tired battery, trimmed
off level, pushed by a draft, seen through a noisy mocap. The disturbances are applied to the
simulated world through its own disturbances (sim.disturbances.Disturbances, what `--disturb`
asks for); the controller is not told about them."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.arena import load_arena
from swarmplay_rt.events import EventKind
from swarmplay_rt.flight import DronePhase
from swarmplay_rt.flight.control import SwarmPositionController
from swarmplay_rt.flight.estimation import SwarmEstimator
from swarmplay_rt.ports import MocapFrame
from swarmplay_rt.sim.disturbances import Disturbances
from swarmplay_rt.sim.runner import FlightRun


@pytest.fixture(scope="module")
def arena():
    return load_arena()


def _out_and_back(run: FlightRun, drone: int, cell: int, tick=None) -> tuple[float, float]:
    """Fly drone to cell and home; the horizontal landing errors (metres) on the cell and the pad."""
    s, arena = run.stack, run.arena
    assert s.fly_to_cell(drone, cell)
    step = tick or run.tick
    for _ in range(3000):
        step()
        if s.phase(drone) is DronePhase.LANDED:
            break
    assert s.phase(drone) is DronePhase.LANDED
    on_cell = float(np.hypot(*(run.sim.positions_m[drone, :2] - arena.cell_center(cell)[:2])))
    assert s.return_to_pad(drone)
    for _ in range(3000):
        step()
        if s.phase(drone) is DronePhase.ON_PAD:
            break
    assert s.phase(drone) is DronePhase.ON_PAD
    on_pad = float(np.hypot(*(run.sim.positions_m[drone, :2] - arena.pads_m[drone, :2])))
    return on_cell, on_pad


def _disturbed(arena, n: int, seed: int, **disturbances: float) -> FlightRun:
    return FlightRun(arena, n, seed=seed, sim_options={"disturbances": Disturbances(**disturbances)})


def test_hover_thrust_is_learned_above_the_old_clamp_on_a_heavy_drone(arena):
    # 38 g on a part-drained battery: it needs about 0.78 of full thrust to hover. (44 g would
    # need 0.91 on the identified model, more than the firmware leaves for attitude control.)
    run = _disturbed(arena, 1, 2, mass_g=38.0, battery_v=3.9)
    run.run_s(0.3)
    in_flight: list[float] = []

    def tick() -> None:
        run.tick()
        if run.sim.positions_m[0, 2] > 0.3:
            # The truth under load, clear of every surface, where the hover thrust is learned (a
            # battery at rest on its pad recovers, and the hover command it would need then is lower).
            in_flight.append(float(run.sim.physics.hover_command_frac()[0]))

    errors = _out_and_back(run, 0, 5, tick=tick)
    true_hover = in_flight[-1]
    assert true_hover > 0.7
    assert run.stack.hover_thrust()[0] == pytest.approx(true_hover, rel=0.05)
    assert max(errors) < 0.01
    assert run.sim.collisions == 0 and run.sim.geofence_violations == 0


def test_set_hover_thrust_is_kept_up_to_085_and_bounded_there():
    ctrl = SwarmPositionController(1)
    ctrl.set_hover_thrust_frac(np.array([0.72]))
    z = np.zeros((1, 3))
    out = {k: np.zeros(1) for k in ("roll_deg", "pitch_deg", "yaw_rate_dps")}
    thrust = np.zeros(1, dtype=np.uint16)
    kw = dict(ref_v=z, ref_a=z, ref_j=z, est_v=z, yaw_rad=np.zeros(1), thrust=thrust, **out)
    ctrl.compute(dt_s=0.01, ref_p=z, est_p=z, integrate=np.ones(1, dtype=bool), **kw)
    assert ctrl.hover_thrust_frac()[0] == pytest.approx(0.72)
    assert thrust[0] == int(0.72 * 65535)
    low = np.array([[0.0, 0.0, -0.5]])  # half a metre below its reference, for a long time
    for _ in range(2000):
        ctrl.compute(dt_s=0.01, ref_p=z, est_p=low, integrate=np.ones(1, dtype=bool), **kw)
    assert ctrl.hover_thrust_frac()[0] == pytest.approx(0.85)


def test_trim_bias_is_learned_and_kept_so_landings_stay_within_a_centimetre(arena):
    # 2 degrees off level, each drone in its own direction: about 0.34 m/s^2 sideways.
    run = _disturbed(arena, 2, 4, trim_deg=2.0)
    trim = run.sim.physics.trim_rad.copy()
    assert np.allclose(np.hypot(trim[:, 0], trim[:, 1]), np.radians(2.0))
    run.run_s(0.3)
    first = _out_and_back(run, 0, 9) + _out_and_back(run, 1, 1)
    learned = run.stack.ctrl.int_xy.copy()
    # The learned correction is kept from flight to flight.
    assert np.all(np.hypot(learned[:, 0], learned[:, 1]) > 0.25)
    second = _out_and_back(run, 0, 3) + _out_and_back(run, 1, 7)
    assert max(first + second) < 0.01


def test_a_steady_draft_does_not_move_the_landings(arena):
    run = _disturbed(arena, 1, 6, draft_m_s2=0.5)
    run.run_s(0.3)
    errors = _out_and_back(run, 0, 9) + _out_and_back(run, 0, 7)
    assert max(errors) < 0.01


def test_five_mm_mocap_noise_neither_freezes_nor_refuses_a_take_off(arena):
    run = FlightRun(arena, 3, seed=8, sim_options={"mocap_options": {"noise_m": 0.005}})
    run.run_s(1.0)
    s = run.stack
    for d, cell in enumerate((9, 5, 1)):
        assert s.fly_to_cell(d, cell)
    assert run.until(lambda: all(s.phase(d) is DronePhase.LANDED for d in range(3)), timeout_s=30)
    # The filter took the noise on: it rejects a handful of fixes, not half of them.
    assert s.est.outliers_rejected < 0.01 * 3 * run.ticks
    assert np.all(np.sqrt(s.est.meas_var_m2) >= 0.004)
    for d, cell in enumerate((9, 5, 1)):
        assert np.hypot(*(run.sim.positions_m[d, :2] - arena.cell_center(cell)[:2])) < 0.03


def test_a_bump_is_re_acquired_with_its_velocity():
    est = SwarmEstimator(1)
    period = 10_000_000
    p = np.array([0.0, 0.0, 0.7])
    v = np.zeros(3)
    for k in range(1, 300):
        if k == 150:
            v = np.array([1.0, 0.0, 0.0])  # a gust: 1 m/s sideways at once
        p = p + v * 0.01
        frame = MocapFrame(
            timestamp_ns=k * period,
            seq=k,
            positions_m=p[None, :].copy(),
            quaternions_xyzw=np.array([[0.0, 0.0, 0.0, 1.0]]),
            seen=np.ones(1, dtype=bool),
        )
        est.step(k * period, frame)
        if k == 160:
            # Ten frames on: the filter follows the drone at its new speed, not from rest.
            assert est.vel_m_s[0, 0] == pytest.approx(1.0, abs=0.15)
            assert np.hypot(*(est.pos_m[0, :2] - p[:2])) < 0.02
    assert est.health[0] == 0


def _gust_low_in_descent_home(arena):
    """Drone 2 comes home from cell 8; low in its descent onto pad 3 a 1 m/s gust throws it
    towards pad 2, where drone 1 rests. The run and drone 2's pad."""
    run = FlightRun(arena, 3, seed=3)
    run.run_s(0.3)
    s = run.stack
    assert s.fly_to_cell(2, 8)
    assert run.until(lambda: s.phase(2) is DronePhase.LANDED, timeout_s=20)
    assert s.return_to_pad(2)
    pad = arena.pads_m[2]
    p = run.sim.positions_m
    assert run.until(lambda: np.hypot(*(p[2, :2] - pad[:2])) < 0.03 and p[2, 2] < pad[2] + 0.12, timeout_s=20)
    assert s.phase(2) is DronePhase.RETURNING
    toward = arena.pads_m[1, :2] - pad[:2]
    run.sim.physics.vel_m_s[2, :2] += 1.0 * toward / np.linalg.norm(toward)  # a 1 m/s gust
    return run, pad


def test_a_drone_pushed_off_its_descent_climbs_clear_of_the_drones_it_was_pushed_over(arena):
    # Drone 2 comes home; low in its descent onto pad 3 a gust throws it towards pad 2, where
    # drone 1 rests. It must not fly back at that height over drone 1.
    run, pad = _gust_low_in_descent_home(arena)
    s = run.stack
    assert run.until(lambda: s.phase(2) is DronePhase.ON_PAD, timeout_s=20)
    assert run.sim.collisions == 0
    assert EventKind.PUSHED_OFF in [e.kind for e in s.events if e.drone == 2]
    assert run.sim.min_separation_m > 0.11
    assert np.hypot(*(run.sim.positions_m[2, :2] - pad[:2])) < 0.01


def test_only_the_climb_after_a_push_is_exempt_from_the_separation_guard(arena):
    # Drone 2, pushed off its descent onto pad 3, climbs straight up where it is: exempt from the
    # guard. Coming back over its spot it is held while it and a neighbour close in (exempt all
    # the way down, a gust blew one into a neighbour held in its touchdown, 0.35 m pad to pad),
    # but not kept stopped beside one that does not close in (it is going home, away from it).
    run, _ = _gust_low_in_descent_home(arena)
    s = run.stack
    st, est = s.state, s.est
    assert run.until(lambda: EventKind.PUSHED_OFF in [e.kind for e in s.events if e.drone == 2], timeout_s=5)

    def held_beside(closing_m_s: float) -> bool:
        """The guard's verdict on drone 2 with drone 1's estimate put 0.15 m beside it, moving with
        it and towards it at closing_m_s (the verdict only: nothing is held)."""
        saved_pos, saved_vel = est.pos_m.copy(), est.vel_m_s.copy()
        est.pos_m[1] = est.pos_m[2] + np.array([0.0, 0.15, 0.0])
        est.vel_m_s[1] = est.vel_m_s[2] + np.array([0.0, -closing_m_s, 0.0])
        closed = np.zeros(st.n, dtype=bool)
        closed[[1, 2]] = True
        held: list[int] = []
        hold, s.missions.hold = s.missions.hold, lambda i, reason: held.append(i)
        try:
            s.supervisor.keep_apart(closed)
        finally:
            s.missions.hold = hold
            est.pos_m[:], est.vel_m_s[:] = saved_pos, saved_vel
        return 2 in held

    run.tick()
    assert st.ref_vel[2, 2] > 0.0 and np.hypot(*st.ref_vel[2, :2]) < 1e-6  # straight up
    assert not held_beside(0.3)
    # On to the end of the climb: the return over the spot is under the guard.
    assert run.until(lambda: np.hypot(*st.ref_vel[2, :2]) > 0.05, timeout_s=5)
    assert held_beside(0.3)
    assert not held_beside(0.0)
