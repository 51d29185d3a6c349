"""The mocap adapter on the `motioncapture` package (implements ports.MocapPort).

Types: vicon, vrpn, optitrack, qualisys (the real systems) and mock (the package's own stand-in,
which serves fixed rigid bodies at a fixed rate). libmotioncapture reports positions in metres and
orientations as quaternions (w, x, y, z); the frame handed to the loop holds them as (x, y, z, w).

Everything that can block runs on the adapter's own thread: `motioncapture.connect` (which, for
an absent Vicon host, blocks inside the Vicon SDK, so it runs on a further helper thread and is
reported after `connect_timeout_s` without starting a second attempt) and `waitForNextFrame()`.
Each frame becomes a MocapFrame stamped with the loop clock's time of arrival minus the system's
latency; `latest()` hands over a reference to the newest one and never waits.

What goes wrong is counted and told, never raised into the loop: a drone's body missing from a
frame or streaming NaN (seen False, NaN pose), a body that no drone uses (an unknown name), a lost
connection (retried every `retry_interval_s`). Messages go to a bounded queue (`drain_messages`).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmplay_rt.ports import Clock, MocapFrame

logger = logging.getLogger(__name__)

MOCAP_TYPES = ("vicon", "vrpn", "optitrack", "qualisys", "mock")
MESSAGE_CAPACITY = 64
UNKNOWN_NAMES_CAPACITY = 32  # distinct unknown body names remembered (and reported once each)
RATE_WINDOW = 200  # frames over which the rate and the seen fraction are measured

_SEEN, _INVALID, _ABSENT = 0, 1, 2

ConnectFn = Callable[[str, dict[str, str]], Any]


def _motioncapture_connect(kind: str, config: dict[str, str]) -> Any:
    import motioncapture

    return motioncapture.connect(kind, config)


def mock_rigid_bodies(positions_m: Mapping[str, Sequence[float]]) -> str:
    """The motioncapture "mock" type's `rigid_bodies` option: name(x,y,z,qw,qx,qy,qz);... at rest, level."""
    parts = []
    for name, (x, y, z) in positions_m.items():
        parts.append(f"{name}({x:.6f},{y:.6f},{z:.6f},1,0,0,0)")
    return ";".join(parts)


@dataclass(slots=True)
class MocapStats:
    """What the adapter has seen. Rates in hertz on the loop's clock, over the last RATE_WINDOW frames."""

    connected: bool
    connect_attempts: int
    frames: int
    rate_hz: float
    seen_fraction: np.ndarray  # (n,) share of recent frames in which each drone's body was seen
    missing: np.ndarray  # (n,) frames in which the body was absent
    nan_poses: np.ndarray  # (n,) frames in which the body's pose was not finite
    unknown_bodies: tuple[str, ...] = field(default_factory=tuple)
    last_error: str = ""
    # Wall seconds since the last frame (or since the connection if none came yet), None if not
    # connected: some SDKs "connect" to an absent host at once and then wait for frames forever.
    silent_s: float | None = None


class MotionCaptureMocap:
    """MocapPort for the drones whose bodies are `rigid_bodies` (drone i is rigid_bodies[i])."""

    def __init__(
        self,
        rigid_bodies: Sequence[str],
        clock: Clock,
        *,
        kind: str = "vicon",
        host: str = "",
        options: Mapping[str, str] | None = None,
        connect_timeout_s: float = 5.0,
        retry_interval_s: float = 1.0,
        latency_ns: int = 0,
        connect: ConnectFn | None = None,
        close_timeout_s: float = 1.0,
        start: bool = True,
    ) -> None:
        if kind not in MOCAP_TYPES:
            raise ValueError(f"unknown motion capture type {kind!r} (known: {', '.join(MOCAP_TYPES)})")
        if len(set(rigid_bodies)) != len(rigid_bodies) or not rigid_bodies:
            raise ValueError("rigid body names must be given, one distinct name per drone")
        self.names = tuple(rigid_bodies)
        self._index = {name: i for i, name in enumerate(self.names)}
        self.clock = clock
        self.kind = kind
        self.host = host
        self._config = {str(k): str(v) for k, v in (options or {}).items()}
        if host:
            self._config.setdefault("hostname", host)
        self.connect_timeout_s = float(connect_timeout_s)
        self.retry_interval_s = float(retry_interval_s)
        self.latency_ns = int(latency_ns)
        self.close_timeout_s = float(close_timeout_s)
        self._connect = connect or _motioncapture_connect

        n = len(self.names)
        self._latest: MocapFrame | None = None
        self._seq = 0
        self._missing = np.zeros(n, dtype=np.int64)
        self._nan = np.zeros(n, dtype=np.int64)
        self._state = np.full(n, _SEEN)  # report a body's absence from the first frame on
        self._unknown: list[str] = []
        self._recent: deque[tuple[int, np.ndarray]] = deque(maxlen=RATE_WINDOW)
        self._stats_lock = threading.Lock()
        self._messages: deque[str] = deque(maxlen=MESSAGE_CAPACITY)
        self.messages_dropped = 0
        self._connected = False
        self._connected_at_s = 0.0
        self._last_frame_s = 0.0
        self._attempts = 0
        self._last_error = ""
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"mocap-{kind}", daemon=True)
        if start:
            self._thread.start()

    @property
    def where(self) -> str:
        return f"{self.kind} at {self.host}" if self.host else self.kind

    # --- MocapPort ---

    def latest(self) -> MocapFrame | None:
        return self._latest

    def close(self) -> None:
        """Stop the thread. A wait inside the mocap library cannot be interrupted: it is left behind."""
        self._closing.set()
        if self._thread.is_alive():
            self._thread.join(timeout=self.close_timeout_s)

    # --- beyond the port ---

    @property
    def connected(self) -> bool:
        return self._connected

    def stats(self) -> MocapStats:
        with self._stats_lock:
            recent = list(self._recent)
            missing = self._missing.copy()
            nan = self._nan.copy()
            unknown = tuple(self._unknown)
        n = len(self.names)
        rate = 0.0
        if len(recent) >= 2 and recent[-1][0] > recent[0][0]:
            rate = (len(recent) - 1) * 1e9 / (recent[-1][0] - recent[0][0])
        seen = np.mean([s for _, s in recent], axis=0) if recent else np.zeros(n)
        silent_s = None
        if self._connected:
            silent_s = time.monotonic() - max(self._connected_at_s, self._last_frame_s)
        return MocapStats(
            connected=self._connected,
            connect_attempts=self._attempts,
            frames=self._seq,
            rate_hz=rate,
            seen_fraction=np.asarray(seen, dtype=float),
            missing=missing,
            nan_poses=nan,
            unknown_bodies=unknown,
            last_error=self._last_error,
            silent_s=silent_s,
        )

    def drain_messages(self) -> list[str]:
        with self._stats_lock:
            out = list(self._messages)
            self._messages.clear()
        return out

    def _message(self, text: str) -> None:
        with self._stats_lock:
            if len(self._messages) == self._messages.maxlen:
                self.messages_dropped += 1
            self._messages.append(text)
        logger.info("%s", text)

    # --- the adapter's thread ---

    def _run(self) -> None:
        while not self._closing.is_set():
            mocap = self._connect_with_timeout()
            if mocap is None:
                self._closing.wait(self.retry_interval_s)
                continue
            self._connected_at_s = time.monotonic()
            self._connected = True
            self._message(f"mocap: connected to {self.where}")
            try:
                while not self._closing.is_set():
                    mocap.waitForNextFrame()
                    bodies = mocap.rigidBodies
                    self._publish(self.clock.now_ns() - self.latency_ns, bodies)
            except Exception as exc:
                self._last_error = f"{type(exc).__name__}: {exc}"
                self._message(f"mocap: lost {self.where} ({self._last_error}); reconnecting")
            finally:
                self._connected = False
            self._closing.wait(self.retry_interval_s)

    def _connect_with_timeout(self) -> Any:
        """One connection attempt on a helper thread; told after connect_timeout_s, never duplicated."""
        result: dict[str, Any] = {}

        def attempt() -> None:
            try:
                result["mocap"] = self._connect(self.kind, dict(self._config))
            except Exception as exc:
                result["error"] = exc

        self._attempts += 1
        helper = threading.Thread(target=attempt, name="mocap-connect", daemon=True)
        helper.start()
        waited_s = 0.0
        while helper.is_alive() and not self._closing.is_set():
            helper.join(timeout=self.connect_timeout_s)
            if helper.is_alive():
                waited_s += self.connect_timeout_s
                self._last_error = f"no answer after {waited_s:g} s"
                self._message(
                    f"mocap: {self.where} does not answer ({waited_s:g} s); is the mocap PC on, "
                    "its data stream enabled and the host address right in calib/drones.toml?"
                )
        if "error" in result:
            exc = result["error"]
            self._last_error = f"{type(exc).__name__}: {exc}"
            self._message(
                f"mocap: cannot connect to {self.where} ({self._last_error}); retrying every "
                f"{self.retry_interval_s:g} s"
            )
            return None
        return result.get("mocap")

    def _publish(self, t_ns: int, bodies: Mapping[str, Any]) -> None:
        n = len(self.names)
        positions = np.full((n, 3), np.nan)
        quaternions = np.full((n, 4), np.nan)
        seen = np.zeros(n, dtype=bool)
        bad = np.zeros(n, dtype=bool)
        for name, body in bodies.items():
            i = self._index.get(name)
            if i is None:
                self._note_unknown(name)
                continue
            pose = _pose(body)
            if pose is None:
                bad[i] = True
                continue
            positions[i], quaternions[i] = pose
            seen[i] = True
        self._seq += 1
        frame = MocapFrame(
            timestamp_ns=int(t_ns),
            seq=self._seq,
            positions_m=positions,
            quaternions_xyzw=quaternions,
            seen=seen,
        )
        self._latest = frame
        self._last_frame_s = time.monotonic()
        with self._stats_lock:
            self._missing += ~seen & ~bad
            self._nan += bad
            self._recent.append((int(t_ns), seen))
        self._report_changes(seen, bad)

    def _report_changes(self, seen: np.ndarray, bad: np.ndarray) -> None:
        state = np.where(seen, _SEEN, np.where(bad, _INVALID, _ABSENT))
        for i in np.flatnonzero(state != self._state):
            label = f"rigid body {self.names[i]!r} (drone {i + 1})"
            if state[i] == _SEEN:
                self._message(f"mocap: {label} is seen again")
            elif state[i] == _INVALID:
                self._message(f"mocap: {label} has a NaN or invalid pose; check its markers")
            else:
                self._message(f"mocap: {label} is not seen; is it in view and enabled in the mocap software?")
        self._state = state

    def _note_unknown(self, name: str) -> None:
        if name in self._unknown:
            return
        with self._stats_lock:
            if len(self._unknown) >= UNKNOWN_NAMES_CAPACITY:
                return
            self._unknown.append(name)
        self._message(f"mocap: rigid body {name!r} is streamed but no drone in calib/drones.toml uses it")


def _pose(body: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """Position (m) and unit quaternion (x, y, z, w) of a motioncapture RigidBody, or None if invalid."""
    try:
        position = np.asarray(body.position, dtype=np.float64).reshape(3)
        r = body.rotation
        quaternion = np.array([r.x, r.y, r.z, r.w], dtype=np.float64)
    except (AttributeError, TypeError, ValueError):
        return None
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(quaternion))):
        return None
    norm = math.sqrt(float(quaternion @ quaternion))
    if norm < 0.5:  # a zero quaternion is how some systems say "not tracked"
        return None
    return position, quaternion / norm
