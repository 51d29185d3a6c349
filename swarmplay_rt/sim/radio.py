"""Simulated radio: delivers the latest setpoints to the simulated firmware (implements RadioPort)."""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping

import numpy as np

from swarmplay_rt.ports import LinkStatus, SetpointBatch, SetpointMode
from swarmplay_rt.sim.physics import QuadrotorPhysics

_SILENT = int(SetpointMode.SILENT)
_MOTORS_OFF = int(SetpointMode.MOTORS_OFF)


class SimRadio:
    """submit() hands this tick's setpoints to the drones (latest value wins).

    `link_up[i] = False` simulates a lost link: drone i receives nothing, and link_status says so.
    `params[i]` holds the firmware parameters set on drone i (LED ring, buzzer); `param_log` the newest
    set_params calls as (t_ns, drone, params) so tests can read the cues.
    """

    def __init__(self, physics: QuadrotorPhysics, battery_v: np.ndarray) -> None:
        self.physics = physics
        n = physics.n
        self.link_up = np.ones(n, dtype=bool)
        self.battery_v = battery_v
        self.params: list[dict[str, float | int]] = [{} for _ in range(n)]
        # The newest calls only: a simulated kiosk plays for hours (bounded memory).
        self.param_log: deque[tuple[int, int, dict[str, float | int]]] = deque(maxlen=1024)
        self.last_t_ns = 0
        self.submitted = 0
        self._status = LinkStatus(
            link_ok=np.ones(n, dtype=bool), link_quality=np.ones(n), battery_v=np.full(n, np.nan)
        )

    def submit(self, t_ns: int, setpoints: SetpointBatch) -> None:
        self.last_t_ns = t_ns
        self.submitted += 1
        n = self.physics.n
        mode = setpoints.mode[:n].tolist()
        up = self.link_up.tolist()
        self.physics.receive_batch(
            t_ns,
            delivered=[u and m != _SILENT for u, m in zip(up, mode, strict=True)],
            motors_off=[m == _MOTORS_OFF for m in mode],
            roll_deg=setpoints.roll_deg[:n].tolist(),
            pitch_deg=setpoints.pitch_deg[:n].tolist(),
            yaw_rate_dps=setpoints.yaw_rate_dps[:n].tolist(),
            thrust=setpoints.thrust[:n].tolist(),
        )

    def link_status(self) -> LinkStatus:
        s = self._status
        np.copyto(s.link_ok, self.link_up)
        np.copyto(s.link_quality, self.link_up.astype(float))
        np.copyto(s.battery_v, self.battery_v)
        return s

    def emergency_stop(self, drone: int) -> None:
        self.physics.estopped[drone] = True

    def set_params(self, drone: int, params: Mapping[str, float | int]) -> None:
        self.params[drone].update(params)
        self.param_log.append((self.last_t_ns, drone, dict(params)))

    def close(self) -> None:
        pass
