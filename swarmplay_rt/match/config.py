"""What a game is made of, apart from its state machine: its phases, its timing, its moves, faults
and counters (`match.match.Match` plays it)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from swarmplay_rt.units import NS_PER_S


class Phase(StrEnum):
    ATTRACT = "attract"
    HUMAN_TURN = "human_turn"
    DRONE_TURN = "drone_turn"
    PAUSED = "paused"
    GAME_OVER = "game_over"
    RETURNING = "returning"
    CLEARING = "clearing"
    DONE = "done"
    STOPPING = "stopping"
    OUT_OF_SERVICE = "out_of_service"


PHASE_CODES = {phase: i for i, phase in enumerate(Phase)}
"""A small integer per phase, for the telemetry ring."""

FINAL_PHASES = (Phase.DONE, Phase.OUT_OF_SERVICE)


@dataclass(frozen=True, slots=True)
class MatchConfig:
    """Timing of one game. Times in integer nanoseconds of the loop's clock."""

    # At most one frame every 250 ms while the board is watched: the debouncer's default (three
    # identical readings spanning half a second) then confirms a move on the third frame.
    camera_interval_ns: int = 250_000_000
    # While the latest frame shows a hand over the board, the next one comes this soon: the answer
    # (and its "drone coming" cue) waits for the frame that shows the hand gone, on average half
    # an interval after it left (0.125 s at 250 ms, 0.05 s at 100 ms; tools/response_breakdown.py,
    # `cue`). A hand is over the board for a second or so per move: a few frames more per turn.
    hand_camera_interval_ns: int = 100_000_000
    # A drone reported landed (mocap: within 1 cm of its resting height, slow) can still be settling
    # with its propellers spinning down, a few millimetres above the board, for up to ~0.16 s
    # (simulated identified model, `swarmplay demo --games 1 --seed 5`): no frame is taken before
    # this long after a landing, so the camera never looks while a drone is still in the air.
    landing_settle_ns: int = 250_000_000
    clear_frames: int = 3  # consecutive readings that must agree before the board counts as clear
    no_hand_frames: int = 2  # consecutive hand-free readings before the drones go back to their pads
    drone_move_timeout_ns: int = 30 * NS_PER_S
    assign_timeout_ns: int = 5 * NS_PER_S  # a drone must become ready to fly within this
    return_timeout_ns: int = 60 * NS_PER_S
    # Turn-boundary work that has used more than this much of its tick (on the loop's clock) defers
    # the flight command it leads to by one tick, so a take-off never starts in an overrunning tick
    # and the setpoint stream from take-off on has no gap.
    late_work_ns: int = 5_000_000
    # A person who leaves in the middle of a game: after this long without a move (or with the board
    # left illegal) the game is abandoned, the drones go home and the board is cleared. None: wait.
    abandon_after_ns: int | None = None
    clear_reminder_ns: int = 20 * NS_PER_S  # "please clear the board" again while it is not clear
    # A drone that comes down before reaching its cell (take-off aborted, landed in place on a lost
    # pose or link) is sent home and a spare flies the move instead, at most this often per game.
    max_swaps: int = 3
    # A benched drone with no clear flight home for this long is reported (CANNOT_FLY_HOME) for a
    # person to carry home; the match keeps trying to fly it home meanwhile.
    home_by_hand_after_ns: int = 10 * NS_PER_S


@dataclass(slots=True)
class MoveRecord:
    player: str  # "human" or "drones"
    cell: int
    t_ns: int  # when the move was confirmed (human) or the drone's landing confirmed (drones)
    drone: int | None = None  # 1-based drone number for drone moves
    decided_ns: int | None = None  # when the lookup was made (drone moves)


@dataclass(slots=True)
class MatchFault:
    t_ns: int
    kind: str
    detail: str


@dataclass(slots=True)
class MatchCounters:
    """What the timing analysis checks: work done at turn boundaries, per game."""

    frames_requested: int = 0
    frames_read: int = 0
    frames_while_flying: int = 0
    read_failures: int = 0  # frames whose reading failed (the reader raised or did not answer)
    lookups: int = 0
    drone_moves: int = 0
