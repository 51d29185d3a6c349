"""The application layer: the one place that assembles a rig from the calib files and options.

Modules:
- options: SimOptions, what a session is built from.
- rig: the Rig (loop, flight, session, ports) and `assemble`, the wiring both rigs share.
- sim_rig: `build_sim_world`, the simulated rig (`demo`, `kiosk --sim`, soak, tests).
- hardware_rig: `build_hardware_rig`, the real rig (`kiosk`).

Nothing below this layer (game, strategy, vision, flight, rt, match) imports it.
"""

from swarmplay_rt.app.hardware_rig import build_hardware_rig
from swarmplay_rt.app.options import SimOptions
from swarmplay_rt.app.rig import LoopContext, Rig
from swarmplay_rt.app.sim_rig import build_sim_world, sim_clock

__all__ = ["LoopContext", "Rig", "SimOptions", "build_hardware_rig", "build_sim_world", "sim_clock"]
