"""Typed events of the flight stack and the match, shared by everything that reacts to them.

The flight stack and the match each keep a bounded ring of `Event`s. Faults, the display and the
reliability tools judge what happened by `EventKind` and the event's fields, never by its text: the
text is for people (logs, the operator page) and may be reworded freely.
"""

from __future__ import annotations

from enum import Enum
from typing import NamedTuple


class EventKind(Enum):
    """What happened. The values are stable names (they appear in logs and JSON)."""

    # --- flight: missions ---
    SCHEDULED = "scheduled"
    NO_PLAN = "no_plan"
    NO_CLEAR_START = "no_clear_start"
    TAKE_OFF = "take_off"
    REPLANNED = "replanned"
    # Pushed far off its descent low over the surfaces: climbs clear before it comes back.
    PUSHED_OFF = "pushed_off"
    LANDED_ON_CELL = "landed_on_cell"
    HOME_ON_PAD = "home_on_pad"
    LANDED_AWAY = "landed_away"
    FOUND_AWAY = "found_away"  # seen at start-up resting away from its pad
    # --- flight: safety ---
    HOLD_HAND = "hold_hand"
    HOLD_POSE = "hold_pose"
    HOLD_SEPARATION = "hold_separation"
    GEOFENCE_LAND = "geofence_land"
    LINK_LOST_LAND = "link_lost_land"
    # Silent past the firmware's 2 s watchdog in flight: its motors were cut, it is locked until
    # restarted; then the restart over the radio, and the drone answering again.
    FIRMWARE_LOCKED = "firmware_locked"
    RESTART_SENT = "restart_sent"
    RESTARTED = "restarted"
    BATTERY_LAND = "battery_land"
    POSE_LOST_BLIND = "pose_lost_blind"
    FAULT = "fault"
    FAULT_CLEARED = "fault_cleared"
    SET_DOWN = "set_down"
    EMERGENCY_STOP = "emergency_stop"
    INTERNAL_ERROR = "internal_error"
    # --- match ---
    MATCH_START = "match_start"
    MATCH_PHASE = "match_phase"
    HUMAN_MOVE = "human_move"
    DRONE_MOVE = "drone_move"
    ILLEGAL_BOARD = "illegal_board"  # the game pauses with a fix_board cue
    MATCH_RESUMED = "match_resumed"  # the board is legal again: play goes on
    GAME_OVER = "game_over"
    GAME_RECORDED = "game_recorded"  # the game's record went to the records port
    SESSION_STOPPED = "session_stopped"  # a stop request ended the session (everything landed)
    # --- the kiosk's guards and the operator channel ---
    HAND_HOLD = "hand_hold"  # the hand guard holds every take-off and descent
    HAND_CLEAR = "hand_clear"
    TAKEOFF_ABORTED = "takeoff_aborted"  # a take-off the motion capture did not see happen
    CAMERA_SILENT = "camera_silent"  # no readable frame for a while, the game waits
    CAMERA_BACK = "camera_back"
    RECORDS_FAILING = "records_failing"  # a record could not be written; it waits in memory
    RECORDS_WRITTEN_AGAIN = "records_written_again"  # every waiting record is written
    RECORD_DROPPED = "record_dropped"
    CANNOT_FLY_HOME = "cannot_fly_home"  # no clear flight home for a while: a person must carry it


class Event(NamedTuple):
    """One event: when (integer ns of the loop clock), which drone (-1 for none), what, and words."""

    t_ns: int
    drone: int
    kind: EventKind
    text: str = ""
