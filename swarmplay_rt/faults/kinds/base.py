"""The base of every fault: `fire()` applies it to the simulated rig when its trigger holds,
`judge()` gives the verdict against the fault's own definition (catalogue.py), from typed events
only (`swarmplay_rt.events`: flight, match, session and the kiosk's guards) and counters, never
from the words of a log line."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

from swarmplay_rt.events import EventKind
from swarmplay_rt.match.config import Phase
from swarmplay_rt.units import NS_PER_S

if TYPE_CHECKING:
    from swarmplay_rt.faults.injector import FaultInjector, FaultRun

Verdict = tuple[bool, str]
# The game is decided (or its board being cleared): a move the fault waits for will not come.
DECIDED = (Phase.GAME_OVER, Phase.RETURNING, Phase.CLEARING)


class Fault:
    """A fault on the simulated rig, from firing to verdict."""

    name: ClassVar[str] = ""
    observe_ns: ClassVar[int] = 20 * NS_PER_S  # the behaviour must show within this of firing

    def __init__(self, injector: FaultInjector, run: FaultRun) -> None:
        self.inj = injector
        self.run = run
        self.until_ns: int | None = None  # released (undone) at this time, when set
        self.released_ns: int | None = None
        self._undo: list[Any] = []

    # -- what every fault defines ------------------------------------------------------------

    def fire(self, t_ns: int) -> bool:
        """Apply the fault if its trigger holds now; True once applied."""
        raise NotImplementedError

    def judge(self, t_ns: int) -> Verdict | None:
        """The verdict once decided (survived, detail); None while the behaviour may still show."""
        raise NotImplementedError

    def final_judge(self) -> Verdict | None:
        """A verdict that needs the run to be over (records closed); None: keep the last one."""
        return None

    # -- shared ------------------------------------------------------------------------------

    def step(self, t_ns: int) -> None:
        if self.until_ns is not None and self.released_ns is None and t_ns >= self.until_ns:
            self.release()
            self.released_ns = t_ns

    def release(self) -> None:
        """Undo what the fault applied (idempotent)."""
        while self._undo:
            self._undo.pop()()

    @property
    def drone(self) -> int:
        """The drone (0-based) the fault concerns, set when it fired."""
        assert self.run.drone is not None
        return self.run.drone

    @property
    def fired_ns(self) -> int:
        assert self.run.fired_ns is not None
        return self.run.fired_ns

    def saw(self, kind: EventKind, drone: int | None = None, since: int | None = None) -> bool:
        return self.first(kind, drone, since) is not None

    def first(self, kind: EventKind, drone: int | None = None, since: int | None = None) -> Any:
        t0 = self.fired_ns if since is None else since
        for ev in self.inj.events:
            if ev.t_ns >= t0 and ev.kind is kind and (drone is None or ev.drone == drone):
                return ev
        return None

    def moves_since(self, t0: int) -> list[int]:
        """The drones (0-based) that made a drone move since t0, in order."""
        return [ev.drone for ev in self.inj.events if ev.t_ns >= t0 and ev.kind is EventKind.DRONE_MOVE]

    def no_internal_error(self) -> bool:
        return not self.saw(EventKind.INTERNAL_ERROR)
