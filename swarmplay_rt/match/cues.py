"""Cue sinks: what the people around the board see and hear.

A cue (ports.Cue) is raised by the match at turn boundaries only. Sinks:
- LogCues: the Python log.
- TerminalCues: one line per cue on a text stream.
- RadioCues: Crazyflie LED-ring and buzzer-deck parameters through RadioPort.set_params
  (`ring.effect`, `ring.solidRed/Green/Blue`, `sound.effect`, `sound.freq`).
- RecordedCues: keeps them in a list (tests, the display, the simulated human).
- CueFanOut: several sinks at once; a sink that raises never stops the others.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Iterable
from typing import ClassVar, TextIO

from swarmplay_rt.ports import Cue, CuePort, RadioPort

CUE_KINDS = (
    "start",
    "your_turn",
    "drone_coming",
    "coming_withdrawn",
    "result",
    "clear_board",
    "fix_board",
    "out_of_service",
)

# LED-ring deck effects (Crazyflie firmware ledring12): 0 off, 2 colour spinner, 7 solid colour, 11 siren.
RING_OFF = 0
RING_SPINNER = 2
RING_SOLID = 7
RING_SIREN = 11
# Buzzer deck effects (firmware sound_cf2): 0 off, 12 a plain tone at `sound.freq` Hz.
SOUND_OFF = 0
SOUND_TONE = 12

_log = logging.getLogger("swarmplay.cues")


def cue_text(kind: str, *, drone: int | None = None, cell: int | None = None, detail: str = "") -> str:
    """The operator-facing sentence for a cue kind."""
    if kind == "drone_coming":
        return f"Drone {drone} is coming to cell {cell}"
    if kind == "coming_withdrawn":
        return f"Drone {drone} is no longer coming to cell {cell}"
    texts = {
        "start": "Place an O card to start",
        "your_turn": "Your turn: place an O card",
        "clear_board": "Please take the O cards off the board",
        "fix_board": "Please fix the board",
        "out_of_service": "Out of service",
    }
    base = texts.get(kind, kind.replace("_", " ").capitalize())
    return f"{base}: {detail}" if detail else base


class LogCues:
    def __init__(self, logger: logging.Logger | None = None) -> None:
        self._logger = logger or _log

    def cue(self, cue: Cue) -> None:
        self._logger.info("cue %s at %.2f s: %s", cue.kind, cue.t_ns / 1e9, cue.text)


class TerminalCues:
    """One line per cue: `[   12.34 s] your_turn      Your turn: place an O card`."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self._stream = stream

    def cue(self, cue: Cue) -> None:
        stream = self._stream or sys.stdout
        stream.write(f"[{cue.t_ns / 1e9:9.2f} s] {cue.kind:<15} {cue.text}\n")
        stream.flush()


class RecordedCues:
    def __init__(self) -> None:
        self.cues: list[Cue] = []

    def cue(self, cue: Cue) -> None:
        self.cues.append(cue)

    def kinds(self) -> list[str]:
        return [c.kind for c in self.cues]


class CallbackCues:
    def __init__(self, callback: Callable[[Cue], None]) -> None:
        self._callback = callback

    def cue(self, cue: Cue) -> None:
        self._callback(cue)


class CueFanOut:
    """Forward each cue to every sink; a failing sink is logged and skipped (a cue never stops play)."""

    def __init__(self, sinks: Iterable[CuePort] = ()) -> None:
        self.sinks: list[CuePort] = list(sinks)

    def add(self, sink: CuePort) -> None:
        self.sinks.append(sink)

    def cue(self, cue: Cue) -> None:
        for sink in self.sinks:
            try:
                sink.cue(cue)
            except Exception:
                _log.exception("cue sink %s failed", type(sink).__name__)


def _ring(effect: int, rgb: tuple[int, int, int] = (0, 0, 0)) -> dict[str, int]:
    red, green, blue = rgb
    return {"ring.effect": effect, "ring.solidRed": red, "ring.solidGreen": green, "ring.solidBlue": blue}


class RadioCues:
    """LED ring and buzzer on the Crazyflies, set through RadioPort.set_params (asynchronous, never blocks).

    drone_coming: that drone shows solid blue and beeps once at 880 Hz before it takes off.
    coming_withdrawn: that drone shows again what every drone shows for the game's state (the
    last cue for all of them: the person's turn, say), its buzzer off.
    result: every drone green (drones won), red (the person won) or white (draw).
    your_turn / start: a slow colour spinner on every drone. out_of_service: siren, 440 Hz tone.
    clear_board / fix_board: solid amber. Drone numbers in cues are 1-based; set_params takes 0-based.
    """

    RESULT_COLOURS: ClassVar[dict[str, tuple[int, int, int]]] = {
        "drones": (0, 160, 0),
        "human": (160, 0, 0),
        "draw": (120, 120, 120),
    }

    def __init__(self, radio: RadioPort, n_drones: int) -> None:
        self._radio = radio
        self._n = n_drones
        # What every drone shows for the game's state: the last cue for all of them.
        self._state: dict[str, int] = {**_ring(RING_OFF), "sound.effect": SOUND_OFF}

    def _all(self, params: dict[str, int]) -> None:
        self._state = params
        for drone in range(self._n):
            self._radio.set_params(drone, params)

    def cue(self, cue: Cue) -> None:
        kind = cue.kind
        if kind == "drone_coming" and cue.drone is not None:
            params = _ring(RING_SOLID, (0, 0, 200))
            params.update({"sound.effect": SOUND_TONE, "sound.freq": 880})
            self._radio.set_params(cue.drone - 1, params)
        elif kind == "coming_withdrawn" and cue.drone is not None:
            self._radio.set_params(cue.drone - 1, self._state)
        elif kind == "result":
            colour = self.RESULT_COLOURS[result_outcome(cue.text)]
            self._all({**_ring(RING_SOLID, colour), "sound.effect": SOUND_OFF})
        elif kind in ("start", "your_turn"):
            self._all({**_ring(RING_SPINNER), "sound.effect": SOUND_OFF})
        elif kind in ("clear_board", "fix_board"):
            self._all({**_ring(RING_SOLID, (160, 90, 0)), "sound.effect": SOUND_OFF})
        elif kind == "out_of_service":
            self._all({**_ring(RING_SIREN), "sound.effect": SOUND_TONE, "sound.freq": 440})


RESULT_TEXTS = {"drones": "The drones win", "human": "You win", "draw": "Draw"}


def result_text(outcome: str) -> str:
    """The result cue's text for an outcome ("drones", "human", "draw")."""
    return RESULT_TEXTS[outcome]


def result_outcome(text: str) -> str:
    """The outcome a result cue's text announces (inverse of result_text)."""
    for outcome, words in RESULT_TEXTS.items():
        if text.startswith(words):
            return outcome
    return "draw"
