"""Assignment and scheduling: which drone answers a cell, and when each flight may start.

`Scheduler.choose_drone_for_cell` picks the drone; `Scheduler.schedule` plans a flight on every
transit layer, checks the candidates against every other planned flight and every resting drone
(`separation.first_clear_start`) and records the earliest clear one; `Scheduler.clear_to_start`
checks a flight again when its take-off slipped (a hand held it).
"""

from __future__ import annotations

import itertools
from collections.abc import Collection

import numpy as np

from swarmplay_rt.events import EventKind
from swarmplay_rt.flight.estimation import Health, SwarmEstimator
from swarmplay_rt.flight.separation import DT_S, PlannedFlight, first_clear_start, soonest_clear_end
from swarmplay_rt.flight.state import MISSION_CELL, DronePhase, SwarmState
from swarmplay_rt.flight.trajectory import Segment, SegmentKind, landing_plan, plan_duration_s, sample_plan
from swarmplay_rt.units import NS_PER_S

# A take-off this much later than planned (a hand held it) is checked against the plans again.
RECHECK_SLIP_S = 0.2
# A take-off this much off its planned start has moved for the flights checked against it.
MOVED_START_S = 0.02
# Planned flights keep this much more than the configured separation (tracking error).
PLAN_MARGIN_H_M = 0.04
PLAN_MARGIN_V_M = 0.1
# A start that is no longer clear is tried again this much later.
RETRY_START_NS = 250_000_000
# The shapes a flight to a cell is tried in, per layer: (blended, metres of straight climb before
# it sets off over the ground). The blended flight at once is the quickest; where it would pass
# too low over a drone resting near its start (on a pad, on a near cell), climbing a little first
# often clears it and still arrives well before the flight that stops at its corners
# (tools/response_breakdown.py).
CELL_SHAPES = ((True, 0.0), (True, 0.15), (True, 0.3), (True, 0.45), (False, 0.0))
# Flights home: blended, else cornered; the earliest clear start wins.
HOME_SHAPES = ((True, 0.0), (False, 0.0))
# A flight to a cell lifts off no sooner than this after its "drone coming" cue (given when the
# flight is commanded, or earlier: `warned_ns`): a person needs that long to see the cue before the
# drone moves.
TAKEOFF_WARNING_S = 0.81


class Scheduler:
    def __init__(self, state: SwarmState, est: SwarmEstimator, min_battery_v: float) -> None:
        self.s = state
        self.est = est
        self.min_battery_v = min_battery_v
        # Every flight is checked against the others' plans as they stood then; when one of those
        # moves in time (its take-off slipped: a hand held it, it waited for a clear start), the
        # version goes up, and a flight checked against an older version is checked again at its
        # take-off.
        self.plans_version = 0
        self._checked_at = [0] * state.n
        # The order flights were scheduled in (see `clear_to_start`).
        self._order = [0] * state.n
        self._no_start_told = [False] * state.n
        self._scheduled = 0
        self.layers_m = state.arena.cruise_layers_m()
        # Flights to a cell also try the low transit altitude first: it is clear
        # where the path passes no resting drone (the separation check decides), and it saves
        # most of the climb and the descent.
        low = state.arena.low_transit_altitude_m
        self.plan_layers_m = self.layers_m if low is None else np.concatenate(([low], self.layers_m))

    def choose_drone_for_cell(self, cell: int, exclude: Collection[int] = ()) -> int | None:
        """Nearest idle drone on its pad with a fresh pose, a link and enough battery (unknown
        battery counts, after every drone with a known good one); never one in `exclude`."""
        s, est = self.s, self.est
        target = s.arena.cell_center(cell)
        best: tuple[int, float, int] | None = None
        for i in range(s.n):
            if i in exclude:
                continue
            if s.phase[i] is not DronePhase.ON_PAD or est.health[i] != Health.FRESH:
                continue
            if not s.link_ok[i] or s.firmware_locked[i] or not s.near_pad(i, est.pos_m[i]):
                continue
            v = s.battery_v[i]
            if np.isfinite(v) and v < self.min_battery_v:
                continue
            rank = 0 if np.isfinite(v) else 1
            d = float(np.hypot(*(est.pos_m[i, :2] - target[:2])))
            key = (rank, d, i)
            if best is None or key < best:
                best = key
        return None if best is None else best[2]

    def start_point(self, i: int) -> np.ndarray:
        """Where a grounded drone's next flight starts: its estimate once seen, else its pad."""
        start: np.ndarray = self.est.pos_m[i] if self.s.seen_once[i] else self.s.ref_pos[i]
        return start.copy()

    def schedule(
        self,
        i: int,
        start: np.ndarray,
        goal_surface: np.ndarray,
        *,
        goal_on_board: bool,
        start_on_board: bool,
        mission: str,
        warned_ns: int | None = None,
    ) -> bool:
        """Plan drone i's flight from start to goal_surface on the first clear layer and start
        time; the drone then WAITs for it. False (and nothing changed) if none is clear."""
        s = self.s
        now_s = s.t_ns * 1e-9
        # Per layer, lowest first: the blended flight (climbing while it moves), the same after a
        # straight climb (a flight to a cell), then the one that climbs straight up first (clear
        # of more, slower). Home: the earliest clear start wins. To a cell: the clear start that
        # touches down soonest (the answer's touchdown is what the person waits for).
        # The low layer is for the answer to a move (one drone at a time); the drones going home
        # together keep to the cruise layers, where vertical separation backs up the horizontal
        # one (two returns on the low layer met in a 1 m/s gust: `--disturb gust_m_s=1.0`).
        to_cell = mission == MISSION_CELL
        layers = self.plan_layers_m if to_cell else self.layers_m
        shapes = CELL_SHAPES if to_cell else HOME_SHAPES
        cands: list[tuple[list[Segment], float, float]] = []  # segments, layer, climb first
        for z, (blended, climb_first_m) in itertools.product(layers, shapes):
            if climb_first_m > 0.0 and float(start[2]) + climb_first_m > float(z) - 0.1:
                continue  # as good as the climb straight up to the layer
            try:
                segs = landing_plan(
                    s.arena,
                    start,
                    goal_surface,
                    float(z),
                    goal_on_board=goal_on_board,
                    start_on_board=start_on_board,
                    blended=blended,
                    climb_first_m=climb_first_m,
                )
                cands.append((segs, float(z), climb_first_m))
            except ValueError as exc:  # Ruckig refused this layer's plan: try the others
                s.event(i, EventKind.NO_PLAN, f"no plan at layer {float(z):.2f} m ({exc})")
        if not cands:
            return False
        earliest_s = now_s
        plans: dict[int, PlannedFlight] = {}
        if to_cell:
            warned_s = now_s if warned_ns is None else min(now_s, warned_ns * 1e-9)
            earliest_s = max(now_s, warned_s + TAKEOFF_WARNING_S)
            # Quickest first (stable: lower layers first at equal duration), each sampled only
            # if it has to be checked.
            durations = [plan_duration_s(start, c[0]) for c in cands]
            order = sorted(range(len(cands)), key=lambda k: durations[k])
            cands = [cands[k] for k in order]

            def sampled(k: int) -> PlannedFlight:
                plans[k] = self.planned(i, start, cands[k][0], cands[k][1], earliest_s)
                return plans[k]

            found = soonest_clear_end(
                [durations[k] for k in order],
                self._others(i),
                self._static_positions(i),
                *self.plan_sep(),
                plan=sampled,
                now_s=earliest_s,
            )
        else:
            plans = {k: self.planned(i, start, c[0], c[1], now_s) for k, c in enumerate(cands)}
            found = first_clear_start(
                list(plans.values()),
                self._others(i),
                self._static_positions(i),
                *self.plan_sep(),
                now_s=earliest_s,
            )
        if found is None:
            if not self._no_start_told[i]:  # a flight asked for again every tick is told once
                self._no_start_told[i] = True
                s.event(i, EventKind.NO_CLEAR_START, "no clear start found")
            return False
        self._no_start_told[i] = False
        k, t0 = found
        segs, _, climb_first_m = cands[k]
        plan = plans[k]
        s.plans[i] = plan
        self._checked_at[i] = self.plans_version
        self._scheduled += 1
        self._order[i] = self._scheduled
        s.segs[i] = list(segs)
        s.final_segs[i] = [seg for seg in segs if seg.kind in (SegmentKind.DESCENT, SegmentKind.TOUCHDOWN)]
        s.mission[i] = mission
        s.start_after_ns[i] = round(t0 * NS_PER_S)
        s.mission_start_ns[i] = s.t_ns
        s.mission_end_ns[i] = 0
        # The time-optimal reference: the same path flown rest to rest, touching down at the resting height.
        exact = landing_plan(
            s.arena,
            start,
            goal_surface,
            plan.layer_z_m,
            goal_on_board=goal_on_board,
            touchdown_depth_m=0.0,
            blended=segs[0].blended or climb_first_m > 0.0,
            climb_first_m=climb_first_m,
        )
        try:
            s.planned_duration_s[i] = plan_duration_s(start, exact)
        except ValueError:
            s.planned_duration_s[i] = np.nan
        s.phase[i] = DronePhase.WAITING
        s.event(
            i,
            EventKind.SCHEDULED,
            f"scheduled ({mission}) at layer {plan.layer_z_m:.2f} m, start in {t0 - now_s:.2f} s",
        )
        return True

    def clear_to_start(self, i: int, t_ns: int) -> bool:
        """At its take-off: is the drone's flight still clear of the others? A flight whose start
        slipped, or that was checked before another flight's start slipped, is checked again; one
        no longer clear is retried a little later."""
        s = self.s
        plan = s.plans[i]
        now_s = t_ns * 1e-9
        if plan is None:
            return True
        slipped = now_s - plan.t0_s > RECHECK_SLIP_S
        if slipped or self._checked_at[i] != self.plans_version:
            found = first_clear_start(
                [plan],
                self._ahead_of(i),
                self._static_positions(i),
                *self.plan_sep(),
                now_s=now_s,
                max_delay_s=0.0,
            )
            if found is None:
                s.start_after_ns[i] = t_ns + RETRY_START_NS
                plan.t0_s = now_s + RETRY_START_NS / NS_PER_S
                self.plans_version += 1  # it starts later than the others were checked against
                self._checked_at[i] = self.plans_version
                return False
        if abs(now_s - plan.t0_s) > MOVED_START_S:
            self.plans_version += 1  # the others were checked against the start it had
        plan.t0_s = now_s  # the others' checks see the flight as it really starts
        self._checked_at[i] = self.plans_version
        return True

    def replanned(self) -> None:
        """A flying drone's plan was replaced: every flight still to take off is checked again."""
        self.plans_version += 1

    def planned(self, i: int, start: np.ndarray, segs: list[Segment], z: float, t0_s: float) -> PlannedFlight:
        samples = sample_plan(start, segs, DT_S)
        level = [seg for seg in segs if seg.kind is SegmentKind.TRANSIT]
        end = (level[0] if level else segs[-1]).target_m[:2]
        transit = np.array([start[:2], end], dtype=float)
        return PlannedFlight(drone=i, t0_s=t0_s, samples_m=samples, layer_z_m=z, transit_xy=transit)

    def plan_sep(self) -> tuple[float, float]:
        """Separations the plans keep: the configured ones plus a margin for tracking error."""
        a = self.s.arena
        return a.separation_horizontal_m + PLAN_MARGIN_H_M, a.separation_vertical_m + PLAN_MARGIN_V_M

    def _ahead_of(self, i: int) -> list[PlannedFlight]:
        """The plans drone i's slipped take-off must keep clear of: every flight in the air and
        every one waiting that was scheduled before it. One scheduled after it checks itself against
        i again at its own take-off (its check is older than i's new start); were each waiting
        flight checked against all the others, flights held together and released together
        could push each other's starts on for ever, each retried clear of the others' last retry."""
        s = self.s
        return [
            p
            for j, p in enumerate(s.plans)
            if p is not None
            and j != i
            and not (s.phase[j] is DronePhase.WAITING and self._order[j] > self._order[i])
        ]

    def _others(self, i: int) -> list[PlannedFlight]:
        return [p for j, p in enumerate(self.s.plans) if p is not None and j != i]

    def _static_positions(self, exclude: int) -> np.ndarray:
        s = self.s
        rows = [
            self.est.pos_m[j] if s.seen_once[j] else s.ref_pos[j]
            for j in range(s.n)
            if j != exclude and s.plans[j] is None  # resting, or flying without a recorded plan
        ]
        return np.array(rows) if rows else np.zeros((0, 3))
