"""Simulated motion capture: noisy, one frame late, with dropouts and occasional outliers (seeded)."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from swarmplay_rt.ports import MocapFrame


class SimMocap:
    """Implements MocapPort. The world calls `capture` at every mocap period; `latest` returns the
    newest frame whose latency (`latency_ns`, default one period) has passed. A frame is stamped
    with its arrival time less `assumed_latency_ns` (one period), as the real adapter stamps its
    frames less a configured latency: with the default latency the stamp is the capture time,
    with another one it is off by the difference, which the loop cannot know.

    noise_m: standard deviation per axis. dropout_prob: chance per body per frame of not being
    seen; a dropout lasts a geometric number of frames (mean 1 / (1 - burst_prob)).
    outlier_prob: chance per body per frame of a wrong position 5-30 cm off.
    """

    def __init__(
        self,
        n_drones: int,
        rng: np.random.Generator,
        *,
        noise_m: float = 0.0005,
        dropout_prob: float = 0.003,
        burst_prob: float = 0.5,
        outlier_prob: float = 0.001,
        latency_ns: int = 10_000_000,
        assumed_latency_ns: int = 10_000_000,
    ) -> None:
        self.n = n_drones
        self.rng = rng
        self.noise_m = noise_m
        self.dropout_prob = dropout_prob
        self.burst_prob = burst_prob
        self.outlier_prob = outlier_prob
        self._dropped = [False] * n_drones  # per body: in a dropout
        # Fault injection: bodies forced unseen (occlusion, a marker lost).
        self.blocked = np.zeros(n_drones, dtype=bool)
        self.latency_ns = int(latency_ns)
        self.assumed_latency_ns = int(assumed_latency_ns)
        # Frames captured and not yet delivered: (capture time, seq, positions, quaternions, seen).
        self._pending: deque[tuple[int, int, np.ndarray, np.ndarray, np.ndarray]] = deque()
        self._latest: MocapFrame | None = None
        self._seq = 0
        self._quat = np.zeros((n_drones, 4))
        # What frames hand out (read-only, shared by the frames while nothing changes): the bodies'
        # quaternions as of the last change of attitude, and all seen.
        self._quat_frame = self._quat.copy()
        self._quat_frame.flags.writeable = False
        self._all_seen = np.ones(n_drones, dtype=bool)
        self._all_seen.flags.writeable = False
        self._quat_att = [[math.nan] * 3 for _ in range(n_drones)]

    def capture(self, t_ns: int, pos_m: np.ndarray, att_rad: np.ndarray) -> None:
        """Take a frame of the true state at t_ns; deliver the previous one."""
        n = self.n
        rng = self.rng
        pos = pos_m + rng.normal(0.0, self.noise_m, size=(n, 3))
        # Dropout continues, dropout starts, outlier: the same draws, compared in plain floats.
        cont, start, wild = rng.random((3, n)).tolist()
        burst, drop = self.burst_prob, self.dropout_prob
        dropped = [
            (was and c < burst) or s < drop for was, c, s in zip(self._dropped, cont, start, strict=True)
        ]
        self._dropped = dropped
        if min(wild) < self.outlier_prob:
            outlier = np.array(wild) < self.outlier_prob
            offs = rng.uniform(0.05, 0.3, size=(n, 3)) * rng.choice([-1.0, 1.0], size=(n, 3))
            pos[outlier] += offs[outlier]
        quat = self._quaternions(att_rad)
        blocked = self.blocked.tolist()
        if True in dropped or True in blocked:
            unseen = [d or b for d, b in zip(dropped, blocked, strict=True)]
            mask = np.array(unseen, dtype=bool)
            pos[mask] = np.nan
            quat = quat.copy()
            quat[mask] = np.nan
            seen = ~mask
        else:
            seen = self._all_seen
        self._seq += 1
        pending = self._pending
        pending.append((t_ns, self._seq, pos, quat, seen))
        due = None
        while pending and pending[0][0] + self.latency_ns <= t_ns:
            due = pending.popleft()
        if due is not None:
            _, seq, p, q, seen = due
            self._latest = MocapFrame(
                timestamp_ns=t_ns - self.assumed_latency_ns,
                seq=seq,
                positions_m=p,
                quaternions_xyzw=q,
                seen=seen,
            )

    def _quaternions(self, att_rad: np.ndarray) -> np.ndarray:
        """The bodies' quaternions (n, 4), read-only: a new array when a body has rotated (only the
        rotated ones recomputed), else the last one again."""
        now = att_rad.tolist()
        last = self._quat_att
        if now != last:  # NaN at first: unequal
            changed = [i for i, a in enumerate(now) if a != last[i]]
            if len(changed) > 4:
                self._quat[changed] = _quat_xyzw(att_rad[changed])
            else:
                for i in changed:
                    self._quat[i] = _quat_of(*now[i])
            self._quat_att = now
            self._quat_frame = self._quat.copy()
            self._quat_frame.flags.writeable = False
        return self._quat_frame

    def restart(self) -> None:
        """Forget the frames in flight (the world was rearranged by hand)."""
        self._pending.clear()
        self._latest = None

    def latest(self) -> MocapFrame | None:
        return self._latest

    def close(self) -> None:
        pass


def _quat_of(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """`_quat_xyzw` of one body, in plain floats."""
    r, p, y = roll / 2.0, -pitch / 2.0, yaw / 2.0
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def _quat_xyzw(att_rad: np.ndarray) -> np.ndarray:
    """Quaternion (x, y, z, w) of R = Rz(yaw) Ry(-pitch_nose_up) Rx(roll)."""
    r = att_rad[:, 0] / 2.0
    p = -att_rad[:, 1] / 2.0
    y = att_rad[:, 2] / 2.0
    cr, sr = np.cos(r), np.sin(r)
    cp, sp = np.cos(p), np.sin(p)
    cy, sy = np.cos(y), np.sin(y)
    q = np.empty((att_rad.shape[0], 4))
    q[:, 0] = sr * cp * cy - cr * sp * sy
    q[:, 1] = cr * sp * cy + sr * cp * sy
    q[:, 2] = cr * cp * sy - sr * sp * cy
    q[:, 3] = cr * cp * cy + sr * sp * sy
    return q
