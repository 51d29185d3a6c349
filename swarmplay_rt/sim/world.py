"""The simulated world: physics, mocap and radio of a swarm, stepped by the simulated clock.

    sim = SwarmSim(arena, n_drones, np.random.default_rng(seed))
    clock.add_listener(sim.advance_to)     # simulated time drives the physics
    mocap, radio = sim.mocap, sim.radio    # the MocapPort and RadioPort adapters

Truth for tests and the camera renderer: `positions_m`, `velocities_m_s`, `motors_on`, `airborne`,
`collisions` (pairs whose centres came closer than the arena's collision radius, counted once per
approach), `min_separation_m` (smallest centre distance seen with at least one drone airborne),
`separation_violations` (ticks with a pair inside both separation distances, one airborne),
`geofence_violations` (a drone leaving the geofence, counted once per exit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmplay_rt.arena import Arena
from swarmplay_rt.sim import crazyflie_model as cf
from swarmplay_rt.sim.disturbances import DisturbanceField, Disturbances
from swarmplay_rt.sim.mocap import SimMocap
from swarmplay_rt.sim.physics import GRAVITY_M_S2, QuadrotorPhysics
from swarmplay_rt.sim.radio import SimRadio
from swarmplay_rt.sim.thrust import FULL_THRUST_N
from swarmplay_rt.units import NS_PER_MS

FAULT_KINDS = ("occlusion", "link_loss", "battery_sag", "gust", "tumble")

# Up to this many drones the pairs are checked in plain floats; more, in arrays.
PAIRS_IN_FLOATS_MAX_DRONES = 8

BATTERY_FULL_V = 4.15
BATTERY_EMPTY_V = cf.BATTERY_EMPTY_V
# The drain of a drone at the nominal hover: 2.1 A from 250 mAh over 1.2 V (crazyflie_model).
DRAIN_V_PER_S_AT_HOVER = cf.HOVER_CURRENT_A / 3600.0 * cf.BATTERY_V_PER_AH


@dataclass(slots=True)
class _ScheduledFault:
    """A fault of `schedule_fault` on its way: state 0 waiting, 1 applied, 2 over (lasting kinds)."""

    start_ns: int
    end_ns: int
    kind: str
    drone: int
    magnitude: float
    state: int = 0


class SwarmSim:
    """N simulated Crazyflies in the arena; drone k starts at rest on pad k (0-based)."""

    def __init__(
        self,
        arena: Arena,
        n_drones: int,
        rng: np.random.Generator,
        *,
        start_ns: int = 0,
        physics_dt_ns: int = 1_000_000,
        mocap_period_ns: int = 10_000_000,
        battery_v: np.ndarray | float = BATTERY_FULL_V,
        drain_v_per_s_at_hover: float = DRAIN_V_PER_S_AT_HOVER,
        # keyword arguments of SimMocap and QuadrotorPhysics, passed on to them (typed there)
        mocap_options: dict[str, Any] | None = None,
        physics_options: dict[str, Any] | None = None,
        disturbances: Disturbances | None = None,
    ) -> None:
        if n_drones > arena.n_pads:
            raise ValueError(f"{n_drones} drones but only {arena.n_pads} pads in the arena")
        self.arena = arena
        self.n = n_drones
        self.t_ns = int(start_ns)
        self.physics_dt_ns = int(physics_dt_ns)
        self.mocap_period_ns = int(mocap_period_ns)
        self.physics = QuadrotorPhysics(arena, n_drones, rng, **(physics_options or {}))
        d = disturbances or Disturbances()
        self.disturbances = d
        if d.battery_v is not None:
            battery_v = d.battery_v
        self.battery_v = np.broadcast_to(np.asarray(battery_v, dtype=float), (n_drones,)).copy()
        self.drain_v_per_s_at_hover = drain_v_per_s_at_hover
        mocap_kw = dict(mocap_options or {})
        if d.mocap_noise_mm is not None:
            mocap_kw["noise_m"] = d.mocap_noise_mm * 1e-3
        if d.mocap_latency_ms is not None:
            mocap_kw["latency_ns"] = round(d.mocap_latency_ms * NS_PER_MS)
        self.mocap = SimMocap(n_drones, rng, **mocap_kw)
        # Disturbances draw from their own generator, made only when some are asked for (the
        # undisturbed rig of a seed stays the same).
        d_rng = np.random.default_rng(int(rng.integers(2**63))) if d.asked() else None
        self.radio = SimRadio(
            self.physics,
            self.physics.supply_v,
            loss_prob=d.radio_loss,
            latency_ns=round(d.radio_latency_ms * NS_PER_MS),
            rng=d_rng,
        )
        if d.trim_deg is not None and d_rng is not None:
            angle = d_rng.uniform(0.0, 2.0 * math.pi, n_drones)
            mag = math.radians(d.trim_deg)
            self.physics.trim_rad[:] = np.stack([mag * np.cos(angle), mag * np.sin(angle)], axis=1)
        if d.mass_g is not None:
            self.physics.set_mass(d.mass_g * 1e-3)
        self.air = DisturbanceField(n_drones, d, d_rng) if d_rng is not None else None
        self.physics.supply_v[:] = self.battery_v
        self.physics.vbat_filtered[:] = self.battery_v
        for i in range(n_drones):
            self.physics.place_at_rest(i, arena.pads_m[i])
        self.physics.update_floor()
        self._next_frame_ns = self.t_ns
        self._latched_ns = -1
        self._faults: list[_ScheduledFault] = []
        self.faults_applied: list[tuple[int, str, int]] = []
        self.collisions = 0
        self.geofence_violations = 0
        self.separation_violations = 0
        self.min_separation_m = np.inf
        self._close_pairs = [[False] * n_drones for _ in range(n_drones)]  # [i][j], i < j
        self._close_matrix = np.zeros((n_drones, n_drones), dtype=bool)  # both halves (many drones)
        self._outside = [False] * n_drones
        self._accounted_pos = [[math.nan] * 3 for _ in range(n_drones)]
        self._scaled_v = np.full(n_drones, np.nan)
        # Per drone: its last battery period, motors stopped, left every voltage as it was.
        self._battery_settled = [False] * n_drones
        self.max_speed_m_s = 0.0
        self._capture_due()

    # -- truth ---------------------------------------------------------------------------------
    @property
    def positions_m(self) -> np.ndarray:
        return self.physics.pos_m

    @property
    def velocities_m_s(self) -> np.ndarray:
        return self.physics.vel_m_s

    @property
    def attitudes_rad(self) -> np.ndarray:
        return self.physics.att_rad

    @property
    def motors_on(self) -> np.ndarray:
        return self.physics.motors_on()

    @property
    def airborne(self) -> np.ndarray:
        return ~self.physics.in_contact

    def place_drone(self, drone: int, xy: np.ndarray) -> None:
        """Put a drone at rest somewhere else (start-up recovery scenarios)."""
        self.physics.place_at_rest(drone, np.asarray((xy[0], xy[1], 0.0)))
        self.physics.update_floor()
        self.mocap.restart()
        self._capture_due()

    def new_game(self) -> None:
        """A new game on the rig: the draft, if any, blows from a new direction."""
        if self.air is not None:
            self.air.new_game()

    # -- faults --------------------------------------------------------------------------------
    def schedule_fault(
        self, kind: str, drone: int, start_ns: int, duration_ns: int = 0, magnitude: float = 1.0
    ) -> None:
        """Inject a fault on the simulated rig at a given time (applied on the mocap period):
        occlusion (mocap does not see the drone) and link_loss (nothing reaches it) last
        duration_ns; battery_sag drops its battery by `magnitude` volts; gust adds `magnitude` m/s
        sideways; tumble flips it."""
        if kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault {kind!r}; known: {', '.join(FAULT_KINDS)}")
        if not 0 <= drone < self.n:
            raise ValueError(f"no drone {drone}")
        self._faults.append(
            _ScheduledFault(
                int(start_ns), int(start_ns) + int(duration_ns), kind, int(drone), float(magnitude)
            )
        )
        self._faults.sort(key=lambda f: f.start_ns)

    def _apply_faults(self) -> None:
        t = self.t_ns
        for f in self._faults:
            kind, d, mag = f.kind, f.drone, f.magnitude
            if f.state == 0 and t >= f.start_ns:
                f.state = 1
                self.faults_applied.append((t, kind, d))
                if kind == "occlusion":
                    self.mocap.blocked[d] = True
                elif kind == "link_loss":
                    self.radio.link_up[d] = False
                elif kind == "battery_sag":
                    self.battery_v[d] -= mag
                elif kind == "gust":
                    self.physics.vel_m_s[d, 0] += mag
                elif kind == "tumble":
                    self.physics.att_rad[d, 0] = np.pi * 0.9
            if f.state == 1 and t >= f.end_ns and kind in ("occlusion", "link_loss"):
                f.state = 2
                if kind == "occlusion":
                    self.mocap.blocked[d] = False
                else:
                    self.radio.link_up[d] = True

    # -- time ----------------------------------------------------------------------------------
    def advance_to(self, t_ns: int) -> None:
        """Integrate from the current time to t_ns with the latest setpoints (a clock listener).

        The physics steps at `physics_dt_ns`; the steps up to the next mocap frame (one latch
        period of the commands) are integrated together."""
        phys = self.physics
        dt_ns = self.physics_dt_ns
        dt_s = dt_ns * 1e-9
        while self.t_ns + dt_ns <= t_ns:
            if self._latched_ns != self._next_frame_ns:
                if self.radio.latency_ns:
                    self.radio.deliver_due(self.t_ns)
                phys.latch_commands(self.t_ns)
                self._latched_ns = self._next_frame_ns
            to_frame = max(1, -(-(self._next_frame_ns - self.t_ns) // dt_ns))
            steps = min(to_frame, (t_ns - self.t_ns) // dt_ns)
            phys.advance(dt_s, steps)
            self.t_ns += steps * dt_ns
            if self.t_ns >= self._next_frame_ns:
                self._after_frame_period()

    def _after_frame_period(self) -> None:
        phys = self.physics
        if self._faults:
            self._apply_faults()
        phys.update_floor()
        # (lists compare as the arrays would elementwise: a NaN never equals)
        if phys.active.size or self.battery_v.tolist() != self._scaled_v.tolist():
            self._battery_period(self.mocap_period_ns * 1e-9)
        if self.air is not None and self.air.active:
            self.air.acceleration(self.mocap_period_ns * 1e-9, ~phys.in_contact, phys.ext_acc_m_s2)
        self._account()
        self._capture_due()

    def _battery_period(self, period_s: float) -> None:
        """The battery over one period: the current the motors draw (momentum theory: power, and
        so current, grows as thrust to the 3/2, 2.1 A at the nominal hover), the voltage under load
        that the firmware measures (open-circuit voltage less the current times the internal
        resistance), the firmware's low-pass of it (stabilizer.c:211) and the charge used."""
        phys = self.physics
        keep = math.exp(-period_s / cf.VBAT_FILTER_TAU_S)
        drain = (
            self.drain_v_per_s_at_hover / DRAIN_V_PER_S_AT_HOVER * (period_s / 3600.0) * cf.BATTERY_V_PER_AH
        )
        floor_v = BATTERY_EMPTY_V - 0.2
        battery = self.battery_v.tolist()
        supply = phys.supply_v.tolist()
        filtered = phys.vbat_filtered.tolist()
        resistance = phys.internal_resistance_ohm.tolist()
        scaled = self._scaled_v.tolist()
        settled = self._battery_settled
        for i, tf in enumerate(phys.thrust_frac.tolist()):
            # A drone with its motors stopped whose last period changed nothing: this one would
            # give back the same voltages bit for bit (the same inputs), so it is skipped.
            if tf == 0.0 and settled[i] and battery[i] == scaled[i]:
                continue
            current_a = cf.HOVER_CURRENT_A * (tf * FULL_THRUST_N / cf.NOMINAL_HOVER_THRUST_N) ** 1.5
            v = max(battery[i] - current_a * drain, floor_v)
            s = v - current_a * resistance[i]
            f = keep * filtered[i] + (1.0 - keep) * s
            settled[i] = tf == 0.0 and v == battery[i] and s == supply[i] and f == filtered[i]
            battery[i], supply[i], filtered[i] = v, s, f
        self.battery_v[:] = battery
        phys.supply_v[:] = supply
        phys.vbat_filtered[:] = filtered
        self._scaled_v[:] = battery

    def _capture_due(self) -> None:
        self.mocap.capture(self.t_ns, self.physics.pos_m, self.physics.att_rad)
        self._next_frame_ns = self.t_ns + self.mocap_period_ns

    def _account(self) -> None:
        """Safety truth of the period, over the drones that moved (resting drones keep their
        pairs' distances, and count only with an airborne partner)."""
        phys = self.physics
        pos = phys.pos_m.tolist()
        last = self._accounted_pos
        if not phys.active.size and pos == last:  # nobody moved: nothing new to account
            return
        active = phys.active.tolist()
        rows = [i for i in range(self.n) if i in active or pos[i] != last[i]]  # NaN at first: unequal
        if not rows:
            return
        self._accounted_pos = pos
        vel = phys.vel_m_s.tolist()
        air = [not c for c in phys.in_contact.tolist()]
        arena = self.arena
        fence = arena.inside_geofence_at
        outside = self._outside
        speed = self.max_speed_m_s
        for i in rows:
            vx, vy, vz = vel[i]
            out = not fence(*pos[i])
            if out and not outside[i]:
                self.geofence_violations += 1
            outside[i] = out
            speed = max(speed, math.sqrt(vx * vx + vy * vy + vz * vz))
        self.max_speed_m_s = speed
        if self.n <= PAIRS_IN_FLOATS_MAX_DRONES:
            self._account_pairs(rows, pos, air)
        else:
            self._account_pairs_arrays(rows)

    def _account_pairs(self, rows: list[int], pos: list[list[float]], air: list[bool]) -> None:
        """Separation, closest approach and collisions of the pairs with a moved drone (floats)."""
        arena = self.arena
        h_sep, v_sep = arena.separation_horizontal_m, arena.separation_vertical_m
        radius = arena.collision_radius_m
        close_pairs = self._close_pairs
        min_sep = self.min_separation_m
        done = [False] * self.n
        for i in rows:
            done[i] = True
            xi, yi, zi = pos[i]
            for j in range(self.n):
                if done[j]:
                    continue
                a, b = (i, j) if i < j else (j, i)
                xj, yj, zj = pos[j]
                dh = math.hypot(xi - xj, yi - yj)
                dz = abs(zi - zj)
                dist = math.sqrt(dh * dh + dz * dz)
                if air[i] or air[j]:
                    if dist < min_sep:  # min(min_sep, dist), without the call
                        min_sep = dist
                    if dh < h_sep and dz < v_sep:
                        self.separation_violations += 1
                close = dist < radius
                if close and not close_pairs[a][b]:
                    self.collisions += 1
                close_pairs[a][b] = close
        self.min_separation_m = min_sep

    def _account_pairs_arrays(self, rows: list[int]) -> None:
        """`_account_pairs` for many drones, in arrays: each pair with a moved drone counted once."""
        phys, arena = self.physics, self.arena
        p = phys.pos_m
        k = len(rows)
        r = np.array(rows)
        order = np.full(self.n, self.n)
        order[r] = np.arange(k)
        pair = order[None, :] > np.arange(k)[:, None]  # (k, n): j unmoved, or moved after row a
        d = p[r][:, None, :] - p[None, :, :]
        dh = np.hypot(d[..., 0], d[..., 1])
        dz = np.abs(d[..., 2])
        dist = np.sqrt(dh * dh + dz * dz)
        air = ~phys.in_contact
        either = pair & (air[r][:, None] | air[None, :])
        if either.any():
            self.min_separation_m = min(self.min_separation_m, float(dist[either].min()))
            too_close = either & (dh < arena.separation_horizontal_m) & (dz < arena.separation_vertical_m)
            self.separation_violations += int(np.count_nonzero(too_close))
        close = dist < arena.collision_radius_m
        was = self._close_matrix[r]
        self.collisions += int(np.count_nonzero(pair & close & ~was))
        now = np.where(pair, close, was)
        self._close_matrix[r] = now
        self._close_matrix[:, r] = np.where(pair, close, self._close_matrix[:, r].T).T


__all__ = ["GRAVITY_M_S2", "SwarmSim"]
