"""Simulation of the rig: quadrotor physics, simulated mocap and simulated radio (the ports of
swarmplay_rt.ports), driven by the simulated clock. Used by every test and demo."""

from swarmplay_rt.sim.mocap import SimMocap
from swarmplay_rt.sim.radio import SimRadio
from swarmplay_rt.sim.world import SwarmSim

__all__ = ["SimMocap", "SimRadio", "SwarmSim"]
