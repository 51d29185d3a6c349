"""SwarmPlay-RT: a swarm of Crazyflie nano-drones plays tic-tac-toe against a person.

One process runs one deterministic 100 Hz tick loop. The core (game rules, strategy, estimation,
planning, control, safety) is pure; clock, mocap, radio, camera, cues and records are ports with a
real adapter and a simulated one.
"""

__version__ = "0.1.0"
