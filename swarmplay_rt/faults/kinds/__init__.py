"""One class per fault, in a module per family: `fire()` applies it to the simulated rig when its
trigger holds, `judge()` gives the verdict against the fault's own definition (catalogue.py), from
typed events only (`swarmplay_rt.events`: flight, match, session and the kiosk's guards) and
counters, never from the words of a log line.

| module | faults |
|---|---|
| `base.py` | `Fault`, the base: the event queries every judge uses |
| `mocap.py` | motion capture: dropouts of one or all drones, a drone lost, outlier and NaN frames |
| `landing.py` | a drone that lands in place over the board (`SentHomeSpareFlies`): the radio link lost |
| `drones.py` | a battery gone low, a take-off whose motors do not spin |
| `board.py` | the camera silent or black, a hand over the board, a board tampered with |
| `service.py` | slow turn work, a full disk under the records, a stop signal in flight |

How to add a fault: write a `Fault` subclass in its family's module with `name` (a catalogue
entry), `fire(t_ns)` (True once applied) and `judge(t_ns)` (None while undecided, else
`(survived, detail)`), and list it in `FAULT_CLASSES` below. `until_ns` makes the injector release
the fault (`release()`) at that time.
"""

from __future__ import annotations

from swarmplay_rt.faults.kinds.base import Fault, Verdict
from swarmplay_rt.faults.kinds.board import (
    BoardTampered,
    CameraBlack,
    CameraOutage,
    CardMoved,
    CardRemoved,
    HandDuringDescent,
    HandOverBoard,
    TwoCards,
)
from swarmplay_rt.faults.kinds.drones import BatteryLow, TakeoffFailure
from swarmplay_rt.faults.kinds.landing import RadioLinkLost, SentHomeSpareFlies
from swarmplay_rt.faults.kinds.mocap import MocapDropout, MocapDropoutAll, MocapLost, MocapNan, MocapOutlier
from swarmplay_rt.faults.kinds.service import RecordsDiskFull, SlowTurnWork, StopInFlight

FAULT_CLASSES: dict[str, type[Fault]] = {
    cls.name: cls
    for cls in (
        MocapDropout,
        MocapDropoutAll,
        MocapLost,
        MocapOutlier,
        MocapNan,
        RadioLinkLost,
        BatteryLow,
        TakeoffFailure,
        CameraOutage,
        CameraBlack,
        HandOverBoard,
        HandDuringDescent,
        BoardTampered,
        TwoCards,
        CardRemoved,
        CardMoved,
        SlowTurnWork,
        RecordsDiskFull,
        StopInFlight,
    )
}

__all__ = [
    "FAULT_CLASSES",
    "BatteryLow",
    "BoardTampered",
    "CameraBlack",
    "CameraOutage",
    "CardMoved",
    "CardRemoved",
    "Fault",
    "HandDuringDescent",
    "HandOverBoard",
    "MocapDropout",
    "MocapDropoutAll",
    "MocapLost",
    "MocapNan",
    "MocapOutlier",
    "RadioLinkLost",
    "RecordsDiskFull",
    "SentHomeSpareFlies",
    "SlowTurnWork",
    "StopInFlight",
    "TakeoffFailure",
    "TwoCards",
    "Verdict",
]
