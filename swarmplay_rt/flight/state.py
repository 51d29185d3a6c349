"""The swarm's per-drone flight state, shared by the stages of the flight step.

`SwarmState` holds what the scheduler, the mission machine and the supervisor read and write
about each drone (phase, mission, plans, segments, holds, blind landing, the reference arrays),
plus the bounded ring of typed events. It does no work of its own beyond small geometric
questions about where a drone rests.
"""

from __future__ import annotations

from collections import deque
from enum import Enum

import numpy as np

from swarmplay_rt.arena import Arena
from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.flight.separation import PlannedFlight
from swarmplay_rt.flight.trajectory import Segment


class DronePhase(Enum):
    ON_PAD = "on_pad"  # resting on its pad, motors off
    WAITING = "waiting"  # a flight is scheduled; waiting for its clear start (or a hand to leave)
    TAKING_OFF = "taking_off"
    TRANSIT = "transit"
    DESCENDING = "descending"  # descending onto (and touching down on) the cell
    LANDED = "landed"  # on a cell, motors off, confirmed by mocap
    RETURNING = "returning"  # flying back to its pad
    HOLDING = "holding"  # stopped in the air (hand over the board, stale pose, separation)
    LANDING_IN_PLACE = "landing_in_place"
    DOWN = "down"  # resting away from its pad and the cells (landed in place, or found there)
    FAULT = "fault"  # motors stopped: emergency stop, tumble, geofence breach, lost pose on the ground


# Tuples, not sets: membership by identity, without hashing an Enum member in Python code (the
# tick asks this many times per drone).
GROUNDED = (DronePhase.ON_PAD, DronePhase.WAITING, DronePhase.LANDED, DronePhase.DOWN, DronePhase.FAULT)
# Grounded with nothing scheduled: their attitude and safety conditions are not looked at.
RESTING = (DronePhase.ON_PAD, DronePhase.LANDED, DronePhase.DOWN, DronePhase.FAULT)

# What a flight is for.
MISSION_CELL = "cell"
MISSION_PAD = "pad"
MISSION_HERE = "here"
MISSION_POINT = "point"

# Hold reasons (bit flags).
HOLD_HAND = 1
HOLD_POSE = 2
HOLD_SEPARATION = 4

HOLD_KIND = {
    HOLD_HAND: EventKind.HOLD_HAND,
    HOLD_POSE: EventKind.HOLD_POSE,
    HOLD_SEPARATION: EventKind.HOLD_SEPARATION,
}
HOLD_TEXT = {HOLD_HAND: "hand over the board", HOLD_POSE: "pose stale", HOLD_SEPARATION: "separation"}


class SwarmState:
    """Per-drone state of n drones in an arena (drone k belongs to pad k)."""

    def __init__(self, arena: Arena, n: int) -> None:
        self.arena = arena
        self.n = n
        self.t_ns = 0
        self.hold_takeoffs = False
        self.phase: list[DronePhase] = [DronePhase.ON_PAD] * n
        self.mission: list[str | None] = [None] * n
        self.goal_cell: list[int | None] = [None] * n
        self.cell_of: list[int | None] = [None] * n  # cell the drone rests on
        self.segs: list[list[Segment]] = [[] for _ in range(n)]
        self.final_segs: list[list[Segment]] = [[] for _ in range(n)]
        self.plans: list[PlannedFlight | None] = [None] * n
        self.start_after_ns = np.zeros(n, dtype=np.int64)
        self.hold: list[int] = [0] * n  # hold reasons (bit flags) per drone
        self.blind = np.zeros(n, dtype=bool)
        self.blind_until_ns = np.zeros(n, dtype=np.int64)
        self.confirm = np.zeros(n, dtype=np.int64)
        self.touchdown_since_ns = np.zeros(n, dtype=np.int64)
        self.fault_reason: list[str | None] = [None] * n
        self.mission_start_ns = np.zeros(n, dtype=np.int64)
        self.mission_end_ns = np.zeros(n, dtype=np.int64)
        self.takeoff_ns = np.zeros(n, dtype=np.int64)
        # When the last flight's descent began, it came over its spot (the descent's reference at
        # rest there), and its touchdown began (loop time, ns; 0: not yet): where its time went.
        self.descent_ns = np.zeros(n, dtype=np.int64)
        self.over_goal_ns = np.zeros(n, dtype=np.int64)
        self.touchdown_start_ns = np.zeros(n, dtype=np.int64)
        self.planned_duration_s = np.zeros(n)
        self.seen_once = np.zeros(n, dtype=bool)
        self.flying_mask = np.zeros(n, dtype=bool)
        # The trajectory reference: position, velocity, acceleration, jerk (metres, seconds).
        self.ref_pos = np.zeros((n, 3))
        self.ref_vel = np.zeros((n, 3))
        self.ref_acc = np.zeros((n, 3))
        self.ref_jerk = np.zeros((n, 3))
        # Attitude from mocap and the radio's view of each drone.
        self.yaw_rad = np.zeros(n)
        self.tilt_rad = np.zeros(n)
        self.link_ok = np.ones(n, dtype=bool)
        # The firmware is taken to be locked (silent past its watchdog in flight): not flown until
        # restarted (flight/supervisor.py).
        self.firmware_locked = np.zeros(n, dtype=bool)
        self.battery_v = np.full(n, np.nan)
        self.rest_z_pad = arena.pads_m[:n, 2] + arena.rest_offset_m
        self.events: deque[Event] = deque(maxlen=256)
        for i in range(n):
            self.ref_pos[i] = arena.pads_m[i] + (0.0, 0.0, arena.rest_offset_m)

    def event(self, i: int, kind: EventKind, text: str) -> None:
        self.events.append(Event(self.t_ns, i, kind, text))

    def clear_mission(self, i: int) -> None:
        """Forget the drone's plan, segments, goal and holds."""
        self.plans[i] = None
        self.segs[i] = []
        self.mission[i] = None
        self.goal_cell[i] = None
        self.hold[i] = 0

    def near_pad(self, i: int, p: np.ndarray) -> bool:
        pad = self.arena.pads_m[i]
        return bool(
            np.hypot(*(p[:2] - pad[:2])) <= self.arena.pad_radius_m and abs(p[2] - self.rest_z_pad[i]) < 0.05
        )

    def on_board(self, p: np.ndarray) -> bool:
        half = self.arena.board_size_m / 2.0
        return bool(np.all(np.abs(p[:2] - self.arena.board_center_m) <= half))

    def cell_under(self, p: np.ndarray) -> int | None:
        d = np.hypot(*(self.arena.cells_m[:, :2] - p[:2]).T)
        k = int(np.argmin(d))
        return k + 1 if d[k] < 0.1 else None

    def resting_phase(self, i: int, p: np.ndarray) -> DronePhase:
        """ON_PAD, LANDED or DOWN by where a drone rests (sets cell_of)."""
        self.cell_of[i] = self.cell_under(p)
        if self.near_pad(i, p):
            return DronePhase.ON_PAD
        return DronePhase.LANDED if self.cell_of[i] is not None else DronePhase.DOWN
