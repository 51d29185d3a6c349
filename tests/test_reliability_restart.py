"""Restart recovery: a simulated kiosk killed with SIGKILL while a drone flies restarts with the
world where it was, finds the drones by mocap, brings them home, and plays a fresh game; the
records stay readable. And a kiosk started with drones on cells and cards on the board recovers."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from swarmplay_rt.match.records import read_records

pytestmark = pytest.mark.slow

WAIT_S = 120.0  # a liveness bound on a shared machine, never a timing claim


def _kiosk(*extra: str) -> list[str]:
    return [sys.executable, "-u", "-m", "swarmplay_rt", "kiosk", "--sim", "--fast", "--think", "0.5", *extra]


def _airborne(state_path: Path) -> list[int]:
    try:
        state = json.loads(state_path.read_text())
    except (OSError, json.JSONDecodeError):
        return []
    return [d["drone"] for d in state["drones"] if d["airborne"]]


def test_sigkill_in_flight_then_restart_recovers_and_plays(tmp_path):
    records = tmp_path / "games.jsonl"
    state = tmp_path / "world.json"
    argv = _kiosk("--seed", "4", "--records", str(records), "--sim-state", str(state), "--mistakes", "0")
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    seen: list[str] = []
    try:
        deadline = time.monotonic() + WAIT_S
        assert proc.stdout is not None
        # The second drone of the game is on its way (the status line says so) ...
        coming = 0
        for line in proc.stdout:
            seen.append(line)
            if "drone_coming" in line:
                coming += 1
                if coming == 2:
                    break
            assert time.monotonic() < deadline, "".join(seen[-20:])
        # ... and the world file shows it in the air: kill the kiosk right there.
        while not _airborne(state):
            assert time.monotonic() < deadline and proc.poll() is None, "".join(seen[-20:])
            time.sleep(0.001)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    before = json.loads(state.read_text())
    assert any(d["airborne"] for d in before["drones"])
    off_pad = [d["drone"] for d in before["drones"] if d["phase"] != "on_pad"]
    assert off_pad  # a drone on a cell or in the air when the power went

    # Restart on the same world and records: recover, then one fresh game to the end.
    restart = subprocess.run(
        [*argv, "--max-games", "1"],
        capture_output=True,
        text=True,
        timeout=WAIT_S * 3,
        cwd=tmp_path,
        check=False,
    )
    out = restart.stdout
    assert restart.returncode == 0, out[-3000:] + restart.stderr[-2000:]
    assert "resumed from" in out and "was in the air, now down" in out
    assert "found" in out and "bringing it home" in out
    assert "recovery done: drones home, board clear" in out
    assert "game over" in out
    after = json.loads(state.read_text())
    assert all(d["phase"] == "on_pad" and not d["airborne"] for d in after["drones"])
    read = read_records(records)
    # The game the kill cut off is recorded from its journal, then the fresh game.
    assert [r["outcome"] for r in read.records][:1] == ["interrupted"]
    assert any(f["kind"] == "restart" for f in read.records[0]["faults"])
    assert read.records[0]["moves"], "the moves made before the kill are kept"
    assert "cut off by a crash" in out
    assert len(read.records) == 2 and read.records[-1]["outcome"] in ("drones", "human", "draw")
    assert not (tmp_path / "games.jsonl.game").exists()
    # Nothing in the new game collided with the drones found on the board: the flight home was clean.
    assert "out_of_service" not in out


def test_start_up_with_drones_on_cells_and_cards_on_the_board_recovers():
    """In process: drones resting on cells and off their pads, cards left on the board."""
    from swarmplay_rt.app import SimOptions, build_sim_world
    from swarmplay_rt.match.recovery import OperatorLog, StartupRecovery
    from swarmplay_rt.sim.human import HumanConfig

    operator = OperatorLog()
    rig = build_sim_world(SimOptions(seed=2, games=1, n_drones=6, human=HumanConfig(think_s=(0.3, 0.6))))
    recovery = StartupRecovery(rig.flight, rig.session, rig.cues, operator)
    rig.add_stage("recovery", recovery.stage)
    arena = rig.arena
    rig.sim.place_drone(0, arena.cells_m[4, :2])  # on cell 5
    rig.sim.place_drone(1, arena.cells_m[0, :2] + 0.03)  # on cell 1, askew
    rig.sim.place_drone(2, np.array([0.0, -1.0]))  # on the floor beside the board
    rig.board.cards[9] = (0.0, 0.0, 0.1)
    rig.board.cards[3] = (0.01, 0.0, 0.0)
    rig.run(max_ticks=200_000)
    assert sorted(recovery.found) == [0, 1, 2]
    assert recovery.done and recovery.clear_cues >= 1
    assert rig.session.games_finished == 1 and not rig.session.out_of_service
    assert rig.sim.collisions == 0 and rig.sim.geofence_violations == 0
    texts = operator.texts()
    assert any("drone 1 was found on cell 5" in t for t in texts), texts
    assert rig.records.records[-1]["outcome"] in ("drones", "human", "draw")


def test_the_systemd_unit_restarts_the_kiosk():
    unit = (Path(__file__).resolve().parent.parent / "tools" / "swarmplay-kiosk.service").read_text()
    assert "Restart=always" in unit
    assert "swarmplay kiosk" in unit
    assert "KillSignal=SIGTERM" in unit  # the orderly stop: drones land, records flushed


def test_sigterm_in_flight_lands_everything_and_records_the_game(tmp_path):
    """The real signal to the real process, while a drone flies (seen in the world file)."""
    records = tmp_path / "games.jsonl"
    state = tmp_path / "world.json"
    argv = _kiosk("--seed", "5", "--records", str(records), "--sim-state", str(state))
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        deadline = time.monotonic() + WAIT_S
        assert proc.stdout is not None
        for line in proc.stdout:
            if "drone_coming" in line:
                break
            assert time.monotonic() < deadline
        while not _airborne(state):
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.001)
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=WAIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, out[-2000:]
    assert "kiosk stopped after 1 game(s)" in out
    read = read_records(records)
    assert [r["outcome"] for r in read.records] == ["interrupted"]
    final = json.loads(state.read_text())
    assert not any(d["airborne"] for d in final["drones"])
