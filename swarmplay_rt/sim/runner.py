"""A minimal closed loop for flight tests, benchmarks and plots: SimClock -> SwarmSim -> FlightStack.

    run = FlightRun(arena, n_drones=5, seed=1)
    run.stack.fly_to_cell(0, 9)
    run.until(lambda: run.stack.phase(0) is DronePhase.LANDED, timeout_s=20)

Each tick: the clock moves to the next deadline (the physics integrates to it), the stack reads the
latest mocap frame and link status, fills the setpoints, and the radio takes them. `FlightRun`
also records the tracking error (reference against truth) of every airborne drone, and optionally
a per-tick trace of one drone for plots. The measured CPU time of each `step` is kept in
`step_ns` (perf_counter_ns), for benchmarks only.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from swarmplay_rt.arena import Arena
from swarmplay_rt.flight.swarm import FlightStack
from swarmplay_rt.ports import SetpointBatch
from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.sim.world import SwarmSim


class FlightRun:
    def __init__(
        self,
        arena: Arena,
        n_drones: int,
        seed: int = 0,
        *,
        period_ns: int = 10_000_000,
        trace_drone: int | None = None,
        measure: bool = False,
        sim_options: dict | None = None,
    ) -> None:
        self.arena = arena
        self.period_ns = period_ns
        self.clock = SimClock()
        self.sim = SwarmSim(arena, n_drones, np.random.default_rng(seed), **(sim_options or {}))
        self.clock.add_listener(self.sim.advance_to)
        self.stack = FlightStack(arena, n_drones, period_ns=period_ns)
        self.out = SetpointBatch.zeros(n_drones)
        self.sq_err_sum = 0.0
        self.err_count = 0
        self.max_err_m = 0.0
        self.measure = measure
        self.step_ns: list[int] = []
        self.trace_drone = trace_drone
        self.trace: list[tuple] = []
        self.ticks = 0

    @property
    def t_s(self) -> float:
        return self.clock.now_ns() * 1e-9

    def tick(self) -> None:
        t = self.clock.now_ns() + self.period_ns
        self.clock.sleep_until(t)
        sim, stack = self.sim, self.stack
        frame = sim.mocap.latest()
        link = sim.radio.link_status()
        if self.measure:
            c0 = time.perf_counter_ns()
            stack.step(t, frame, link, self.out)
            self.step_ns.append(time.perf_counter_ns() - c0)
        else:
            stack.step(t, frame, link, self.out)
        sim.radio.submit(t, self.out)
        self.ticks += 1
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
                    t,
                    stack.ref_pos[d].copy(),
                    stack.est.pos_m[d].copy(),
                    sim.positions_m[d].copy(),
                    stack.phase(d).value,
                )
            )

    def run_s(self, seconds: float) -> None:
        for _ in range(round(seconds * 1e9 / self.period_ns)):
            self.tick()

    def until(self, done: Callable[[], bool], timeout_s: float = 60.0) -> bool:
        """Tick until done() holds (True) or timeout_s of simulated time passed (False)."""
        end = self.clock.now_ns() + int(timeout_s * 1e9)
        while not done():
            if self.clock.now_ns() >= end:
                return False
            self.tick()
        return True

    def rms_tracking_error_m(self) -> float:
        return float(np.sqrt(self.sq_err_sum / self.err_count)) if self.err_count else 0.0
