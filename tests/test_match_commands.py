"""The demo, kiosk and report commands end to end on the simulation."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from swarmplay_rt.app import SimOptions, build_sim_world
from swarmplay_rt.cli import main
from swarmplay_rt.display.feed import DisplayFeed
from swarmplay_rt.sim.human import HumanConfig

CONTRACT_KEYS = {
    "games",
    "outcomes",
    "collisions",
    "min_separation_m",
    "max_landing_error_m",
    "geofence_violations",
    "deadline_misses",
    "p99_tick_compute_ms",
    "max_tick_compute_ms",
    "sim_time_s",
    "wall_time_s",
}


def test_demo_json_contract_records_and_report(tmp_path, capsys):
    records = tmp_path / "games.jsonl"
    argv = ["demo", "--games", "1", "--seed", "3", "--json", "--records", str(records), "--think", "0.4"]
    assert main(argv) == 0
    out = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(out[-1])
    assert set(summary) >= CONTRACT_KEYS
    assert summary["games"] == 1 and sum(summary["outcomes"].values()) == 1
    assert set(summary["outcomes"]) == {"drones", "human", "draw"}
    assert summary["collisions"] == 0 and summary["geofence_violations"] == 0
    assert summary["sim_time_s"] > 10
    lines = records.read_text().splitlines()
    assert len(lines) == 1 and json.loads(lines[0])["outcome"] in ("drones", "human", "draw")
    assert "wall" not in lines[0]  # no wall-clock figure in a simulated record

    assert main(["report", str(records)]) == 0
    table = capsys.readouterr().out
    assert "Drones first" in table and "SwarmPlay won" in table and "1 finished games" in table
    assert main(["report", str(records), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["games"] == 1


def test_demo_human_summary(capsys):
    assert main(["demo", "--games", "1", "--seed", "1", "--first-mover", "human", "--think", "0.3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Played 1 game(s)") and "Collisions 0" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["demo", "--games", "0"],
        ["demo", "--strategy", "greedy"],
        ["demo", "--first-mover", "robot"],
        ["demo", "--drones", "3"],
        ["demo", "--faults", "gremlins"],
        ["kiosk", "--sim", "--schedule", "sometimes"],
        ["report", "/nonexistent/records.jsonl"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1


class FakeServer:
    def __init__(self):
        self.snapshots = []

    def publish(self, snapshot):
        self.snapshots.append(snapshot)


def test_display_feed_publishes_at_turn_boundaries_and_at_2_hz():
    server = FakeServer()
    feed = DisplayFeed(server, None)
    rig = build_sim_world(
        SimOptions(
            seed=2, games=1, first_mover="human", strategy="ib", human=HumanConfig(think_s=(0.2, 0.4))
        ),
        extra_cues=[feed],
        on_event=feed.on_event,
        extra_stages=[("display", feed.stage)],
    )
    feed.attach(rig)
    rig.run()
    snaps = server.snapshots
    assert len(snaps) >= rig.clock.now_ns() / 500_000_000  # at least 2 Hz
    assert [s.seq for s in snaps] == sorted(s.seq for s in snaps)
    assert any(s.heading_cell is not None for s in snaps)
    assert any(s.cue_kind == "drone_coming" for s in snaps)
    assert snaps[-1].tally["games"] == 1
    json.dumps(snaps[-1].to_json_dict())


def test_kiosk_sigint_lands_the_drones_flushes_records_and_exits_0(tmp_path):
    records = tmp_path / "kiosk.jsonl"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "swarmplay_rt",
            "kiosk",
            "--sim",
            "--first-mover",
            "drones",
            "--records",
            str(records),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        seen = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            seen.append(line)
            if "drone_coming" in line:
                break
        assert any("drone_coming" in s for s in seen), "".join(seen)
        time.sleep(1.0)  # the drone is in the air (the kiosk simulation runs in real time)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "kiosk stopped" in out
    last = json.loads(records.read_text().splitlines()[-1])
    assert last["outcome"] == "interrupted"
    assert last["faults"][-1]["kind"] == "interrupted"


def test_demo_same_seed_same_record_and_telemetry_bytes(tmp_path, capsys):
    files = []
    for run in ("a", "b"):
        records, telemetry = tmp_path / f"{run}.jsonl", tmp_path / f"{run}.npz"
        argv = [
            "demo",
            "--games",
            "1",
            "--seed",
            "8",
            "--first-mover",
            "human",
            "--think",
            "0.3",
            "--records",
            str(records),
            "--telemetry",
            str(telemetry),
            "--json",
        ]
        assert main(argv) == 0
        files.append((records.read_bytes(), telemetry.read_bytes()))
    capsys.readouterr()
    assert files[0] == files[1]
    with np.load(tmp_path / "a.npz", allow_pickle=False) as npz:
        assert npz["t_ns"].size > 1000 and npz["mode"].shape[1] == 5


def test_the_real_rig_wiring_runs_on_the_wall_clock_with_stand_in_ports(monkeypatch):
    """build_hardware_rig with the adapters replaced by simulated ones: the same loop on WallClock."""
    from swarmplay_rt.adapters import hardware
    from swarmplay_rt.app import build_hardware_rig

    stand_in = build_sim_world(SimOptions(seed=1, games=1))
    closed = []

    class Ports:
        radio, mocap, camera, arena = stand_in.sim.radio, stand_in.sim.mocap, stand_in.camera, stand_in.arena
        n_drones = 5

        def close(self):
            closed.append(True)

    monkeypatch.setattr(
        hardware, "build_hardware_ports", lambda calib_dir, clock, camera_source=None: Ports()
    )
    rig = build_hardware_rig(SimOptions(games=1, strategy="ib"), "calib")
    rig.run(max_ticks=30)
    assert rig.loop.stats.ticks == 30 and rig.loop.stats.stage_faults == 0
    assert rig.session.match is not None and rig.session.games_started == 1
    assert rig.summary()["collisions"] is None  # no simulation truth on the real rig
    rig.hardware.close()
    assert closed == [True]
