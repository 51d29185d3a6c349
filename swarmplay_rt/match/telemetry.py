"""The telemetry ring: a preallocated record of every tick, filled in place (no allocation per tick).

Per tick: loop time, tick index, match phase code, and per drone the setpoint mode, thrust, roll and
pitch sent, and the mocap position (NaN when unseen). Only simulated or loop-clock quantities go in,
never compute times, so the same seeded run fills the same bytes.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from swarmplay_rt.ports import MocapFrame, SetpointBatch


class TelemetryRing:
    def __init__(self, n_drones: int, capacity: int = 1 << 15) -> None:
        if capacity < 1:
            raise ValueError("the telemetry ring needs room for at least one tick")
        self.n_drones = n_drones
        self.capacity = capacity
        self.t_ns = np.zeros(capacity, dtype=np.int64)
        self.tick = np.zeros(capacity, dtype=np.int64)
        self.phase = np.zeros(capacity, dtype=np.int8)
        self.mode = np.zeros((capacity, n_drones), dtype=np.int8)
        self.thrust = np.zeros((capacity, n_drones), dtype=np.uint16)
        self.roll_deg = np.zeros((capacity, n_drones), dtype=np.float32)
        self.pitch_deg = np.zeros((capacity, n_drones), dtype=np.float32)
        self.position_m = np.full((capacity, n_drones, 3), np.nan, dtype=np.float32)
        self.count = 0  # ticks recorded since the start (the ring keeps the newest `capacity`)

    def record(
        self, t_ns: int, tick: int, phase: int, setpoints: SetpointBatch, frame: MocapFrame | None
    ) -> None:
        i = self.count % self.capacity
        self.t_ns[i] = t_ns
        self.tick[i] = tick
        self.phase[i] = phase
        self.mode[i] = setpoints.mode
        self.thrust[i] = setpoints.thrust
        self.roll_deg[i] = setpoints.roll_deg
        self.pitch_deg[i] = setpoints.pitch_deg
        if frame is not None:
            self.position_m[i] = frame.positions_m
        else:
            self.position_m[i] = np.nan
        self.count += 1

    def _order(self) -> np.ndarray:
        n = min(self.count, self.capacity)
        start = self.count % self.capacity if self.count > self.capacity else 0
        return (np.arange(n) + start) % self.capacity

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded ticks, oldest first (copies)."""
        order = self._order()
        return {
            "t_ns": self.t_ns[order],
            "tick": self.tick[order],
            "phase": self.phase[order],
            "mode": self.mode[order],
            "thrust": self.thrust[order],
            "roll_deg": self.roll_deg[order],
            "pitch_deg": self.pitch_deg[order],
            "position_m": self.position_m[order],
        }

    def to_bytes(self) -> bytes:
        """The recorded ticks as one deterministic byte string (for same-seed comparisons)."""
        buffer = io.BytesIO()
        for name, array in self.arrays().items():
            buffer.write(name.encode())
            buffer.write(np.ascontiguousarray(array).tobytes())
        return buffer.getvalue()

    def save(self, path: str | Path) -> None:
        """Write the ring as an .npz that `np.load(..., allow_pickle=False)` reads. The zip entries
        carry a fixed date, so the same run writes the same bytes."""
        with zipfile.ZipFile(Path(path), "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for name, array in self.arrays().items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, np.ascontiguousarray(array), allow_pickle=False)
                archive.writestr(info, buffer.getvalue())
