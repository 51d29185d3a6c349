"""The flight pipeline in the simulated loop: one flight out and back, phases and setpoints."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.flight import DronePhase, FlightStack, Health
from swarmplay_rt.ports import SetpointMode
from swarmplay_rt.sim.crazyflie_model import DroneVariation
from swarmplay_rt.sim.runner import FlightRun


def test_one_flight_to_a_cell_and_home(arena):
    run = FlightRun(arena, 5, seed=3)
    run.run_s(0.2)
    s = run.stack
    assert s.all_on_pads()
    assert s.health(0) is Health.FRESH
    assert s.choose_drone_for_cell(9) is not None
    assert s.fly_to_cell(1, 9)
    seen = set()
    modes_ok = True

    def landed() -> bool:
        nonlocal modes_ok
        seen.add(s.phase(1))
        if s.flying(1) and run.out.mode[1] != SetpointMode.FLY:
            modes_ok = False
        return s.phase(1) is DronePhase.LANDED

    assert run.until(landed, timeout_s=15)
    assert {DronePhase.TAKING_OFF, DronePhase.TRANSIT, DronePhase.DESCENDING} <= seen
    assert modes_ok
    err = np.hypot(*(run.sim.positions_m[1, :2] - arena.cell_center(9)[:2]))
    assert err < 0.03
    run.run_s(0.5)  # rotors of 30-50 ms spin down in about 0.1-0.2 s
    assert not run.sim.motors_on[1]
    assert run.out.mode[1] == SetpointMode.MOTORS_OFF
    assert not s.all_on_pads()
    assert s.fly_to_cell(2, 9) is False  # taken
    s.return_all_to_pads()
    assert run.until(s.all_on_pads, timeout_s=15)
    home = np.hypot(*(run.sim.positions_m[1, :2] - arena.pads_m[1, :2]))
    assert home < 0.03
    assert run.sim.collisions == 0
    assert run.sim.geofence_violations == 0
    assert run.rms_tracking_error_m() < 0.05
    assert all(isinstance(ev, Event) for ev in s.events)
    mission = (EventKind.SCHEDULED, EventKind.TAKE_OFF, EventKind.LANDED_ON_CELL, EventKind.HOME_ON_PAD)
    kinds = [ev.kind for ev in s.events if ev.drone == 1 and ev.kind in mission]
    out_and_back = [EventKind.SCHEDULED, EventKind.TAKE_OFF, EventKind.LANDED_ON_CELL]
    out_and_back += [EventKind.SCHEDULED, EventKind.TAKE_OFF, EventKind.HOME_ON_PAD]
    assert kinds == out_and_back


def test_bad_commands_raise_input_error(arena):
    s = FlightStack(arena, 3)
    with pytest.raises(InputError):
        s.fly_to_cell(0, 10)
    with pytest.raises(InputError):
        s.phase(3)
    with pytest.raises(InputError):
        s.fly_to_cell(None, 5)  # type: ignore[arg-type]  (choose_drone_for_cell found none)
    with pytest.raises(InputError):
        FlightStack(arena, arena.n_pads + 1)


def test_step_never_raises_on_garbage(arena):
    s = FlightStack(arena, 2)
    from swarmplay_rt.ports import SetpointBatch

    out = SetpointBatch.zeros(2)
    s.step(10_000_000, object(), None, out)  # type: ignore[arg-type]
    assert s.internal_errors == 1
    assert list(out.mode) == [SetpointMode.MOTORS_OFF] * 2


def test_a_yaw_disturbance_is_corrected_and_the_landing_stays_accurate(arena):
    run = FlightRun(arena, 2, seed=8)
    run.run_s(0.3)
    s = run.stack
    assert s.fly_to_cell(0, 5)
    assert run.until(lambda: s.phase(0) is DronePhase.TRANSIT, timeout_s=10)
    run.sim.physics.att_rad[0, 2] = np.radians(40.0)
    run.run_s(1.5)
    assert abs(np.degrees(run.sim.attitudes_rad[0, 2])) < 5.0
    assert run.until(lambda: s.phase(0) is DronePhase.LANDED, timeout_s=15)
    assert np.hypot(*(run.sim.positions_m[0, :2] - arena.cell_center(5)[:2])) < 0.03


def test_targets_hold_when_the_drones_differ_from_the_controller_model(arena):
    """The feed-forward assumes a 30 ms attitude lag, 15 ms motors and 0.15/s drag; drones that are
    slower and draggier still land within 3 cm and track within 5 cm."""
    sloppy = {
        "variation": DroneVariation(mass_range_kg=(0.026, 0.036), motor_tau_range_s=(0.05, 0.05)),
        "drag_scale": 2.0,
    }
    run = FlightRun(arena, 3, seed=12, sim_options={"physics_options": sloppy})
    run.run_s(0.3)
    s = run.stack
    for cell in (3, 7, 9):
        assert s.fly_to_cell(0, cell)
        assert run.until(lambda: s.phase(0) is DronePhase.LANDED, timeout_s=20)
        assert np.hypot(*(run.sim.positions_m[0, :2] - arena.cell_center(cell)[:2])) < 0.03
        assert s.return_to_pad(0)
        assert run.until(s.all_on_pads, timeout_s=20)
    assert run.rms_tracking_error_m() < 0.05
    assert run.sim.collisions == 0


def test_hover_thrust_is_learned_and_can_be_restored(arena):
    run = FlightRun(arena, 2, seed=13)
    run.run_s(0.3)
    s = run.stack
    assert s.fly_to_cell(1, 5)
    assert run.until(lambda: s.phase(1) is DronePhase.LANDED, timeout_s=15)
    learned = s.hover_thrust()
    ph = run.sim.physics
    true_hover = ph.hover_command_frac()[1]
    assert learned[1] == pytest.approx(true_hover, rel=0.05)
    s2 = FlightStack(arena, 2, hover_thrust_frac=learned)
    assert s2.hover_thrust() == pytest.approx(learned)
    with pytest.raises(InputError):
        s2.set_hover_thrust(1.5)


def test_a_new_target_in_flight_is_replanned_from_the_current_state(arena):
    run = FlightRun(arena, 2, seed=14)
    run.run_s(0.3)
    s = run.stack
    assert s.fly_to_cell(0, 9)
    assert run.until(lambda: s.phase(0) is DronePhase.TRANSIT, timeout_s=10)
    run.run_s(0.3)  # still on its way: its descent begins about 0.45 s after it reaches the layer
    assert s.phase(0) is DronePhase.TRANSIT
    v_before = run.stack.ref_vel[0].copy()
    assert s.fly_to_cell(0, 1)
    run.tick()
    # the reference continues smoothly (no jump in velocity) while it turns to the new cell
    assert np.linalg.norm(run.stack.ref_vel[0] - v_before) < 0.1
    assert run.until(lambda: s.phase(0) is DronePhase.LANDED, timeout_s=15)
    assert s.cell_of[0] == 1
    assert np.hypot(*(run.sim.positions_m[0, :2] - arena.cell_center(1)[:2])) < 0.03


def test_same_seed_same_flight_setpoints_byte_for_byte(arena):
    def fly(seed: int) -> bytes:
        run = FlightRun(arena, 3, seed=seed)
        run.run_s(0.3)
        run.stack.fly_to_cell(0, 7)
        run.stack.fly_to_cell(1, 3)
        chunks = []
        for _ in range(300):
            run.tick()
            o = run.out
            chunks += [o.roll_deg.tobytes(), o.pitch_deg.tobytes(), o.thrust.tobytes(), o.mode.tobytes()]
        return b"".join(chunks)

    assert fly(3) == fly(3)
    assert fly(3) != fly(4)
