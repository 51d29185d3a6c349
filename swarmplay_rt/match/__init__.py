"""The session layer: one game's state machine, game after game, cues, records, the simulated human.

Modules:
- match: the state machine of one game, stepped once per tick (`Match.tick`).
- session: game after game (first-mover and strategy schedules, records, shutdown).
- human_sim: a seeded simulated person who places O cards on the physical board.
- cues: cue sinks (log, terminal, Crazyflie LED ring and buzzer parameters).
- records: the JSONL game records and their deterministic formatting.
- report: the paper's Table II from game records.
- telemetry: a preallocated per-tick ring.
- wiring: builds the simulated world, ports and loop for `demo` and `kiosk --sim`.
"""
