"""The simulated world's truth on disk, so a simulated kiosk killed mid-game restarts where it was.

`swarmplay kiosk --sim --sim-state FILE` writes the drones' true positions and phases and the O cards
on the board to FILE (JSON, replaced atomically) at turn boundaries and every half second, from a
writer thread (the tick only hands over a small snapshot). At start-up an existing FILE puts the
simulated drones and cards back where they were; a drone that was in the air is put down on the
surface below it, which is what the firmware's 2 s setpoint watchdog and a fall do to it while the
kiosk restarts. The start-up recovery then finds the drones by (simulated) mocap and brings them home.

On the real rig nothing of this is needed or used: the motion capture is the truth of where the
drones are, and the camera the truth of the board.
"""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path
from typing import Any

from swarmplay_rt.errors import InputError
from swarmplay_rt.units import NS_PER_S

FORMAT_VERSION = 1


def snapshot(rig: Any) -> dict[str, Any]:
    """The world's truth now: small, plain values only."""
    sim = rig.sim
    pos = sim.positions_m
    airborne = sim.airborne
    drones = [
        {
            "drone": d + 1,
            "xyz_m": [round(float(v), 4) for v in pos[d]],
            "airborne": bool(airborne[d]),
            "phase": str(rig.flight.phase(d).value),
        }
        for d in range(pos.shape[0])
    ]
    cards = {str(c): [round(float(v), 4) for v in pose] for c, pose in sorted(rig.board.cards.items())}
    return {
        "format_version": FORMAT_VERSION,
        "t_s": round(rig.clock.now_ns() / NS_PER_S, 3),
        "games_finished": int(rig.session.games_finished),
        "drones": drones,
        "cards": cards,
    }


def load_sim_state(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check a state file (InputError naming what is wrong)."""
    source = str(path)
    try:
        state = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read the simulation state ({exc.strerror})", source=source) from exc
    except json.JSONDecodeError as exc:
        raise InputError(f"the simulation state is not JSON ({exc.msg})", source=source) from exc
    if not isinstance(state, dict) or state.get("format_version") != FORMAT_VERSION:
        raise InputError(f"not a simulation state file of format {FORMAT_VERSION}", source=source)
    drones = state.get("drones")
    if not isinstance(drones, list) or not all(
        isinstance(d, dict) and isinstance(d.get("xyz_m"), list) and len(d["xyz_m"]) == 3 for d in drones
    ):
        raise InputError("'drones' must list each drone's xyz_m", source=source)
    if not isinstance(state.get("cards", {}), dict):
        raise InputError("'cards' must map cells to card poses", source=source)
    return state


def restore_sim_state(rig: Any, state: dict[str, Any]) -> list[str]:
    """Put the simulated drones and cards where the state says. Returns what was done, in words."""
    import numpy as np

    sim = rig.sim
    told: list[str] = []
    for entry in state["drones"][: sim.n]:
        d = int(entry["drone"]) - 1
        if not 0 <= d < sim.n:
            continue
        x, y, _ = (float(v) for v in entry["xyz_m"])
        pad = rig.arena.pads_m[d]
        if float(np.hypot(x - pad[0], y - pad[1])) < 0.01 and not entry.get("airborne"):
            continue
        sim.place_drone(d, np.array([x, y]))
        how = "was in the air, now down" if entry.get("airborne") else "rests"
        told.append(f"drone {d + 1} {how} at ({x:.2f}, {y:.2f})")
    board = rig.board
    board.cards.clear()
    for cell, pose in state.get("cards", {}).items():
        c = int(cell)
        if 1 <= c <= 9 and isinstance(pose, list) and len(pose) == 3:
            board.cards[c] = (float(pose[0]), float(pose[1]), float(pose[2]))
    if board.cards:
        told.append(f"O cards on cells {', '.join(str(c) for c in sorted(board.cards))}")
    return told


class SimStateWriter:
    """A loop stage that snapshots the world every `period_ns` and at turn boundaries (`on_event`),
    and a writer thread that replaces the file with the newest snapshot (latest value wins)."""

    def __init__(self, path: str | os.PathLike[str], rig: Any, *, period_ns: int = NS_PER_S // 2) -> None:
        self.path = Path(path)
        self.rig = rig
        self.period_ns = int(period_ns)
        self.writes = 0
        self.errors = 0
        self._next_ns = 0
        self._latest: dict[str, Any] | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="sim-state", daemon=True)
        self._thread.start()

    def stage(self, tick: Any) -> None:
        if tick.start_ns >= self._next_ns:
            self._next_ns = tick.start_ns + self.period_ns
            self._hand_over()

    def on_event(self, name: str, session: Any, match: Any) -> None:
        if name in ("human_move", "drone_move", "game_recorded", "returning", "clearing"):
            self._hand_over()

    def _hand_over(self) -> None:
        state = snapshot(self.rig)
        with self._lock:
            self._latest = state
        self._wake.set()

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            # Read the stop flag with the snapshot, under one lock: `close` hands over its final
            # snapshot before it sets the flag, so a thread that sees the flag also holds that
            # snapshot, and a write still in progress when `close` is called is never the last.
            with self._lock:
                state, self._latest = self._latest, None
                stopping = self._stop
            if state is not None:
                self._write(state)
            if stopping:
                return

    def _write(self, state: dict[str, Any]) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            tmp.write_text(json.dumps(state, sort_keys=True), encoding="utf-8")
            os.replace(tmp, self.path)
            self.writes += 1
        except OSError:
            self.errors += 1

    def close(self) -> None:
        """Write the final state and stop the thread."""
        self._hand_over()
        with self._lock:
            self._stop = True
        self._wake.set()
        self._thread.join(timeout=5.0)
