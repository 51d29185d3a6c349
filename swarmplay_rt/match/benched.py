"""Drones benched in a game: one that came down short of its cell is never chosen again in that
game, and goes home as soon as a clear flight exists (a person is asked to carry it after a while).
"""

from __future__ import annotations

from collections import deque

from swarmplay_rt.events import Event, EventKind
from swarmplay_rt.match.flight_port import DronePhase, FlightPort
from swarmplay_rt.units import NS_PER_S


class BenchedDrones:
    """drones: the benched (0-based); home_by_hand_after_ns: how long a flight home is retried
    before CANNOT_FLY_HOME is raised (once) into `events`."""

    def __init__(self, flight: FlightPort, home_by_hand_after_ns: int, events: deque[Event] | None) -> None:
        self._flight = flight
        self._home_by_hand_after_ns = home_by_hand_after_ns
        self._events = events
        self.drones: set[int] = set()
        self._homeward: dict[int, int] = {}  # benched drones still to be sent home -> since (ns)
        self._benched_ns: dict[int, int] = {}  # when each was benched
        self._next_ns = 0

    def bench(self, drone: int, t_ns: int, *, fly_home: bool) -> None:
        """Bench `drone` for the rest of the game; fly_home: send it home (now, or once it can)."""
        self.drones.add(drone)
        self._benched_ns[drone] = t_ns
        if fly_home and not self._flight.return_to_pad(drone):
            self._homeward[drone] = t_ns  # no clear flight home now (a spare about to fly): retried

    def leaving(self, t_ns: int) -> bool:
        """A drone benched less than home_by_hand_after_ns ago is still on its way home by itself
        (being restarted, waiting for a clear flight, or flying home; not one a person was asked to
        carry): a spare's move may wait for it, since a drone down beside the cell it was to land
        on blocks every flight there."""
        return any(
            self._flight.phase(d) is not DronePhase.ON_PAD
            and self._homeward.get(d, 0) >= 0
            and t_ns - self._benched_ns[d] < self._home_by_hand_after_ns
            for d in self.drones
        )

    def tick(self, t_ns: int) -> None:
        """Retry the flights home, once a second."""
        if not self._homeward or t_ns < self._next_ns:
            return
        self._next_ns = t_ns + NS_PER_S
        for drone, since in sorted(self._homeward.items()):
            if self._flight.return_to_pad(drone):
                del self._homeward[drone]
            elif t_ns - since >= self._home_by_hand_after_ns and since >= 0:
                self._homeward[drone] = -1  # said once: a person must carry it home
                if self._events is not None:
                    self._events.append(
                        Event(int(t_ns), drone, EventKind.CANNOT_FLY_HOME, f"drone {drone + 1}")
                    )
