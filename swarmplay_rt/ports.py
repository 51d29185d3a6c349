"""Ports: the interfaces between the pure core and the edges.

The tick loop talks only to these. Each has a real adapter (wall clock, cflib, motioncapture,
cv2.VideoCapture, terminal, JSONL files) and a simulated one; the core never imports an adapter.

Rules every adapter keeps (docs/ARCHITECTURE.md, the ports):
- calls made from the tick thread never block: blocking work (radio sends, mocap waits, camera
  grabs) runs on the adapter's own thread and hands over the latest value only;
- hand-overs are bounded (latest value wins), never unbounded queues;
- times are integer nanoseconds on the loop's clock; lengths are metres, angles radians unless a
  library fixes degrees (cflib setpoints are degrees, noted in the names).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum, StrEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np

# ---------------------------------------------------------------------------------------------
# Clock


@runtime_checkable
class Clock(Protocol):
    """Time source of the loop. `now_ns` is monotonic; `sleep_until` waits for an absolute deadline."""

    def now_ns(self) -> int: ...

    def sleep_until(self, deadline_ns: int) -> None: ...


# ---------------------------------------------------------------------------------------------
# Motion capture


@dataclass(frozen=True, slots=True)
class MocapFrame:
    """One motion-capture frame for all drones, indexed by drone number 0..n-1.

    positions_m: (n, 3) float64 world-frame positions in metres, NaN where the body was not seen.
    quaternions_xyzw: (n, 4) float64 orientations, NaN where not seen.
    seen: (n,) bool, True where the body was tracked in this frame with finite values.
    timestamp_ns: capture time on the loop's clock. seq: frame counter of the source.
    """

    timestamp_ns: int
    seq: int
    positions_m: np.ndarray
    quaternions_xyzw: np.ndarray
    seen: np.ndarray


class MocapPort(Protocol):
    def latest(self) -> MocapFrame | None:
        """The newest frame, or None when none has arrived yet. Never blocks."""
        ...

    def close(self) -> None: ...


# ---------------------------------------------------------------------------------------------
# Radio (one Crazyflie per drone)


class SetpointMode(IntEnum):
    """What the radio sends for one drone this tick."""

    SILENT = 0  # send nothing (drone powered down on its pad, or handed back to the firmware)
    MOTORS_OFF = 1  # stream zero-thrust setpoints: motors off, thrust lock released, watchdog fed
    FLY = 2  # stream the attitude setpoint below
    # Restart the drone's flight computer (cflib `PowerSwitch.stm_power_cycle`, over the radio):
    # the only way out of the firmware's "locked" state (crazyflie-firmware supervisor.c:434-436,
    # supervisor_state_machine.c:326-333). Sent while the drone rests, once per request.
    RESTART = 3


@dataclass(slots=True)
class SetpointBatch:
    """The loop's output for all drones: exactly what cflib's `send_setpoint` carries.

    Preallocated once and filled in place every tick. roll_deg / pitch_deg in degrees with cflib's
    meaning (positive pitch = nose down, towards +x at yaw 0, cflib negates it on the wire for the
    firmware; positive roll towards -y), yaw_rate_dps in degrees per second (positive = clockwise
    seen from above, the firmware negates it), thrust 0..65535 (uint16), mode a SetpointMode.
    """

    roll_deg: np.ndarray
    pitch_deg: np.ndarray
    yaw_rate_dps: np.ndarray
    thrust: np.ndarray
    mode: np.ndarray

    @classmethod
    def zeros(cls, n_drones: int) -> SetpointBatch:
        return cls(
            roll_deg=np.zeros(n_drones),
            pitch_deg=np.zeros(n_drones),
            yaw_rate_dps=np.zeros(n_drones),
            thrust=np.zeros(n_drones, dtype=np.uint16),
            mode=np.zeros(n_drones, dtype=np.int8),
        )

    def copy_from(self, other: SetpointBatch) -> None:
        np.copyto(self.roll_deg, other.roll_deg)
        np.copyto(self.pitch_deg, other.pitch_deg)
        np.copyto(self.yaw_rate_dps, other.yaw_rate_dps)
        np.copyto(self.thrust, other.thrust)
        np.copyto(self.mode, other.mode)


@dataclass(slots=True)
class LinkStatus:
    """What the radio knows of each drone. Arrays of length n, updated off the tick thread.

    link_ok: bool, the link answered within the last 100 ms. link_quality: 0..1.
    battery_v: float volts from the `pm.vbat` log variable, NaN until known.
    """

    link_ok: np.ndarray
    link_quality: np.ndarray
    battery_v: np.ndarray


class RadioPort(Protocol):
    def submit(self, t_ns: int, setpoints: SetpointBatch) -> None:
        """Hand this tick's setpoints over (copied; latest value wins). Never blocks."""
        ...

    def link_status(self) -> LinkStatus:
        """A snapshot of link health and battery. Never blocks."""
        ...

    def emergency_stop(self, drone: int) -> None:
        """Stop drone's motors now (supervisor / emergency stop). Never blocks."""
        ...

    def set_params(self, drone: int, params: Mapping[str, float | int]) -> None:
        """Set firmware parameters (LED ring, buzzer) on a drone, asynchronously. Never blocks."""
        ...

    def close(self) -> None: ...


# ---------------------------------------------------------------------------------------------
# Camera


@dataclass(frozen=True, slots=True)
class CameraFrame:
    """An image of the board: uint8, (h, w, 3) BGR or (h, w) grey. timestamp_ns on the loop's clock."""

    timestamp_ns: int
    seq: int
    image: np.ndarray


class CameraPort(Protocol):
    def request(self) -> None:
        """Ask for a fresh frame (called at turn boundaries only). Never blocks."""
        ...

    def latest(self) -> CameraFrame | None:
        """The newest frame delivered since the last request, or None. Never blocks."""
        ...

    def close(self) -> None: ...


# ---------------------------------------------------------------------------------------------
# Board reading (vision) and its debounced verdicts: what the match learns of the board


class CellState(StrEnum):
    EMPTY = "empty"
    HUMAN = "human"
    DRONE = "drone"
    UNKNOWN = "unknown"


_CELL_VALUE = {CellState.EMPTY: 0, CellState.DRONE: 1, CellState.HUMAN: -1, CellState.UNKNOWN: None}


@dataclass(frozen=True)
class BoardReading:
    """One frame's reading: a state and a confidence (0..1) per cell 1..9.

    hand_over_board: a hand, an arm or something else covers part of the grid.
    problem: why the frame could not be read at all (too dark, no grid in view, not an image), else None.
    """

    cells: tuple[CellState, ...]
    confidence: tuple[float, ...]
    hand_over_board: bool
    problem: str | None = None

    @classmethod
    def unreadable(cls, problem: str) -> BoardReading:
        """A frame that could not be read at all: nine unknown cells, and why."""
        return cls((CellState.UNKNOWN,) * 9, (0.0,) * 9, False, problem)

    def as_values(self) -> tuple[int | None, ...]:
        """Board values (0 empty, +1 drone, -1 human; None unknown) for cells 1..9."""
        return tuple(_CELL_VALUE[c] for c in self.cells)

    def to_json(self) -> dict[str, Any]:
        return {
            "cells": [c.value for c in self.cells],
            "confidence": [round(float(c), 3) for c in self.confidence],
            "hand_over_board": bool(self.hand_over_board),
            "problem": self.problem,
        }


class Verdict(StrEnum):
    WAITING = "waiting"  # not stable long enough yet, or cells unknown
    HAND_OVER_BOARD = "hand_over_board"
    CONSISTENT = "consistent"  # the stable reading matches the believed board
    MOVE = "move"  # exactly one new O card on an empty cell: `cell`
    ILLEGAL = "illegal"  # a stable change that is not one legal move: `reason`


@dataclass(frozen=True)
class DebounceResult:
    verdict: Verdict
    cell: int | None = None  # 1..9 for MOVE
    reason: str | None = None  # for ILLEGAL (and why WAITING, when a cell is unknown)
    stable_frames: int = 0
    stable_ns: int = 0
    # WAITING on a reading that is one legal move, not yet stable long enough: its cell (1..9).
    # A hint only (the match may announce its answer early); nothing is played on it.
    candidate_cell: int | None = None

    @property
    def is_move(self) -> bool:
        return self.verdict is Verdict.MOVE


class BoardReaderPort(Protocol):
    def read(self, image: np.ndarray) -> BoardReading:
        """Read the board in one camera image (turn boundaries only)."""
        ...


class BoardReadsPort(Protocol):
    """Board reading off the tick: a frame is handed over and its reading picked up in a later
    tick. One read at a time (one slot, never a queue); nothing here blocks the tick, except where
    a simulated rig waits on purpose so that every run hands a reading over in the same tick.

    A read that fails (the reader raised, or it did not answer) comes back as an unreadable
    reading whose `problem` says so, and is counted in `failures` with its text in `last_failure`.
    """

    failures: int
    last_failure: str

    def submit(self, t_ns: int, image: np.ndarray) -> int | None:
        """Start reading `image` at loop time t_ns: a ticket, or None while another read holds the slot."""
        ...

    def take(self, t_ns: int, ticket: int) -> BoardReading | None:
        """The reading of `ticket` if it is handed over at loop time t_ns (at the earliest in the
        tick after its submission), else None."""
        ...

    def abandon(self, ticket: int) -> None:
        """The reading of `ticket` is no longer wanted: dropped when it is done, the slot freed."""
        ...


class DebouncerPort(Protocol):
    def update(self, t_ns: int, reading: BoardReading, believed: Sequence[int]) -> DebounceResult:
        """The verdict on the readings so far, against the board the match believes in."""
        ...

    def reset(self) -> None: ...


# ---------------------------------------------------------------------------------------------
# Cues and records


@dataclass(frozen=True, slots=True)
class Cue:
    """A signal to the people around the board.

    kind: one of "start", "your_turn", "drone_coming", "coming_withdrawn" (an early "drone coming"
    taken back: that drone is not coming after all), "result", "clear_board", "fix_board",
    "out_of_service". text: what a person reads ("Drone 3 is coming to cell 5").
    drone / cell: 1-based numbers where the cue concerns one, else None. t_ns: loop time.
    """

    t_ns: int
    kind: str
    text: str
    drone: int | None = None
    cell: int | None = None


class CuePort(Protocol):
    def cue(self, cue: Cue) -> None:
        """Show / play a cue. Called at turn boundaries; never blocks."""
        ...


class RecordsPort(Protocol):
    def append(self, record: Mapping[str, Any]) -> None:
        """Append one JSON record and flush it. Called at turn boundaries only."""
        ...

    def close(self) -> None: ...
