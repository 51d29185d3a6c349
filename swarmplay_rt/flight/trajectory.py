"""Jerk-limited, time-optimal trajectories with Ruckig, stepped online once per tick.

A flight is a short list of `Segment`s: climb to a transit altitude, transit level, descend, and
touch down slowly. A blended flight does not stop on the way: one segment takes it from the ground
to the transit altitude over its goal, the horizontal axes phase-synchronised (a straight line over
the ground) and the height time-optimal on its own (`per_dof_synchronization` Phase, Phase, No: the
climb is over well before the transit), and the descent takes over while the drone still moves
(`Segment.handoff_s`), shortly before it arrives over its goal: no stop at either corner. The
planner flies it where separation allows and falls back to the corners elsewhere.

Each drone owns one `Ruckig(3, 0.01)` instance; a segment is started by setting the Ruckig target,
and every tick `TrajectoryFollower.step` advances it by one period and writes the reference
position, velocity and acceleration into shared arrays. Replanning (a changed target, a hold) just
sets a new target from the current reference state: Ruckig recomputes a time-optimal trajectory
from there. `plan_duration_s` and `sample_plan` compute the same trajectories offline (Ruckig's
`calculate`, each segment from the state the one before hands over) for separation checks and for
the targets.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig, Synchronization, Trajectory

from swarmplay_rt.arena import Arena

# The touchdown reference ends this far below the resting height.
TOUCHDOWN_DEPTH_M = 0.05
# The follower's step (seconds): hand-over times are whole periods, so the online follower and the
# offline plans switch segments at the same instant.
PERIOD_S = 0.01
# A blended flight's horizontal axes arrive over the goal this long before its descent reaches the
# touchdown height (seconds): the drone has that long to settle over its spot before the touchdown
# is decided, still descending. The descent is flown on its own time-optimal profile, taken over
# from the moving climb (the horizontal braking goes on unchanged).
XY_LEAD_S = 0.3
# The slowest a blended descent comes down (m/s; at least the touchdown speed).
DESCENT_MIN_SPEED_M_S = 1.0
# A blended climb: the horizontal axes on one straight line, the height on its own.
_BLENDED_SYNC = [Synchronization.Phase, Synchronization.Phase, Synchronization.No]
# Its descent: every axis time-optimal on its own. Phase-synchronised horizontal axes would be
# stretched to the height's longer duration (Ruckig synchronises to the longest axis), creeping
# over the goal; each on its own they go on braking as before (within a few millimetres of the
# straight line) while the height comes down.
_BLENDED_DESCENT_SYNC = [Synchronization.No, Synchronization.No, Synchronization.No]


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
    blended: bool = False  # a climb that also transits: straight over the ground, the height on its own
    # The next segment starts this long (seconds, whole periods) after this one, from the moving
    # reference state (None: once this one has reached its target).
    handoff_s: float | None = None
    # The velocity the segment ends with at its target (m/s; a descent that flows into its
    # touchdown ends moving down at the touchdown speed). Zero: it ends at rest.
    end_velocity_m_s: Vec3 = (0.0, 0.0, 0.0)

    @property
    def ends_moving(self) -> bool:
        return any(self.end_velocity_m_s)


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
    climb_first_m: float = 0.0,
) -> list[Segment]:
    """Climb from start to transit_z, transit over the goal, descend, touch down on the goal
    (blended: climb and transit in one segment, the descent taken over while it moves; with
    climb_first_m > 0 the blended flight first climbs straight up that far and sets off over the
    ground still climbing: clear of drones resting near its start that the climb at once would
    pass too low).

    The descent does not stop: it ends just above the touchdown height moving down at the
    touchdown speed and flows into the touchdown, which the mission machine starts only with the
    drone over its spot (otherwise the drone stops at the touchdown height and aligns first).

    goal_surface_m: the point on the surface to land on (a cell centre, a pad centre).
    """
    v, a, j = limits_of(arena)
    vt, at, jt = limits_of(arena, vz_max=arena.touchdown_velocity_m_s)
    rest_z = float(goal_surface_m[2]) + arena.rest_offset_m
    gx, gy = float(goal_surface_m[0]), float(goal_surface_m[1])
    sx, sy = float(start_m[0]), float(start_m[1])
    descent_z = rest_z + arena.touchdown_height_m
    # The descent ends moving down at the touchdown speed, the shortest stop above the touchdown
    # height: a drone not over its spot there still stops at the touchdown height (where the
    # integrators learn) and aligns as from rest.
    vt_z = float(arena.touchdown_velocity_m_s)
    into_touchdown = (0.0, 0.0, -vt_z)
    decide_z = descent_z + stopping_distance_m(vt_z, a[2], j[2])
    descent = Segment(
        SegmentKind.DESCENT,
        (gx, gy, decide_z),
        v,
        a,
        j,
        onto_board=goal_on_board,
        end_velocity_m_s=into_touchdown,
    )
    if blended:
        climb = Segment(
            SegmentKind.CLIMB, (gx, gy, transit_z_m), v, a, j, onto_board=start_on_board, blended=True
        )
        flight = []
        state: _State = (list(map(float, start_m)), [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        if climb_first_m > 0.0:
            # It ends at its height moving up with no acceleration (the next takes over from
            # there): handed over in the middle of its own profile, at the acceleration limit, the
            # climb after it differed between the offline plan and the online follower by rounding
            # (Ruckig chose another profile: 0.4 m off the plan).
            up_z = float(start_m[2]) + climb_first_m
            up = Segment(
                SegmentKind.CLIMB,
                (sx, sy, up_z),
                v,
                a,
                j,
                onto_board=start_on_board,
                end_velocity_m_s=(0.0, 0.0, _climb_speed_m_s(climb_first_m, v[2], a[2], j[2])),
            )
            state = (list(up.target_m), list(up.end_velocity_m_s), [0.0, 0.0, 0.0])
            flight.append(up)
        descent, handoff_s = _blended_descent(state, climb, replace(descent, blended=True))
        flight.append(replace(climb, handoff_s=handoff_s))
    else:
        flight = [
            Segment(SegmentKind.CLIMB, (sx, sy, transit_z_m), v, a, j, onto_board=start_on_board),
            Segment(SegmentKind.TRANSIT, (gx, gy, transit_z_m), v, a, j),
        ]
    segs = [
        *flight,
        descent,
        # Aim below the surface: the drone meets it still descending at the touchdown speed, and the
        # landing is confirmed by mocap when the surface has stopped it.
        Segment(
            SegmentKind.TOUCHDOWN, (gx, gy, rest_z - touchdown_depth_m), vt, at, jt, onto_board=goal_on_board
        ),
    ]
    return segs


_State = tuple[list[float], list[float], list[float]]


def _climb_speed_m_s(height_m: float, max_v: float, max_a: float, max_j: float) -> float:
    """The speed a straight climb of height_m from rest ends with: about the most it can reach
    there, accelerating all the way (the jerk-limited profile, as `stopping_distance_m`, within
    0.9 of the height), at most 0.9 max_v (a state at a limit is left to rounding), in steps of
    0.05 m/s."""
    speed = 0.9 * max_v
    while speed > 0.05 and stopping_distance_m(speed, max_a, max_j) > 0.9 * height_m:
        speed -= 0.05
    return round(speed, 2)


def _blended_descent(start: _State, climb: Segment, descent: Segment) -> tuple[Segment, float]:
    """The descent of a blended flight and when the climb hands over to it (seconds from the
    climb's start, whole periods); start: the climb's initial position, velocity, acceleration.

    The descent reaches its end XY_LEAD_S after the horizontal axes have arrived over the goal,
    and is as slow as that leaves room for (down to the touchdown speed, from the climb's end at
    the earliest): a height that changes speed while the drone brakes changes the thrust under a
    tilt the attitude loop has not caught up with yet (about 0.15 s), and pushes the drone off
    its line by a centimetre or two; a steady descent does not."""
    otg = Ruckig(3)
    inp = InputParameter(3)
    zero = [0.0, 0.0, 0.0]
    _input(climb, *start, inp)
    tr = Trajectory(3)
    if otg.calculate(inp, tr) not in (Result.Working, Result.Finished):
        raise ValueError(f"Ruckig cannot plan the climb to {climb.target_m}")
    mins = tr.independent_min_durations
    climbed_s, xy_s = float(mins[2]), max(float(mins[0]), float(mins[1]))
    x, y, z = climb.target_m

    def down_s(seg: Segment) -> float:
        _input(seg, [x, y, z], zero, zero, inp)  # the height alone: already over the goal
        tr_down = Trajectory(3)
        if otg.calculate(inp, tr_down) not in (Result.Working, Result.Finished):
            raise ValueError(f"Ruckig cannot plan the descent to {seg.target_m}")
        return float(tr_down.duration)

    def with_speed(vz: float) -> Segment:
        v = descent.max_velocity_m_s
        return replace(descent, max_velocity_m_s=(v[0], v[1], vz))

    room_s = xy_s + XY_LEAD_S - climbed_s  # from the top of the climb to the descent's end
    fast = descent.max_velocity_m_s[2]
    slow = min(fast, max(abs(descent.end_velocity_m_s[2]), DESCENT_MIN_SPEED_M_S))
    if down_s(with_speed(fast)) >= room_s:
        vz = fast  # no room to spare: as fast as the limits allow
    elif down_s(with_speed(slow)) <= room_s:
        vz = slow
    else:  # the slowest speed that still fits (bisection; a descent's time falls with its speed)
        lo, hi = slow, fast
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if down_s(with_speed(mid)) <= room_s else (mid, hi)
        vz = hi
    descent = with_speed(vz)
    at_s = max(climbed_s, xy_s + XY_LEAD_S - down_s(descent))
    return descent, math.ceil(at_s / PERIOD_S - 1e-6) * PERIOD_S


def stopping_distance_m(speed_m_s: float, max_acc_m_s2: float, max_jerk_m_s3: float) -> float:
    """The shortest distance (metres) a jerk-limited axis moving at speed_m_s with no acceleration
    needs to come to rest: a triangular acceleration profile while sqrt(v j) <= a, else a
    trapezoid (the acceleration ramps in a / j)."""
    v = abs(speed_m_s)
    if v * max_jerk_m_s3 <= max_acc_m_s2 * max_acc_m_s2:
        return v * math.sqrt(v / max_jerk_m_s3)
    return v * v / (2.0 * max_acc_m_s2) + v * max_acc_m_s2 / (2.0 * max_jerk_m_s3)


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
    inp.target_velocity = list(seg.end_velocity_m_s)
    inp.target_acceleration = [0.0, 0.0, 0.0]
    inp.max_velocity = list(seg.max_velocity_m_s)
    inp.max_acceleration = list(seg.max_acceleration_m_s2)
    inp.max_jerk = list(seg.max_jerk_m_s3)
    inp.synchronization = Synchronization.Time
    if not seg.blended:
        inp.per_dof_synchronization = None
    else:
        inp.per_dof_synchronization = (
            _BLENDED_DESCENT_SYNC if seg.kind is SegmentKind.DESCENT else _BLENDED_SYNC
        )


def segment_trajectories(start_m: np.ndarray, segments: list[Segment]) -> list[tuple[Trajectory, float]]:
    """Offline Ruckig trajectories of the segments from rest at start_m, each with the time it is
    flown (seconds): its whole duration, or its `handoff_s` when the next one takes over from the
    moving state there (the last segment always runs to its end)."""
    otg = Ruckig(3)
    inp = InputParameter(3)
    p: list[float] = list(map(float, start_m))
    v: list[float] = [0.0, 0.0, 0.0]
    acc: list[float] = [0.0, 0.0, 0.0]
    out = []
    for k, seg in enumerate(segments):
        _input(seg, p, v, acc, inp)
        tr = Trajectory(3)
        res = otg.calculate(inp, tr)
        if res not in (Result.Working, Result.Finished):
            raise ValueError(f"Ruckig cannot plan {seg.kind.value} to {seg.target_m}: {res}")
        flown = float(tr.duration)
        if seg.handoff_s is not None and k + 1 < len(segments) and seg.handoff_s < flown:
            flown = float(seg.handoff_s)
            p, v, acc = (list(map(float, x)) for x in tr.at_time(flown)[:3])
        else:
            p, v, acc = list(seg.target_m), list(seg.end_velocity_m_s), [0.0, 0.0, 0.0]
        out.append((tr, flown))
    return out


def plan_duration_s(start_m: np.ndarray, segments: list[Segment]) -> float:
    """Time-optimal duration (seconds) of the segments under their limits (blended where they hand over)."""
    return float(sum(flown for _, flown in segment_trajectories(start_m, segments)))


def sample_plan(start_m: np.ndarray, segments: list[Segment], dt_s: float) -> np.ndarray:
    """Reference positions (K, 3) of the plan every dt_s from its start, the last at its end.
    The samples keep one time grid across the segments (sample k at k * dt_s from the start)."""
    rows = []
    begin_s = 0.0  # when the segment starts, from the plan's start
    for tr, flown in segment_trajectories(start_m, segments):
        first = math.ceil(begin_s / dt_s - 1e-9) * dt_s - begin_s
        for t in np.arange(first, flown, dt_s):
            rows.append(tr.at_time(float(t))[0])
        begin_s += flown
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
        self._steps = [0] * n_drones  # periods flown of the current segment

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
        self._steps[drone] = 0

    def handoff_due(self, drone: int) -> bool:
        """The current segment has been flown for its `handoff_s`: the next one may take over."""
        seg = self.segment[drone]
        return (
            seg is not None
            and seg.handoff_s is not None
            and self._steps[drone] * self.period_s >= seg.handoff_s - 1e-9
        )

    def stop(self, drone: int) -> None:
        self.segment[drone] = None
        self.finished[drone] = True
        self.ref_vel[drone] = 0.0
        self.ref_acc[drone] = 0.0
        self.ref_jerk[drone] = 0.0

    def step(self, drone: int) -> bool:
        """Advance one period; True once the segment's target is reached (at rest, or at its
        end velocity)."""
        if self.segment[drone] is None or self.finished[drone]:
            return True
        inp, out = self._inp[drone], self._out[drone]
        res = self._otg[drone].update(inp, out)
        self._steps[drone] += 1
        if res in (Result.Working, Result.Finished):
            self.ref_pos[drone] = out.new_position
            self.ref_vel[drone] = out.new_velocity
            self.ref_acc[drone] = out.new_acceleration
            self.ref_jerk[drone] = out.new_jerk
            out.pass_to_input(inp)
            if res == Result.Finished:
                self.finished[drone] = True
                seg = self.segment[drone]
                self.ref_vel[drone] = seg.end_velocity_m_s if seg is not None else 0.0
                self.ref_acc[drone] = 0.0
                self.ref_jerk[drone] = 0.0
            return bool(self.finished[drone])
        # Ruckig refused the input: stop where the reference is (the safety layer decides what next).
        self.error[drone] = True
        self.stop(drone)
        return True
