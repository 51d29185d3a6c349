"""Fault injection for the simulated rig: a catalogue of named faults, a seeded schedule, and the
injector that fires them inside the loop and judges whether each was survived.

    from swarmplay_rt.faults import parse_fault_names, FAULTS
    names = parse_fault_names("mocap_dropout_one,radio_link_lost")   # or "all"

Only the simulation is touched: the injector acts on the simulated world (mocap bodies, radio
links, batteries, motors, the physical board, the camera, the records adapter), never on the core.
"""

from swarmplay_rt.faults.catalogue import FAULTS, FaultSpec, parse_fault_names

__all__ = ["FAULTS", "FaultSpec", "parse_fault_names"]
