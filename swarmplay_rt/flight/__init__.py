"""Flight core (pure): estimation, trajectories, control, separation, and the per-tick pipeline."""

from swarmplay_rt.flight.estimation import Health
from swarmplay_rt.flight.swarm import DronePhase, FlightStack

__all__ = ["DronePhase", "FlightStack", "Health"]
