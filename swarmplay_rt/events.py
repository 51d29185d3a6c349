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
    ILLEGAL_BOARD = "illegal_board"
    GAME_OVER = "game_over"


class Event(NamedTuple):
    """One event: when (integer ns of the loop clock), which drone (-1 for none), what, and words."""

    t_ns: int
    drone: int
    kind: EventKind
    text: str = ""
