"""What the match layer (match, session, the kiosk's guards) asks of the flight stack.

`FlightStack` (swarmplay_rt.flight) implements it; the match tests drive the match with a small
fake that does. Every member is required: the hand-over-board interlock (`set_takeoff_hold`) is a
safety rule, so a flight stack without it does not type-check rather than silently flying under a
hand. Phases are `DronePhase` members, compared by identity, never by their names.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

from swarmplay_rt.flight import DronePhase
from swarmplay_rt.flight.separation import PlannedFlight

__all__ = ["AIRBORNE", "DronePhase", "EstimatesView", "FlightPort", "FlightView", "PlannedFlight"]

# Drones in the air (motors on, off the ground), whatever their mission.
AIRBORNE = (
    DronePhase.TAKING_OFF,
    DronePhase.TRANSIT,
    DronePhase.DESCENDING,
    DronePhase.RETURNING,
    DronePhase.HOLDING,
    DronePhase.LANDING_IN_PLACE,
)


class FlightPort(Protocol):
    """Drones are numbered 0..n-1, cells 1..9; positions in metres, world frame; times in ns."""

    @property
    def n(self) -> int:
        """How many drones."""
        ...

    @property
    def cell_of(self) -> Sequence[int | None]:
        """The cell each drone rests on (None: not on a cell)."""
        ...

    @property
    def takeoff_ns(self) -> np.ndarray:
        """Loop time each drone's current take-off began (ns)."""
        ...

    @property
    def rest_z_pad(self) -> np.ndarray:
        """Each drone's resting height on its pad (metres)."""
        ...

    def phase(self, drone: int) -> DronePhase: ...

    def flying(self, drone: int) -> bool:
        """Motors on and off the ground."""
        ...

    def any_flying(self) -> bool: ...

    def all_on_pads(self) -> bool: ...

    def estimate(self, drone: int) -> np.ndarray:
        """The estimated position now (metres, a copy)."""
        ...

    def choose_drone_for_cell(self, cell: int, exclude: Collection[int] = ()) -> int | None:
        """The drone to fly to `cell` now (none of `exclude`), or None when none is ready."""
        ...

    def fly_to_cell(self, drone: int, cell: int, *, warned_ns: int | None = None) -> bool:
        """Schedule the flight; False when it is refused (the drone cannot go now). It lifts off
        no sooner than the take-off warning after `warned_ns` (when "drone coming" was cued; None:
        now)."""
        ...

    def return_to_pad(self, drone: int) -> bool: ...

    def return_all_to_pads(self) -> int:
        """Send every drone not on its pad home; how many were sent."""
        ...

    def land_in_place(self, drone: int) -> None:
        """Land where it is (a flight still waiting to start is cancelled)."""
        ...

    def set_takeoff_hold(self, held: bool) -> None:
        """The hand-over-board interlock: while held nothing takes off, and a drone descending onto
        the board climbs back to transit altitude and waits."""
        ...


class EstimatesView(Protocol):
    """The per-drone state estimates as watchers read them (arrays indexed by drone)."""

    @property
    def pos_m(self) -> np.ndarray:
        """(n, 3) estimated positions (metres, world frame)."""
        ...

    @property
    def last_fix_ns(self) -> np.ndarray:
        """(n,) loop time of each drone's last accepted motion-capture fix (ns)."""
        ...

    @property
    def outliers_rejected(self) -> int:
        """Motion-capture frames the filters' gates have refused, over all drones."""
        ...


class FlightView(FlightPort, Protocol):
    """The FlightPort and what the edges that watch a match read besides (the exhibition display,
    the fault injector): goals, planned paths, estimates. Read-only: nothing here commands a drone."""

    @property
    def goal_cell(self) -> Sequence[int | None]:
        """The cell each drone is flying to (None: no cell flight)."""
        ...

    @property
    def plans(self) -> Sequence[PlannedFlight | None]:
        """Each drone's planned flight (sampled positions), None when it has none."""
        ...

    @property
    def est(self) -> EstimatesView: ...


if TYPE_CHECKING:  # the type checker proves the flight stack is a FlightPort and a FlightView
    from swarmplay_rt.flight import FlightStack

    def _flight_stack_is_a_flight_port(stack: FlightStack) -> FlightPort:
        return stack

    def _flight_stack_is_a_flight_view(stack: FlightStack) -> FlightView:
        return stack
