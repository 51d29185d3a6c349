"""Simulated radio: delivers the latest setpoints to the simulated firmware as the packets cflib
would send (implements RadioPort)."""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping

import numpy as np

from swarmplay_rt.ports import LinkStatus, SetpointBatch, SetpointMode
from swarmplay_rt.sim.firmware import RESTART_NS, ZERO_PAYLOAD, boot, cflib_setpoint_payload, power_down
from swarmplay_rt.sim.physics import NEVER_NS, QuadrotorPhysics

_SILENT = int(SetpointMode.SILENT)
_MOTORS_OFF = int(SetpointMode.MOTORS_OFF)
_RESTART = int(SetpointMode.RESTART)


class SimRadio:
    """submit() hands this tick's setpoints to the drones (latest value wins).

    `link_up[i] = False` simulates a lost link: drone i receives nothing, and link_status says so.
    RESTART (entering it) power-cycles the drone as cflib's `PowerSwitch.stm_power_cycle` does
    (sim.firmware): motors off at once, no link for RESTART_NS, then a freshly booted firmware.
    `loss_prob`: chance that a packet does not arrive (after the radio's own retries);
    `latency_ns`: from submit to the firmware (packets wait in a bounded queue; the world calls
    `deliver_due` before it latches the commands).
    `params[i]` holds the firmware parameters set on drone i (LED ring, buzzer); `param_log` the newest
    set_params calls as (t_ns, drone, params) so tests can read the cues.
    """

    def __init__(
        self,
        physics: QuadrotorPhysics,
        battery_v: np.ndarray,
        *,
        loss_prob: float = 0.0,
        latency_ns: int = 0,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.physics = physics
        n = physics.n
        self.loss_prob = float(loss_prob)
        self.latency_ns = int(latency_ns)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.lost = 0
        # (arrival time, payloads): at most latency / tick + 1 entries (one submit per tick).
        self._in_flight: deque[tuple[int, list[bytes | None]]] = deque(maxlen=1024)
        self.link_up = np.ones(n, dtype=bool)
        self.battery_v = battery_v
        self.params: list[dict[str, float | int]] = [{} for _ in range(n)]
        # The newest calls only: a simulated kiosk plays for hours (bounded memory).
        self.param_log: deque[tuple[int, int, dict[str, float | int]]] = deque(maxlen=1024)
        self.last_t_ns = 0
        self.submitted = 0
        # Per drone: the link has carried a zero-thrust setpoint (the adapter sends one first).
        self._zero_sent = [False] * n
        self._all_zero_sent = [True] * n
        self._all_zero: list[bytes | None] = [ZERO_PAYLOAD] * n  # read, never written
        # Per drone: when its restart ends (0: none), and whether RESTART was asked last tick.
        self._restart_until_ns = [0] * n
        self._restart_asked = [False] * n
        self._up = np.ones(n, dtype=bool)
        self._status_key: tuple[bytes, float] | None = None
        self._battery_key = b""
        self._status = LinkStatus(
            link_ok=np.ones(n, dtype=bool), link_quality=np.ones(n), battery_v=np.full(n, np.nan)
        )

    def submit(self, t_ns: int, setpoints: SetpointBatch) -> None:
        """What the cflib adapter sends for each drone (adapters/cflib_radio.py), as the bytes cflib
        puts on the air: FLY `send_setpoint(roll, pitch, yaw_rate, thrust)`, preceded once by a
        zero-thrust setpoint on a link that has not carried one yet; MOTORS_OFF
        `send_setpoint(0, 0, 0, 0)`; SILENT nothing."""
        self.last_t_ns = t_ns
        self.submitted += 1
        n = self.physics.n
        mode = setpoints.mode[:n].tolist()
        if any(self._restart_until_ns) or _RESTART in mode:
            self._restarts(t_ns, mode)
        up = self._up_list()
        if mode.count(_MOTORS_OFF) == n and False not in up and not self._disturbed:
            self.physics.receive_batch(t_ns, self._all_zero)
            self._zero_sent[:] = self._all_zero_sent
            return
        payloads: list[bytes | None] = [None] * n
        # The flying drones' values one by one (usually one or two of them fly).
        roll, pitch = setpoints.roll_deg.item, setpoints.pitch_deg.item
        yaw_rate, thrust = setpoints.yaw_rate_dps.item, setpoints.thrust.item
        for i, m in enumerate(mode):
            if m in (_SILENT, _RESTART) or not up[i]:
                continue
            if m == _MOTORS_OFF:
                payloads[i] = ZERO_PAYLOAD
                self._zero_sent[i] = True
                continue
            if not self._zero_sent[i]:
                self.physics.receive(t_ns, i, ZERO_PAYLOAD)
                self._zero_sent[i] = True
            payloads[i] = cflib_setpoint_payload(roll(i), pitch(i), yaw_rate(i), int(thrust(i)))
        if self.loss_prob > 0.0:
            drop = (self.rng.random(n) < self.loss_prob).tolist()
            for i, gone in enumerate(drop):
                if gone and payloads[i] is not None:
                    payloads[i] = None
                    self.lost += 1
        if self.latency_ns > 0:
            self._in_flight.append((t_ns + self.latency_ns, payloads))
            self.deliver_due(t_ns)
            return
        self.physics.receive_batch(t_ns, payloads)

    @property
    def _disturbed(self) -> bool:
        return self.loss_prob > 0.0 or self.latency_ns > 0

    def deliver_due(self, t_ns: int) -> None:
        """Hand the packets whose latency has passed to the firmware, stamped with their arrival."""
        queue = self._in_flight
        while queue and queue[0][0] <= t_ns:
            arrival, payloads = queue.popleft()
            self.physics.receive_batch(arrival, payloads)

    def _restarts(self, t_ns: int, mode: list[int]) -> None:
        """Start the restarts asked for this tick (on entering RESTART), end those that are due."""
        until = self._restart_until_ns
        for i, m in enumerate(mode):
            asked = m == _RESTART
            if asked and not self._restart_asked[i] and until[i] == 0 and self.link_up[i]:
                until[i] = t_ns + RESTART_NS
                power_down(self.physics, i)
            elif until[i] and t_ns >= until[i]:
                until[i] = 0
                boot(self.physics, i, NEVER_NS)
                self._zero_sent[i] = False  # the new boot's thrust lock wants a zero-thrust setpoint
            self._restart_asked[i] = asked

    def _up_list(self) -> list[bool]:
        if any(self._restart_until_ns):
            until = self._restart_until_ns
            return [up and not until[i] for i, up in enumerate(self.link_up.tolist())]
        return self.link_up.tolist()

    def link_status(self) -> LinkStatus:
        s = self._status
        # Links and loss as at the last call: the status already says so (the batteries, which
        # change in every period a drone flies, are refreshed on their own).
        restarting = any(self._restart_until_ns)
        key = (self.link_up.tobytes(), self.loss_prob)
        if key != self._status_key or restarting:
            # While a restart is under way the links are worked out at every call, and once more
            # after it ends.
            self._status_key = None if restarting else key
            up = self._up
            np.copyto(up, self.link_up)
            if restarting:
                up &= np.array(self._restart_until_ns) == 0
            np.copyto(s.link_ok, up)
            np.multiply(up, 1.0 - self.loss_prob, out=s.link_quality)
        battery = self.battery_v.tobytes()
        if battery != self._battery_key:
            self._battery_key = battery
            np.copyto(s.battery_v, self.battery_v)
        return s

    def emergency_stop(self, drone: int) -> None:
        self.physics.estopped[drone] = True

    def set_params(self, drone: int, params: Mapping[str, float | int]) -> None:
        self.params[drone].update(params)
        self.param_log.append((self.last_t_ns, drone, dict(params)))

    def close(self) -> None:
        pass
