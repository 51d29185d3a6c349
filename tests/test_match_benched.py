"""Benched drones: sent home, retried, handed to a person after a while; a spare's move waits for
one still on its way home by itself, for a bounded time."""

from __future__ import annotations

from collections import deque

from swarmplay_rt.events import EventKind
from swarmplay_rt.flight import DronePhase
from swarmplay_rt.match.benched import BenchedDrones
from swarmplay_rt.units import NS_PER_S


class _Flight:
    """The two members BenchedDrones uses: a drone's phase, and a flight home that may be refused."""

    def __init__(self) -> None:
        self.phases = {0: DronePhase.DOWN}
        self.can_fly_home = False

    def phase(self, drone: int) -> DronePhase:
        return self.phases[drone]

    def return_to_pad(self, drone: int) -> bool:
        if self.can_fly_home:
            self.phases[drone] = DronePhase.RETURNING
        return self.can_fly_home


def test_a_spare_waits_for_a_benched_drone_on_its_way_home_but_not_for_ever():
    flight, events = _Flight(), deque()
    benched = BenchedDrones(flight, 10 * NS_PER_S, events)  # type: ignore[arg-type]
    benched.bench(0, 0, fly_home=True)  # down, locked: no flight home yet
    assert benched.leaving(1 * NS_PER_S)
    flight.can_fly_home = True  # restarted: the next retry sends it home
    benched.tick(2 * NS_PER_S)
    assert flight.phase(0) is DronePhase.RETURNING and benched.leaving(3 * NS_PER_S)
    flight.phases[0] = DronePhase.ON_PAD  # home: nothing to wait for
    assert not benched.leaving(4 * NS_PER_S)


def test_a_benched_drone_handed_to_a_person_is_not_waited_for():
    flight, events = _Flight(), deque()
    benched = BenchedDrones(flight, 10 * NS_PER_S, events)  # type: ignore[arg-type]
    benched.bench(0, 0, fly_home=True)
    for s in range(1, 12):
        benched.tick(s * NS_PER_S)
    assert [e.kind for e in events] == [EventKind.CANNOT_FLY_HOME]
    assert not benched.leaving(12 * NS_PER_S)
    # A drone flying home that never arrives (a fault on the way) is waited for 10 s at most.
    flight.phases[1] = DronePhase.FAULT
    benched.bench(1, 20 * NS_PER_S, fly_home=False)
    assert benched.leaving(29 * NS_PER_S) and not benched.leaving(30 * NS_PER_S)
