"""Jerk-limited, time-optimal trajectories with Ruckig, stepped online once per tick.

A flight is a short list of `Segment`s flown rest to rest: climb straight up to a transit altitude,
transit level, descend, and touch down slowly. A blended flight climbs while it moves: one segment
takes it from the ground to the transit altitude over its goal, each axis time-optimal on its own
(Ruckig's `Synchronization.No`: the climb is over well before the transit), so it does not stop at
the corner; the planner flies it where separation allows and falls back to the corners elsewhere.
Each drone owns one `Ruckig(3, 0.01)` instance; a
segment is started by setting the Ruckig target, and every tick `TrajectoryFollower.step` advances
it by one period and writes the reference position, velocity and acceleration into shared arrays.
Replanning (a changed target, a hold) just sets a new target from the current reference state:
Ruckig recomputes a time-optimal trajectory from there. `plan_duration_s` and `sample_plan` compute
the same trajectories offline (Ruckig's `calculate`) for separation checks and for the targets.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig, Synchronization, Trajectory

from swarmplay_rt.arena import Arena

# The touchdown reference ends this far below the resting height.
TOUCHDOWN_DEPTH_M = 0.05


class SegmentKind(Enum):
    CLIMB = "climb"  # a take-off: straight up from where the drone is
    TRANSIT = "transit"  # level, at a transit altitude
    DESCENT = "descent"  # straight down, to just above the landing surface
    TOUCHDOWN = "touchdown"  # the last few centimetres, slow, into the surface
    HOLD = "hold"  # brake and stay (a replanned stop)


Vec3 = tuple[float, float, float]


def vec3(values: Sequence[float]) -> Vec3:
    """Three floats (x, y, z) as a tuple."""
    x, y, z = values
    return (float(x), float(y), float(z))


@dataclass(frozen=True)
class Segment:
    kind: SegmentKind
    target_m: Vec3
    max_velocity_m_s: Vec3
    max_acceleration_m_s2: Vec3
    max_jerk_m_s3: Vec3
    onto_board: bool = False  # a descent / touchdown onto a board cell (held while a hand is there)
    blended: bool = False  # a climb that also transits, each axis on its own time-optimal profile


def limits_of(arena: Arena, *, vz_max: float | None = None) -> tuple[Vec3, Vec3, Vec3]:
    """Velocity, acceleration and jerk limits (m/s, m/s2, m/s3 per axis), vertical speed capped."""
    v = arena.max_velocity_m_s.tolist()
    if vz_max is not None:
        v[2] = min(v[2], vz_max)
    return vec3(v), vec3(arena.max_acceleration_m_s2.tolist()), vec3(arena.max_jerk_m_s3.tolist())


def landing_plan(
    arena: Arena,
    start_m: np.ndarray,
    goal_surface_m: np.ndarray,
    transit_z_m: float,
    *,
    goal_on_board: bool,
    start_on_board: bool = False,
    touchdown_depth_m: float = TOUCHDOWN_DEPTH_M,
    blended: bool = False,
) -> list[Segment]:
    """Climb from start to transit_z, transit over the goal, descend, touch down on the goal
    (blended: climb and transit in one segment).

    goal_surface_m: the point on the surface to land on (a cell centre, a pad centre).
    """
    v, a, j = limits_of(arena)
    vt, at, jt = limits_of(arena, vz_max=arena.touchdown_velocity_m_s)
    rest_z = float(goal_surface_m[2]) + arena.rest_offset_m
    gx, gy = float(goal_surface_m[0]), float(goal_surface_m[1])
    sx, sy = float(start_m[0]), float(start_m[1])
    if blended:
        flight = [
            Segment(
                SegmentKind.CLIMB, (gx, gy, transit_z_m), v, a, j, onto_board=start_on_board, blended=True
            )
        ]
    else:
        flight = [
            Segment(SegmentKind.CLIMB, (sx, sy, transit_z_m), v, a, j, onto_board=start_on_board),
            Segment(SegmentKind.TRANSIT, (gx, gy, transit_z_m), v, a, j),
        ]
    segs = [
        *flight,
        Segment(
            SegmentKind.DESCENT,
            (gx, gy, rest_z + arena.touchdown_height_m),
            v,
            a,
            j,
            onto_board=goal_on_board,
        ),
        # Aim below the surface: the drone meets it still descending at the touchdown speed, and the
        # landing is confirmed by mocap when the surface has stopped it.
        Segment(
            SegmentKind.TOUCHDOWN, (gx, gy, rest_z - touchdown_depth_m), vt, at, jt, onto_board=goal_on_board
        ),
    ]
    return segs


def descend_in_place_plan(arena: Arena, pos_m: np.ndarray) -> list[Segment]:
    """Straight down from where the drone is to the surface below it (held while a hand is over
    the board, when that surface is the board)."""
    v, a, j = limits_of(arena, vz_max=0.5)
    vt, at, jt = limits_of(arena, vz_max=arena.touchdown_velocity_m_s)
    x, y = float(pos_m[0]), float(pos_m[1])
    rest_z = float(arena.surface_z(np.array([[x, y]]))[0]) + arena.rest_offset_m
    half = arena.board_size_m / 2.0
    board = bool(np.all(np.abs(np.array([x, y]) - arena.board_center_m) <= half + 0.1))
    segs = []
    if float(pos_m[2]) > rest_z + arena.touchdown_height_m:
        segs.append(
            Segment(SegmentKind.DESCENT, (x, y, rest_z + arena.touchdown_height_m), v, a, j, onto_board=board)
        )
    segs.append(
        Segment(SegmentKind.TOUCHDOWN, (x, y, rest_z - TOUCHDOWN_DEPTH_M), vt, at, jt, onto_board=board)
    )
    return segs


def _input(
    seg: Segment,
    p: np.ndarray | Sequence[float],
    v: np.ndarray | Sequence[float],
    a: np.ndarray | Sequence[float],
    inp: InputParameter,
) -> None:
    inp.current_position = p.tolist() if isinstance(p, np.ndarray) else list(p)
    inp.current_velocity = v.tolist() if isinstance(v, np.ndarray) else list(v)
    inp.current_acceleration = a.tolist() if isinstance(a, np.ndarray) else list(a)
    inp.target_position = list(seg.target_m)
    inp.target_velocity = [0.0, 0.0, 0.0]
    inp.target_acceleration = [0.0, 0.0, 0.0]
    inp.max_velocity = list(seg.max_velocity_m_s)
    inp.max_acceleration = list(seg.max_acceleration_m_s2)
    inp.max_jerk = list(seg.max_jerk_m_s3)
    inp.synchronization = Synchronization.No if seg.blended else Synchronization.Time


def segment_trajectories(start_m: np.ndarray, segments: list[Segment]) -> list[Trajectory]:
    """Offline Ruckig trajectories of the segments, flown rest to rest from start_m."""
    otg = Ruckig(3)
    inp = InputParameter(3)
    zero = [0.0, 0.0, 0.0]
    p = list(map(float, start_m))
    out = []
    for seg in segments:
        _input(seg, p, zero, zero, inp)
        tr = Trajectory(3)
        res = otg.calculate(inp, tr)
        if res not in (Result.Working, Result.Finished):
            raise ValueError(f"Ruckig cannot plan {seg.kind.value} to {seg.target_m}: {res}")
        out.append(tr)
        p = list(seg.target_m)
    return out


def plan_duration_s(start_m: np.ndarray, segments: list[Segment]) -> float:
    """Time-optimal duration (seconds) of the segments flown rest to rest under their limits."""
    return float(sum(tr.duration for tr in segment_trajectories(start_m, segments)))


def sample_plan(start_m: np.ndarray, segments: list[Segment], dt_s: float) -> np.ndarray:
    """Reference positions (K, 3) of the plan every dt_s from its start, the last at its end."""
    rows = []
    for tr in segment_trajectories(start_m, segments):
        d = tr.duration
        for t in np.arange(0.0, d, dt_s):
            rows.append(tr.at_time(float(t))[0])
    rows.append(list(segments[-1].target_m) if segments else list(map(float, start_m)))
    return np.asarray(rows, dtype=float)


class TrajectoryFollower:
    """One Ruckig instance per drone, stepped once per tick; writes into (n, 3) reference arrays."""

    def __init__(
        self,
        n_drones: int,
        period_s: float,
        *,
        ref_pos: np.ndarray,
        ref_vel: np.ndarray,
        ref_acc: np.ndarray,
        ref_jerk: np.ndarray,
    ) -> None:
        self.n = n_drones
        self.period_s = period_s
        self.ref_pos, self.ref_vel, self.ref_acc, self.ref_jerk = ref_pos, ref_vel, ref_acc, ref_jerk
        self._otg = [Ruckig(3, period_s) for _ in range(n_drones)]
        self._inp = [InputParameter(3) for _ in range(n_drones)]
        self._out = [OutputParameter(3) for _ in range(n_drones)]
        self.segment: list[Segment | None] = [None] * n_drones
        self.finished = np.ones(n_drones, dtype=bool)
        self.error = np.zeros(n_drones, dtype=bool)

    def start(self, drone: int, seg: Segment, *, from_rest_at: np.ndarray | None = None) -> None:
        """Fly seg from the drone's current reference state (or from rest at a given point)."""
        if from_rest_at is not None:
            self.ref_pos[drone] = from_rest_at
            self.ref_vel[drone] = 0.0
            self.ref_acc[drone] = 0.0
            self.ref_jerk[drone] = 0.0
        _input(seg, self.ref_pos[drone], self.ref_vel[drone], self.ref_acc[drone], self._inp[drone])
        self.segment[drone] = seg
        self.finished[drone] = False
        self.error[drone] = False

    def stop(self, drone: int) -> None:
        self.segment[drone] = None
        self.finished[drone] = True
        self.ref_vel[drone] = 0.0
        self.ref_acc[drone] = 0.0
        self.ref_jerk[drone] = 0.0

    def step(self, drone: int) -> bool:
        """Advance one period; True once the segment's target is reached (at rest)."""
        if self.segment[drone] is None or self.finished[drone]:
            return True
        inp, out = self._inp[drone], self._out[drone]
        res = self._otg[drone].update(inp, out)
        if res in (Result.Working, Result.Finished):
            self.ref_pos[drone] = out.new_position
            self.ref_vel[drone] = out.new_velocity
            self.ref_acc[drone] = out.new_acceleration
            self.ref_jerk[drone] = out.new_jerk
            out.pass_to_input(inp)
            if res == Result.Finished:
                self.finished[drone] = True
                self.ref_vel[drone] = 0.0
                self.ref_acc[drone] = 0.0
                self.ref_jerk[drone] = 0.0
            return bool(self.finished[drone])
        # Ruckig refused the input: stop where the reference is (the safety layer decides what next).
        self.error[drone] = True
        self.stop(drone)
        return True
