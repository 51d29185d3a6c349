"""A minimal closed loop for flight tests, benchmarks and plots: SimClock -> SwarmSim -> FlightStack.

    run = FlightRun(arena, n_drones=5, seed=1)
    run.stack.fly_to_cell(0, 9)
    run.until(lambda: run.stack.phase(0) is DronePhase.LANDED, timeout_s=20)

The ticks are run by the product's own loop (`rt.loop.TickLoop`) with the flight stages of the
rig (`app/rig.py`) and one observing stage:
  inputs    latest mocap frame and link status
  flight    `FlightStack.step` -> setpoints
  radio     hand the setpoints to the simulated radio
  observe   the tracking error (reference against truth) of every airborne drone, and optionally
            a per-tick trace of one drone for plots
Tick k is due at (k + 1) periods after the clock's time at construction; the physics integrates
to each deadline on the clock's listener. The loop meters every stage (`loop.stats`), and with
`time_physics` the physics integration too (`physics_ns`, per tick), for the flight benchmark.
Unlike the rig's loop, a stage that raises stops the run: a test must see the exception.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from swarmplay_rt.arena import Arena
from swarmplay_rt.flight.swarm import FlightStack
from swarmplay_rt.ports import LinkStatus, MocapFrame, SetpointBatch
from swarmplay_rt.rt.clock import SimClock, cpu_meter_ns
from swarmplay_rt.rt.loop import Tick, TickLoop
from swarmplay_rt.sim.world import SwarmSim
from swarmplay_rt.units import NS_PER_S


def _raise(stage: str, exc: BaseException) -> None:
    raise exc


class FlightRun:
    def __init__(
        self,
        arena: Arena,
        n_drones: int,
        seed: int = 0,
        *,
        period_ns: int = 10_000_000,
        trace_drone: int | None = None,
        time_physics: bool = False,
        sim_options: dict[str, Any] | None = None,  # keyword arguments of SwarmSim, passed on
    ) -> None:
        self.arena = arena
        self.period_ns = period_ns
        self.clock = SimClock()
        self.sim = SwarmSim(arena, n_drones, np.random.default_rng(seed), **(sim_options or {}))
        self.physics_ns: list[int] = []
        self._physics_pending_ns = 0
        self.clock.add_listener(self._timed_advance if time_physics else self.sim.advance_to)
        self.stack = FlightStack(arena, n_drones, period_ns=period_ns)
        self.out = SetpointBatch.zeros(n_drones)
        self._frame: MocapFrame | None = None
        self._link: LinkStatus | None = None
        self._time_physics = time_physics
        self.sq_err_sum = 0.0
        self.err_count = 0
        self.max_err_m = 0.0
        self.trace_drone = trace_drone
        # (tick start ns, reference, estimate, true position (m), phase)
        self.trace: list[tuple[int, np.ndarray, np.ndarray, np.ndarray, str]] = []
        self.loop = TickLoop(
            self.clock,
            [
                ("inputs", self._inputs),
                ("flight", self._flight),
                ("radio", self._radio),
                ("observe", self._observe),
            ],
            period_ns,
            on_fault=_raise,
            start_ns=self.clock.now_ns() + period_ns,
        )

    @property
    def ticks(self) -> int:
        return self.loop.stats.ticks

    @property
    def t_s(self) -> float:
        return self.clock.now_ns() / NS_PER_S

    # -- the stages --------------------------------------------------------------------------

    def _timed_advance(self, t_ns: int) -> None:
        c0 = cpu_meter_ns()
        self.sim.advance_to(t_ns)
        self._physics_pending_ns += cpu_meter_ns() - c0

    def _inputs(self, tick: Tick) -> None:
        if self._time_physics:
            self.physics_ns.append(self._physics_pending_ns)
            self._physics_pending_ns = 0
        self._frame = self.sim.mocap.latest()
        self._link = self.sim.radio.link_status()

    def _flight(self, tick: Tick) -> None:
        self.stack.step(tick.start_ns, self._frame, self._link, self.out)

    def _radio(self, tick: Tick) -> None:
        self.sim.radio.submit(tick.start_ns, self.out)

    def _observe(self, tick: Tick) -> None:
        sim, stack = self.sim, self.stack
        tracked = stack.flying_mask & ~stack.blind & sim.airborne
        if tracked.any():
            e = np.linalg.norm(stack.ref_pos[tracked] - sim.positions_m[tracked], axis=1)
            self.sq_err_sum += float(e @ e)
            self.err_count += len(e)
            self.max_err_m = max(self.max_err_m, float(e.max()))
        d = self.trace_drone
        if d is not None:
            self.trace.append(
                (
                    tick.start_ns,
                    stack.ref_pos[d].copy(),
                    stack.est.pos_m[d].copy(),
                    sim.positions_m[d].copy(),
                    stack.phase(d).value,
                )
            )

    # -- running -----------------------------------------------------------------------------

    def tick(self) -> None:
        self.loop.run(max_ticks=1)

    def run_ticks(self, n: int) -> None:
        self.loop.run(max_ticks=n)

    def run_s(self, seconds: float) -> None:
        self.loop.run(max_ticks=round(seconds * NS_PER_S / self.period_ns))

    def until(self, done: Callable[[], bool], timeout_s: float = 60.0) -> bool:
        """Tick until done() holds (True) or timeout_s of simulated time passed (False)."""
        end = self.clock.now_ns() + round(timeout_s * NS_PER_S)
        self.loop.run(should_stop=lambda: done() or self.clock.now_ns() >= end)
        return done()

    def rms_tracking_error_m(self) -> float:
        return float(np.sqrt(self.sq_err_sum / self.err_count)) if self.err_count else 0.0
