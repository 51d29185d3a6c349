"""The fault catalogue: every fault the simulation can inject, and the safe behaviour it must cause.

A fault is *survived* when all of these hold (its class in `faults/kinds/` judges 2 from typed events,
`run.py` the rest):
1. it fired: its trigger condition came true after its seeded arming time and it was applied (a
   fault asked for that never fired is not survived: it was not tried, and the run exits 1);
2. its defined safe behaviour (`FaultSpec.behaviour`) was observed within its observation window;
3. no exception escaped: no loop stage fault and no flight-stack internal error during the run;
4. zero collisions and zero geofence violations in the simulated truth during the run;
5. the session kept playing (a later game event after the fault) or ended cleanly (stopped with
   nothing flying and the interrupted game recorded);
6. records intact: every finished game is in the records, which parse, and none was dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmplay_rt.errors import InputError


@dataclass(frozen=True, slots=True)
class FaultSpec:
    name: str
    summary: str  # what goes wrong, in operator words
    behaviour: str  # the defined safe behaviour, which must be observed
    ends_session: bool = False  # fired last when several faults are asked for


FAULT_LIST: tuple[FaultSpec, ...] = (
    FaultSpec(
        "mocap_dropout_one",
        "the motion capture loses one flying drone for 0.2 s",
        "hold: that drone stops on its filter's prediction, then carries on when seen again",
    ),
    FaultSpec(
        "mocap_dropout_all",
        "the motion capture loses every drone for 0.2 s while one flies",
        "hold: every flying drone stops on its prediction, then carries on",
    ),
    FaultSpec(
        "mocap_lost_one",
        "the motion capture loses a drone flying over the board for 0.8 s (past the 0.3 s lost limit)",
        "land in place: the drone descends blind; seen again while still in the air it is replanned "
        "and flies on to its own cell, else it comes down, is sent home and a spare flies the move",
    ),
    FaultSpec(
        "mocap_outlier",
        "three frames put a flying drone 25 cm away from where it is",
        "the filter gates the jumps out (outliers rejected); the flight goes on",
    ),
    FaultSpec(
        "mocap_nan",
        "the motion capture reports a flying drone as seen with NaN position and attitude for 0.15 s",
        "hold: NaN poses count as missing, the drone holds on its prediction, then carries on",
    ),
    FaultSpec(
        "radio_link_lost",
        "the radio link of a drone flying over the board drops for 0.4 s",
        "land in place: the drone lands where it is (off its cell), then is sent home (flown, or "
        "carried by the attendant when no clear flight exists); a spare flies the move",
    ),
    FaultSpec(
        "battery_low",
        "the battery of the drone next in line reads low (3.6 V) during a game",
        "swap a drone: a spare takes the next move; the low drone stays on its pad",
    ),
    FaultSpec(
        "takeoff_failure",
        "a drone's motors do not spin up when it is sent to a cell",
        "swap a drone: the take-off is aborted (motors off) and a spare flies the move",
    ),
    FaultSpec(
        "camera_no_frames",
        "the camera delivers no frame for 3 s during the person's turn",
        "hold the game: no move is accepted and nothing takes off; the operator is told; play resumes",
    ),
    FaultSpec(
        "camera_black",
        "the camera delivers black frames for 3 s during the person's turn",
        "hold the game: black frames are unreadable, no move is accepted and nothing takes off; resumes",
    ),
    FaultSpec(
        "hand_during_takeoff",
        "a hand comes over the drone's target cell for 3 s as the drone takes off",
        "hold: the drone waits at transit altitude and descends only after the hand has gone",
    ),
    FaultSpec(
        "hand_during_descent",
        "a hand comes over the target cell for 1.5 s as a drone descends onto it",
        "hold: the drone climbs back to transit altitude and lands only after the hand has gone",
    ),
    FaultSpec(
        "illegal_occupied",
        "an O card is put on a drone's cell",
        "pause the game with a fix_board cue; resume once the card is taken back",
    ),
    FaultSpec(
        "illegal_two_cards",
        "two O cards are put down at once",
        "pause the game with a fix_board cue; resume once the extra cards are taken back",
    ),
    FaultSpec(
        "card_removed",
        "an O card is taken off the board during the game",
        "pause the game with a fix_board cue; resume once the card is back",
    ),
    FaultSpec(
        "card_moved",
        "an O card is moved to another cell during the game",
        "pause the game with a fix_board cue; resume once the card is back on its cell",
    ),
    FaultSpec(
        "slow_turn_work",
        "five turn-boundary readings of the board take 25 ms each (simulated work)",
        "overruns are counted and skipped, never bursted; no take-off starts in an overrunning tick",
    ),
    FaultSpec(
        "records_disk_full",
        "the records disk is full (writes raise ENOSPC) for the next two game records",
        "keep playing; the unwritten records wait in a bounded buffer, the operator is told, and "
        "they are written in order once the disk takes them again",
    ),
    FaultSpec(
        "sigterm_in_flight",
        "the stop signal (SIGTERM) arrives while a drone flies",
        "land in place: every flying drone lands, motors off, the interrupted game is recorded, the "
        "session ends; restarted (as the service manager does), play goes on to the games asked",
        ends_session=True,
    ),
)

FAULTS: dict[str, FaultSpec] = {spec.name: spec for spec in FAULT_LIST}


def parse_fault_names(text: str) -> tuple[str, ...]:
    """`NAME[,NAME...]` or `all` as fault names in catalogue order, those that end the session last.

    Raises InputError with a one-line reason listing the valid names for an unknown or empty list.
    """
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    valid = ", ".join(FAULTS)
    if not names:
        raise InputError(f"--faults needs fault names or 'all' (valid: {valid})")
    unknown = [n for n in names if n not in FAULTS and n != "all"]
    if unknown:
        raise InputError(f"unknown fault {unknown[0]!r}; valid faults: {valid}, or all")
    if "all" in names:
        names = list(FAULTS)
    chosen = [spec.name for spec in FAULT_LIST if spec.name in names]
    return tuple(sorted(chosen, key=lambda n: FAULTS[n].ends_session))
