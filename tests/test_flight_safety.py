"""Defined behaviour for every fault, in simulation: stale pose, lost pose, lost link, low battery,
tumble, e-stop, geofence, a hand over the board, start-up recovery."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.flight import DronePhase
from swarmplay_rt.ports import SetpointMode
from swarmplay_rt.sim.runner import FlightRun

AIR = {DronePhase.TAKING_OFF, DronePhase.TRANSIT, DronePhase.DESCENDING, DronePhase.HOLDING}


def airborne_run(arena, seed=1, *, cell=5, until=DronePhase.TRANSIT, drone=0, then_s=0.8):
    """A run with `drone` on its way to `cell`, then_s after it entered phase `until`."""
    run = FlightRun(arena, 3, seed=seed)
    run.run_s(0.5)
    assert run.stack.fly_to_cell(drone, cell)
    assert run.until(lambda: run.stack.phase(drone) is until, timeout_s=10)
    run.run_s(then_s)
    return run


class StreamWatch:
    """Fails if a drone the stack calls flying is ever sent anything but FLY."""

    def __init__(self, run: FlightRun, drone: int) -> None:
        self.run, self.drone, self.ok = run, drone, True

    def __call__(self) -> bool:
        s, d = self.run.stack, self.drone
        if s.flying(d) and self.run.out.mode[d] != SetpointMode.FLY:
            self.ok = False
        return False


def tick_watching(run: FlightRun, seconds: float, watch: StreamWatch) -> None:
    for _ in range(round(seconds * 100)):
        run.tick()
        watch()


def test_stale_pose_holds_then_resumes(arena):
    run = airborne_run(arena)
    watch = StreamWatch(run, 0)
    run.sim.mocap.blocked[0] = True
    tick_watching(run, 0.2, watch)  # 200 ms: coasting -> holding
    assert run.stack.phase(0) is DronePhase.HOLDING
    run.sim.mocap.blocked[0] = False
    assert run.until(lambda: run.stack.phase(0) is DronePhase.LANDED, timeout_s=15)
    assert watch.ok
    assert np.hypot(*(run.sim.positions_m[0, :2] - arena.cell_center(5)[:2])) < 0.03


def test_lost_pose_lands_blind_in_place_without_stopping_the_stream(arena):
    run = airborne_run(arena)
    watch = StreamWatch(run, 0)
    run.sim.mocap.blocked[0] = True
    tick_watching(run, 0.5, watch)
    assert run.stack.phase(0) is DronePhase.LANDING_IN_PLACE
    assert run.out.mode[0] == SetpointMode.FLY
    tick_watching(run, 5.0, watch)
    assert watch.ok
    assert run.stack.phase(0) is DronePhase.DOWN
    assert not run.sim.airborne[0]
    assert not run.sim.motors_on[0]
    assert run.sim.collisions == 0


def test_a_pose_back_during_a_blind_landing_flies_on_to_the_cell(arena):
    """Seen again in the air, the drone resumes the flight the loss interrupted: coming down where
    it had drifted blind could put it within the separation of a drone on the next cell."""
    run = airborne_run(arena, cell=9)
    run.sim.mocap.blocked[0] = True
    run.run_s(0.5)
    assert run.stack.phase(0) is DronePhase.LANDING_IN_PLACE
    run.sim.mocap.blocked[0] = False
    run.run_s(0.1)
    assert run.stack.phase(0) in AIR
    assert run.until(lambda: run.stack.phase(0) is DronePhase.LANDED, timeout_s=15)
    assert run.stack.cell_of[0] == 9
    assert np.hypot(*(run.sim.positions_m[0, :2] - arena.cell_center(9)[:2])) < 0.03


def test_lost_link_lands_in_place(arena):
    run = airborne_run(arena)
    run.sim.radio.link_up[0] = False
    run.run_s(0.05)
    assert run.stack.phase(0) is DronePhase.LANDING_IN_PLACE
    assert run.out.mode[0] == SetpointMode.FLY  # keep streaming in case the link comes back
    run.sim.radio.link_up[0] = True
    assert run.until(lambda: not run.stack.flying(0), timeout_s=10)
    assert run.stack.phase(0) in (DronePhase.DOWN, DronePhase.LANDED)
    run.run_s(0.5)  # rotors of 30-50 ms spin down in about 0.1-0.2 s
    assert not run.sim.motors_on[0]


def test_critical_battery_lands_in_place_and_low_battery_is_not_chosen(arena):
    run = airborne_run(arena)
    run.sim.battery_v[0] = 3.2
    run.run_s(0.3)  # a sag shorter than the hold (0.5 s) is not acted on
    assert run.stack.phase(0) is not DronePhase.LANDING_IN_PLACE
    run.run_s(0.3)
    assert run.stack.phase(0) is DronePhase.LANDING_IN_PLACE
    assert run.until(lambda: not run.stack.flying(0), timeout_s=10)
    run.sim.battery_v[1] = 3.5
    run.run_s(0.05)
    assert run.stack.choose_drone_for_cell(1) == 2


def test_tumble_stops_the_motors(arena):
    run = airborne_run(arena)
    run.sim.physics.att_rad[0, 0] = np.radians(150.0)  # flipped
    run.run_s(0.03)
    assert run.stack.phase(0) is DronePhase.FAULT
    assert run.stack.fault_reason[0] == "tumble"
    assert run.out.mode[0] == SetpointMode.MOTORS_OFF


def test_emergency_stop_all(arena):
    run = airborne_run(arena)
    run.stack.emergency_stop_all()
    run.run_s(0.02)
    assert all(run.stack.phase(d) is DronePhase.FAULT for d in range(3))
    assert all(run.out.mode == SetpointMode.MOTORS_OFF)
    assert all(run.out.thrust == 0)
    assert not run.stack.clear_fault(0)  # still falling
    run.run_s(2.0)
    assert not run.sim.airborne[0]
    assert run.stack.fly_to_cell(1, 3) is False  # nothing flies after an e-stop
    assert run.stack.clear_fault(1) and run.stack.clear_fault(2)  # never left their pads
    assert run.stack.phase(1) is DronePhase.ON_PAD
    assert run.stack.clear_fault(0)
    assert run.stack.phase(0) in (DronePhase.DOWN, DronePhase.LANDED)  # fell beside or onto a cell
    assert run.stack.return_to_pad(0)
    assert run.until(run.stack.all_on_pads, timeout_s=40)


def test_drifting_out_of_the_geofence_lands_in_place_and_far_out_stops(arena):
    run = airborne_run(arena)
    # a gust pushes it out: mocap first rejects the jump as an outlier, then believes it
    run.sim.physics.pos_m[0, 0] = arena.geofence_min_m[0] - 0.1
    run.run_s(0.3)
    assert run.stack.phase(0) is DronePhase.LANDING_IN_PLACE
    run2 = airborne_run(arena, seed=2)
    run2.sim.physics.pos_m[0, 0] = arena.geofence_min_m[0] - 0.5
    run2.run_s(0.3)
    assert run2.stack.phase(0) is DronePhase.FAULT


def test_targets_outside_the_geofence_are_refused(arena):
    run = FlightRun(arena, 2, seed=1)
    run.run_s(0.3)
    with pytest.raises(InputError, match="geofence"):
        run.stack.fly_to(0, (5.0, 0.0))


def test_no_take_off_while_a_hand_is_over_the_board(arena):
    run = FlightRun(arena, 3, seed=4)
    run.run_s(0.5)
    s = run.stack
    s.hold_takeoffs = True
    assert not s.can_take_off()
    assert s.fly_to_cell(0, 5)
    run.run_s(2.0)
    assert s.phase(0) is DronePhase.WAITING
    assert not run.sim.airborne[0]
    s.hold_takeoffs = False
    assert run.until(lambda: s.phase(0) is DronePhase.LANDED, timeout_s=15)


def test_a_descending_drone_climbs_back_and_waits_while_a_hand_is_over_the_board(arena):
    run = airborne_run(arena, cell=5, until=DronePhase.DESCENDING, then_s=0.3)
    s = run.stack
    s.hold_takeoffs = True
    run.run_s(2.5)
    assert s.phase(0) is DronePhase.HOLDING
    assert run.sim.positions_m[0, 2] > arena.cruise_altitude_m - 0.05
    run.run_s(1.0)
    assert run.sim.positions_m[0, 2] > arena.cruise_altitude_m - 0.05  # still waiting at altitude
    s.hold_takeoffs = False
    assert run.until(lambda: s.phase(0) is DronePhase.LANDED, timeout_s=15)
    assert np.hypot(*(run.sim.positions_m[0, :2] - arena.cell_center(5)[:2])) < 0.03


def test_land_all_brings_everything_down(arena):
    run = airborne_run(arena)
    s = run.stack
    assert s.fly_to_cell(1, 3)
    s.land_all()
    assert s.phase(1) is DronePhase.ON_PAD  # its take-off is cancelled
    assert run.until(lambda: not s.any_flying(), timeout_s=10)
    run.run_s(0.2)
    assert not run.sim.airborne.any()


def test_land_in_place_then_go_home(arena):
    run = airborne_run(arena)
    s = run.stack
    s.land_in_place(0)
    assert run.until(lambda: not s.flying(0), timeout_s=10)
    assert s.phase(0) is DronePhase.DOWN
    assert s.drones_away_from_pads() == [0]
    assert s.return_to_pad(0)
    assert run.until(s.all_on_pads, timeout_s=20)


def test_return_to_pad_from_the_air(arena):
    run = airborne_run(arena)
    s = run.stack
    assert s.return_to_pad(0)
    assert s.phase(0) is DronePhase.RETURNING
    assert run.until(s.all_on_pads, timeout_s=20)
    assert np.hypot(*(run.sim.positions_m[0, :2] - arena.pads_m[0, :2])) < 0.03


def test_a_drone_found_away_from_its_pad_at_start_up_is_sent_home(arena):
    run = FlightRun(arena, 3, seed=5)
    run.sim.place_drone(2, (-0.6, 0.75))  # beside the board, off its pad
    run.sim.place_drone(1, arena.cells_m[4, :2])  # left on cell 5
    run.run_s(0.3)
    s = run.stack
    assert s.phase(2) is DronePhase.DOWN
    assert s.phase(1) is DronePhase.LANDED
    assert s.cell_of[1] == 5
    assert not s.all_on_pads()
    assert s.fly_to_cell(0, 5) is False  # cell 5 is taken
    assert s.return_all_to_pads() == 2
    assert run.until(s.all_on_pads, timeout_s=40)
    assert run.sim.collisions == 0
    assert run.sim.separation_violations == 0


def test_choose_drone_for_cell_picks_the_nearest_idle_healthy_drone(arena):
    run = FlightRun(arena, 5, seed=6)
    run.run_s(0.3)
    s = run.stack
    cell = 1  # top-left: nearest pads are the ones with the largest y
    d = s.choose_drone_for_cell(cell)
    dist = np.hypot(*(arena.pads_m[:5, :2] - arena.cell_center(cell)[:2]).T)
    assert d == int(np.argmin(dist))
    assert s.fly_to_cell(d, cell)
    assert s.choose_drone_for_cell(2) != d  # no longer idle
    run.sim.mocap.blocked[3] = True
    run.run_s(0.5)
    assert s.choose_drone_for_cell(2) not in (d, 3)


def test_a_gust_in_transit_is_rejected_and_the_landing_stays_accurate(arena):
    run = FlightRun(arena, 3, seed=9)
    run.run_s(0.5)
    s = run.stack
    assert s.fly_to_cell(0, 6)
    assert run.until(lambda: s.phase(0) is DronePhase.TRANSIT, timeout_s=10)
    run.sim.schedule_fault("gust", 0, start_ns=run.clock.now_ns() + 300_000_000, magnitude=0.8)
    assert run.until(lambda: s.phase(0) is DronePhase.LANDED, timeout_s=20)
    assert run.sim.faults_applied
    assert np.hypot(*(run.sim.positions_m[0, :2] - arena.cell_center(6)[:2])) < 0.03
    assert run.sim.geofence_violations == 0


def test_land_in_place_just_above_the_ground_is_safe(arena):
    run = airborne_run(arena, cell=5, until=DronePhase.DESCENDING, then_s=1.5)
    s = run.stack
    assert run.sim.positions_m[0, 2] < 0.12  # inside the touchdown height
    s.land_in_place(0)
    assert run.until(lambda: not s.flying(0), timeout_s=10)
    assert s.internal_errors == 0
