"""The session layer: one game's state machine, game after game, cues, records.

Modules:
- match: the state machine of one game, stepped once per tick (`Match.tick`).
- config: a game's phases, timing (MatchConfig), moves, faults and counters.
- game_record: one game as its record.
- flight_port: FlightPort, what the match layer asks of the flight stack.
- schedule: who moves first and which strategy plays, game after game.
- session: game after game (first-mover and strategy schedules, records, shutdown).
- cues: cue sinks (log, terminal, Crazyflie LED ring and buzzer parameters).
- records: the JSONL game records and their deterministic formatting.
- report: the paper's Table II from game records.
- telemetry: a preallocated per-tick ring.
- recovery: the kiosk's safe behaviours beside the match (operator log, resilient records, watchdogs).

The rigs (simulated and real) are assembled in swarmplay_rt.app; the simulated person is sim.human.
"""
