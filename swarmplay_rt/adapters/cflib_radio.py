"""The radio adapter on cflib: one `cflib.crazyflie.Crazyflie` per drone (implements ports.RadioPort).

Why a sender thread per drone: cflib's Crazyradio driver has an out-queue of one packet, so
`Crazyflie.send_packet` can block for up to 2 s when a link is weak. The tick thread therefore only
writes the latest setpoint into a per-drone slot (`submit`, latest value wins, never waits) and each
drone's own thread sends that slot as soon as it is written (at most `send_rate_hz`), connects,
reconnects, sets parameters and sends the emergency stop. A blocked link only ever stalls its own
drone's thread.

What each SetpointMode sends (cflib's encodings, checked byte for byte in tests/test_hw_radio.py):
- FLY: `commander.send_setpoint(roll, pitch, yaw_rate, thrust)` every period (header 0x3C, <fffH
  roll, -pitch, yaw rate, thrust). The first FLY setpoint on a connection that has not yet carried a
  zero-thrust setpoint is preceded by one, because the firmware ignores thrust until it has seen 0.
- MOTORS_OFF: `send_setpoint(0, 0, 0, 0)` every period: motors off, thrust lock released, the
  firmware's setpoint watchdog fed.
- SILENT: nothing; on the way from a streaming mode, one `send_notify_setpoint_stop()` hands
  control back to the firmware so its watchdog does not treat the silence as a lost link.
- RESTART: once per request (entering the mode), the link is closed and cflib's
  `PowerSwitch(uri).stm_power_cycle()` restarts the drone's STM32 over the radio (the nRF51 cuts
  and restores its power, cflib/utils/power_switch.py); then the link is opened again. The only way
  out of the firmware's "locked" state after its 2 s setpoint watchdog (supervisor.c:434-436).
  It blocks this drone's thread for about 1 s; the link reads down meanwhile.
- A FLY setpoint the loop has not renewed for `submit_timeout_s` (the loop hung or died) is not
  repeated: the drone is left to the firmware's setpoint watchdog instead of flying on blind.

Link health: the link "answers" when cflib delivers a packet (log data, ping echo) or a
link-quality update (the radio driver makes one per acknowledged radio packet). `link_status()`
reports link_ok False as soon as the last answer is older than `link_timeout_ns` on the loop's clock,
so a link loss reaches the loop within 100 ms whatever cflib's own 100-lost-packets rule does.

Emergency stop: `Crazyflie.supervisor.send_emergency_stop()` (cflib 0.1.34), which itself uses the
supervisor port (0x09, firmware protocol >= 12) or the legacy localization emergency-stop packet
(port 6, channel 1, byte 3). It is latched: the drone then stays SILENT until the adapter is closed.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swarmplay_rt.ports import Clock, LinkStatus, SetpointBatch, SetpointMode

logger = logging.getLogger(__name__)

MESSAGE_CAPACITY = 64  # operator messages kept; older ones are dropped (counted)
PARAM_CAPACITY = 32  # distinct pending parameter names per drone; latest value wins per name
CLOSE_TIMEOUT_S = 3.0  # a send blocks 2 s at most in cflib's radio driver
ESTOP_REPEATS = 3  # the emergency stop is sent this many periods in a row, in case one is lost
MIN_SPACING = 0.5  # of a period: the shortest gap between two sends of one drone

CrazyflieFactory = Callable[[str | None], Any]
PowerSwitchFactory = Callable[[str], Any]


def _default_power_switch(uri: str) -> Any:
    from cflib.utils.power_switch import PowerSwitch

    return PowerSwitch(uri)


_drivers_lock = threading.Lock()
_drivers_registered = False


def ensure_cflib_drivers() -> None:
    """Register cflib's link drivers (radio, usb, udp, ...) once per process.

    `cflib.crtp.init_drivers()` appends to a module-level list on every call, so it must run once;
    a driver registered before it (a test's fake link) stays first and keeps its URIs.
    """
    global _drivers_registered  # noqa: PLW0603 (cflib's registry is process-wide too)
    import cflib.crtp

    with _drivers_lock:
        if not _drivers_registered:
            cflib.crtp.init_drivers()
            _drivers_registered = True


def _default_crazyflie(rw_cache: str | None) -> Any:
    from cflib.crazyflie import Crazyflie

    return Crazyflie(rw_cache=rw_cache)


@dataclass(slots=True)
class DroneRadioStats:
    """Counters of one drone's link (read with `CflibRadio.stats()`)."""

    setpoints_sent: int = 0
    stops_sent: int = 0
    estops_sent: int = 0
    params_sent: int = 0
    connects: int = 0
    connection_losses: int = 0
    connect_failures: int = 0
    non_finite_setpoints: int = 0  # FLY setpoints with NaN/inf attitude, sent as level instead
    stale_stops: int = 0  # times FLY streaming stopped because the loop stopped submitting
    cycles: int = 0  # sender periods run
    last_error: str = ""  # the latest reason a connection failed or was lost, in cflib's words
    state: str = "idle"  # idle, connecting, connected, ready (tables loaded), lost, closed


class _DroneLink:
    """One drone's Crazyflie, its setpoint slot and its sender thread."""

    def __init__(self, radio: CflibRadio, index: int, uri: str) -> None:
        self.radio = radio
        self.index = index
        self.uri = uri
        self.label = f"drone {index + 1} ({uri})"
        self.stats = DroneRadioStats()
        self.lock = threading.Lock()
        # The slot: written by submit() on the tick thread, read by the sender thread.
        self.slot_mode = int(SetpointMode.SILENT)
        self.slot_values = (0.0, 0.0, 0.0, 0)
        self.slot_time_s = time.monotonic()  # when the loop last submitted (adapter's own clock)
        self.stale = False
        self.pending_params: dict[str, float | int] = {}
        self.estop_requested = False
        self.estop_latched = False
        self.estop_left = 0
        # Link state, written by cflib callbacks (cflib's threads) and read by link_status().
        self.link_up = False
        self.ready = False
        self.last_answer_ns: int | None = None
        self.quality = 0.0
        self.battery_v = float("nan")
        # Sender-thread-only state.
        self.cf: Any = None
        self.log_setup_needed = False
        self.connect_started_s = 0.0
        self.retry_at_s = 0.0
        self.last_sent_mode = int(SetpointMode.SILENT)
        self.zero_thrust_sent = False
        self.restart_done = False  # this RESTART request has been carried out
        self.log_config: Any = None
        self.missing_params: set[str] = set()
        self.failure_told = ""  # the connection failure last told to the operator
        self.wake = threading.Event()
        self.thread = threading.Thread(target=self._run, name=f"radio-{index + 1}", daemon=True)

    # --- cflib callbacks (called on cflib's threads: keep them short, never send from them) ---

    def _answered(self) -> None:
        self.last_answer_ns = self.radio.clock.now_ns()

    def on_packet(self, _packet: Any) -> None:
        self._answered()

    def on_link_quality(self, percent: float) -> None:
        self.quality = min(max(float(percent) / 100.0, 0.0), 1.0)
        self._answered()

    def on_link_established(self, _uri: str) -> None:
        with self.lock:
            self.link_up = True
            self.stats.state = "connected"
        self._answered()

    def on_connected(self, _uri: str) -> None:
        # The log table is known from here on; the battery log block is set up by the sender thread.
        self.log_setup_needed = True
        self.wake.set()

    def on_fully_connected(self, _uri: str) -> None:
        with self.lock:
            self.ready = True
            self.stats.state = "ready"
            self.stats.connects += 1
        self.failure_told = ""
        self.radio.message(f"{self.label}: connected")
        self.wake.set()

    def on_connection_failed(self, _uri: str, errmsg: str) -> None:
        first_line = str(errmsg).strip().splitlines()[0] if str(errmsg).strip() else "no reason given"
        with self.lock:
            self._down("idle")
            self.stats.connect_failures += 1
            self.stats.last_error = first_line
        if first_line != self.failure_told:  # retried every second: tell each new reason once
            self.failure_told = first_line
            self.radio.message(
                f"{self.label}: cannot connect ({first_line}); check that it is switched on, that a "
                "Crazyradio is plugged in and that the URI matches the drone's channel and address; "
                "retrying"
            )

    def on_connection_lost(self, _uri: str, errmsg: str) -> None:
        with self.lock:
            self._down("lost")
            self.stats.connection_losses += 1
            self.stats.last_error = str(errmsg).strip()[:120]
        self.radio.message(f"{self.label}: link lost ({str(errmsg).strip()[:120]}); reconnecting")

    def on_battery(self, _timestamp: int, data: Mapping[str, float], _config: Any) -> None:
        value = data.get("pm.vbat")
        if value is not None:
            self.battery_v = float(value)

    def _down(self, state: str) -> None:
        self.link_up = False
        self.ready = False
        self.battery_v = float("nan")  # unknown again until the new connection's log says
        self.stats.state = state
        self.zero_thrust_sent = False
        self.last_sent_mode = int(SetpointMode.SILENT)
        self.retry_at_s = time.monotonic() + self.radio.reconnect_interval_s

    # --- the sender thread ---

    def _run(self) -> None:
        try:
            self._stream()
        finally:
            # Each drone closes its own link, so a slow link does not delay the others' closing.
            self._close_link()
            self.stats.state = "closed"

    def _stream(self) -> None:
        """Send when the tick has submitted (or at least every period when it has not).

        Woken by `submit`, a setpoint leaves right after the tick made it, and this thread's
        Python (cflib's encoding and send) runs while the tick thread sleeps towards its next
        deadline. On a cadence of its own, each of the five senders would now and then hold the
        interpreter lock just when the tick thread wakes, and make the tick late by its work.
        Never more often than every `MIN_SPACING` of a period: a loop submitting faster must not
        flood the link (the drones on one Crazyradio share its ~1000 packets/s)."""
        period_s = 1.0 / self.radio.send_rate_hz
        closing = self.radio.closing
        while not closing.is_set():
            sent_s = time.monotonic()
            try:
                self._step()
            except Exception as exc:  # a cflib surprise must not end this drone's stream
                self.radio.message(f"{self.label}: radio error {type(exc).__name__}: {exc}")
                logger.exception("radio step failed for %s", self.label)
            self.stats.cycles += 1
            self.wake.wait(period_s)  # a submit, an emergency stop or close; else a period
            self.wake.clear()
            early_s = sent_s + MIN_SPACING * period_s - time.monotonic()
            if early_s > 0:
                closing.wait(early_s)

    def _step(self) -> None:
        now_s = time.monotonic()
        cf = self.cf
        if cf is None or cf.link is None:
            if not self.link_up and now_s >= self.retry_at_s:
                self._open(now_s)
            return
        if not self.ready and now_s - self.connect_started_s > self.radio.connect_timeout_s:
            self.radio.message(
                f"{self.label}: no complete answer within {self.radio.connect_timeout_s:g} s; retrying"
            )
            with self.lock:
                self.stats.connect_failures += 1
                self.stats.last_error = f"no complete answer within {self.radio.connect_timeout_s:g} s"
            self._close_link()
            with self.lock:
                self._down("idle")
            return
        self._send_estop_or_setpoint(cf)
        if self.log_setup_needed:
            self.log_setup_needed = False
            self._start_battery_log(cf)
        if self.ready:
            self._send_params(cf)

    def _open(self, now_s: float) -> None:
        if self.cf is None:
            self.cf = self.radio.crazyflie_factory(self.radio.toc_cache_dir)
            self._register_callbacks(self.cf)
        with self.lock:
            self.stats.state = "connecting"
        self.connect_started_s = now_s
        self.retry_at_s = now_s + self.radio.reconnect_interval_s
        self.log_config = None
        self.cf.open_link(self.uri)

    def _register_callbacks(self, cf: Any) -> None:
        cf.packet_received.add_callback(self.on_packet)
        cf.link_established.add_callback(self.on_link_established)
        cf.connected.add_callback(self.on_connected)
        cf.fully_connected.add_callback(self.on_fully_connected)
        cf.connection_failed.add_callback(self.on_connection_failed)
        cf.connection_lost.add_callback(self.on_connection_lost)
        cf.link_statistics.link_quality_updated.add_callback(self.on_link_quality)

    def _send_estop_or_setpoint(self, cf: Any) -> None:
        with self.lock:
            if self.estop_requested:
                self.estop_requested = False
                self.estop_latched = True
                self.estop_left = ESTOP_REPEATS
            estop_left = self.estop_left
            if estop_left:
                self.estop_left -= 1
            latched = self.estop_latched
            mode = self.slot_mode
            roll, pitch, yaw_rate, thrust = self.slot_values
            age_s = time.monotonic() - self.slot_time_s
        if estop_left:
            cf.supervisor.send_emergency_stop()
            self.stats.estops_sent += 1
            self.last_sent_mode = int(SetpointMode.SILENT)
            return
        if latched:
            return
        if mode == SetpointMode.RESTART:
            if not self.restart_done:
                self.restart_done = True
                self._restart()
            return
        self.restart_done = False
        if mode == SetpointMode.FLY and age_s > self.radio.submit_timeout_s:
            # The loop has stopped submitting: repeating its last attitude would fly on blind.
            # Sending nothing hands the drone to the firmware's own setpoint watchdog (level
            # after 0.5 s, motors off after 2 s), which is what it is there for.
            if not self.stale:
                self.stale = True
                self.stats.stale_stops += 1
                self.radio.message(
                    f"{self.label}: no setpoints from the loop for {age_s:.2f} s; streaming stopped, "
                    "the firmware's watchdog takes over"
                )
            self.last_sent_mode = int(SetpointMode.SILENT)
            return
        self.stale = False
        if mode == SetpointMode.FLY:
            if not self.zero_thrust_sent:
                cf.commander.send_setpoint(0.0, 0.0, 0.0, 0)
                self.zero_thrust_sent = True
            cf.commander.send_setpoint(roll, pitch, yaw_rate, thrust)
            self.stats.setpoints_sent += 1
        elif mode == SetpointMode.MOTORS_OFF:
            cf.commander.send_setpoint(0.0, 0.0, 0.0, 0)
            self.zero_thrust_sent = True
            self.stats.setpoints_sent += 1
        elif self.last_sent_mode != SetpointMode.SILENT:
            cf.commander.send_notify_setpoint_stop()
            self.stats.stops_sent += 1
        self.last_sent_mode = mode

    def _restart(self) -> None:
        """Power-cycle the drone's STM32 over the radio; the link is opened again afterwards."""
        self.radio.message(f"{self.label}: restarting its flight computer over the radio")
        self._close_link()
        with self.lock:
            self._down("restarting")
        try:
            switch = self.radio.power_switch_factory(self.uri)
            try:
                switch.stm_power_cycle()
            finally:
                close = getattr(switch, "close", None)
                if close is not None:
                    close()
        except Exception as exc:  # no answer: the loop asks again if the drone stays locked
            self.radio.message(f"{self.label}: restart failed: {type(exc).__name__}: {exc}")

    def _start_battery_log(self, cf: Any) -> None:
        from cflib.crazyflie.log import LogConfig

        config = LogConfig(name="swarmplay_battery", period_in_ms=self.radio.battery_log_period_ms)
        config.add_variable("pm.vbat", "float")
        try:
            cf.log.add_config(config)
        except (KeyError, AttributeError) as exc:
            self.radio.message(f"{self.label}: battery log not available ({exc})")
            return
        config.data_received_cb.add_callback(self.on_battery)
        config.start()
        self.log_config = config

    def _send_params(self, cf: Any) -> None:
        with self.lock:
            if not self.pending_params:
                return
            pending = self.pending_params
            self.pending_params = {}
        for name, value in pending.items():
            if name in self.missing_params:
                continue
            try:
                cf.param.set_value(name, value)
                self.stats.params_sent += 1
            except (KeyError, AttributeError) as exc:
                # Told once: cues set the same parameters again and again (a drone without a deck).
                self.missing_params.add(name)
                self.radio.message(f"{self.label}: cannot set parameter {name} ({exc}); ignored from now on")

    def _close_link(self) -> None:
        cf = self.cf
        if cf is not None and cf.link is not None:
            try:
                cf.close_link()  # sends one zero setpoint, then closes
            except Exception as exc:
                logger.warning("closing %s failed: %s", self.label, exc)


class CflibRadio:
    """RadioPort over cflib for `len(uris)` drones; drone i is `uris[i]`.

    clock: the loop's clock (link answers are timed on it). submit_timeout_s: a FLY setpoint older
    than this (wall time since the last submit) is no longer streamed. crazyflie_factory(rw_cache) builds a
    Crazyflie (tests pass one whose link is a fake; the default is cflib's Crazyflie);
    power_switch_factory(uri) the restart's cflib PowerSwitch (the same for tests).
    Construction never blocks: every connection is opened on the drone's own thread.
    """

    def __init__(
        self,
        uris: Sequence[str],
        clock: Clock,
        *,
        send_rate_hz: float = 100.0,
        link_timeout_ns: int = 100_000_000,
        connect_timeout_s: float = 10.0,
        reconnect_interval_s: float = 1.0,
        submit_timeout_s: float = 0.25,
        close_timeout_s: float = CLOSE_TIMEOUT_S,
        battery_log_period_ms: int = 100,
        toc_cache_dir: str | Path | None = None,
        crazyflie_factory: CrazyflieFactory | None = None,
        power_switch_factory: PowerSwitchFactory | None = None,
        register_drivers: bool = True,
        start: bool = True,
    ) -> None:
        if not uris:
            raise ValueError("the radio needs at least one drone URI")
        self.clock = clock
        self.send_rate_hz = float(send_rate_hz)
        self.link_timeout_ns = int(link_timeout_ns)
        self.connect_timeout_s = float(connect_timeout_s)
        self.reconnect_interval_s = float(reconnect_interval_s)
        self.submit_timeout_s = float(submit_timeout_s)
        self.close_timeout_s = float(close_timeout_s)
        self.battery_log_period_ms = int(battery_log_period_ms)
        if toc_cache_dir is not None:
            cache = Path(toc_cache_dir).expanduser()
            cache.mkdir(parents=True, exist_ok=True)
            self.toc_cache_dir: str | None = str(cache)
        else:
            self.toc_cache_dir = None
        self.crazyflie_factory: CrazyflieFactory = crazyflie_factory or _default_crazyflie
        self.power_switch_factory: PowerSwitchFactory = power_switch_factory or _default_power_switch
        self.closing = threading.Event()
        self._messages: deque[str] = deque(maxlen=MESSAGE_CAPACITY)
        self._messages_lock = threading.Lock()
        self.messages_dropped = 0
        if register_drivers:
            ensure_cflib_drivers()
        self._drones = [_DroneLink(self, i, uri) for i, uri in enumerate(uris)]
        self._started = False
        if start:
            self.start()

    @property
    def n_drones(self) -> int:
        return len(self._drones)

    def start(self) -> None:
        """Start the sender threads (they connect, then stream)."""
        if not self._started:
            self._started = True
            for drone in self._drones:
                drone.thread.start()

    # --- RadioPort ---

    def submit(self, t_ns: int, setpoints: SetpointBatch) -> None:
        """Copy this tick's setpoints into each drone's slot (latest value wins). Never blocks on I/O."""
        modes = setpoints.mode
        roll = setpoints.roll_deg
        pitch = setpoints.pitch_deg
        yaw = setpoints.yaw_rate_dps
        thrust = setpoints.thrust
        now_s = time.monotonic()
        for i, drone in enumerate(self._drones):
            values = (float(roll[i]), float(pitch[i]), float(yaw[i]), int(thrust[i]))
            if not (math.isfinite(values[0]) and math.isfinite(values[1]) and math.isfinite(values[2])):
                # NaN would reach the firmware's attitude controller as is: fly level instead.
                values = (0.0, 0.0, 0.0, values[3])
                drone.stats.non_finite_setpoints += 1
            with drone.lock:
                drone.slot_mode = int(modes[i])
                drone.slot_values = values
                drone.slot_time_s = now_s
            drone.wake.set()  # its sender sends it now, while this tick's thread goes on to sleep

    def link_status(self) -> LinkStatus:
        now_ns = self.clock.now_ns()
        n = len(self._drones)
        ok = np.zeros(n, dtype=bool)
        quality = np.zeros(n)
        battery = np.full(n, np.nan)
        for i, drone in enumerate(self._drones):
            last = drone.last_answer_ns
            ok[i] = drone.link_up and last is not None and now_ns - last <= self.link_timeout_ns
            quality[i] = drone.quality if ok[i] else 0.0
            battery[i] = drone.battery_v
        return LinkStatus(link_ok=ok, link_quality=quality, battery_v=battery)

    def emergency_stop(self, drone: int) -> None:
        link = self._drones[drone]
        with link.lock:
            link.estop_requested = True
        link.wake.set()

    def set_params(self, drone: int, params: Mapping[str, float | int]) -> None:
        link = self._drones[drone]
        with link.lock:
            for name, value in params.items():
                if name not in link.pending_params and len(link.pending_params) >= PARAM_CAPACITY:
                    self.message(f"{link.label}: too many parameter changes pending, {name} dropped")
                    continue
                link.pending_params[name] = value

    def close(self) -> None:
        """Stop streaming, close every link (cflib sends one last zero setpoint) and end the threads."""
        if self.closing.is_set():
            return
        self.closing.set()
        for drone in self._drones:
            drone.wake.set()
        for drone in self._drones:
            if drone.thread.is_alive():
                drone.thread.join(timeout=self.close_timeout_s)
            elif drone.thread.ident is None:  # never started
                drone._close_link()
        for drone in self._drones:
            if drone.thread.is_alive() and drone.cf is not None:
                # Still stuck in a send: at least stop cflib's ping thread, which is not a daemon
                # thread and would keep the process from exiting. Its stop() joins, so off this thread.
                threading.Thread(target=drone.cf.link_statistics.stop, name="radio-stop", daemon=True).start()
                self.message(f"{drone.label}: its link did not close within {self.close_timeout_s:g} s")

    # --- beyond the port: what the preflight check and the operator read ---

    def is_ready(self, drone: int) -> bool:
        """True once the drone's link answers and its log and parameter tables are loaded."""
        return self._drones[drone].ready

    def stats(self) -> list[DroneRadioStats]:
        return [drone.stats for drone in self._drones]

    def message(self, text: str) -> None:
        with self._messages_lock:
            if len(self._messages) == self._messages.maxlen:
                self.messages_dropped += 1
            self._messages.append(text)
        logger.info("%s", text)

    def drain_messages(self) -> list[str]:
        """Operator messages (connections, losses, failures) since the last call, oldest first."""
        with self._messages_lock:
            out = list(self._messages)
            self._messages.clear()
        return out
