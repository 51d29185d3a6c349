"""The rig's own frames as a regression set: record-camera through the real cv2.VideoCapture (an
image sequence stands in for the webcam), label at a prompt, bench --images scores the reader;
and the independent board model's borderless grids are found by calibrate-camera."""

from __future__ import annotations

import io
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmplay_rt.cli import main
from swarmplay_rt.vision.calibration import save_calibration
from swarmplay_rt.vision.find_board import find_board
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.recording import load_labels, parse_cells
from swarmplay_rt.vision.world import empty_twin, random_world, render_world

WORDS = {0: "empty", 1: "drone", -1: "human"}


@pytest.fixture(scope="module")
def board(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("rig")
    rng = np.random.default_rng([3, 1])
    world = random_world(rng, "clean", (640, 480), cells=(1, -1, 0, 0, 1, -1, -1, 0, 0))
    for k in range(3):
        image, _ = render_world(world, rng)
        cv2.imwrite(str(folder / f"cam_{k:03d}.png"), image)
    return folder, world


def test_record_label_bench_on_the_rigs_own_frames(board, tmp_path: Path, capsys, monkeypatch) -> None:
    source, world = board
    out = tmp_path / "recording"
    argv = ["record-camera", "--out", str(out), "--source", str(source / "cam_%03d.png")]
    assert main([*argv, "--every-s", "0.01", "--frames", "3", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["frames"] >= 1
    frames = sorted(out.glob("frame_*.png"))
    assert len(frames) == summary["frames"]
    index = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    assert [i["file"] for i in index] == [f.name for f in frames]
    assert all(isinstance(i["t_ns"], int) for i in index)

    truth = "".join({0: "e", 1: "x", -1: "o"}[v] for v in world.cells)
    monkeypatch.setattr("sys.stdin", io.StringIO(f"{truth}\nnonsense\n{truth} h\n\n"))
    assert main(["label", str(out), "--count", "3"]) == 0
    labels = load_labels(out)
    assert labels[frames[0].name] == {"cells": [WORDS[v] for v in world.cells], "hand": False}
    if len(frames) > 1:
        assert labels[frames[1].name]["hand"] is True  # the bad line was asked again, not stored

    save_calibration(world.camera, out / "camera.toml")
    assert main(["bench", "--only", "vision", "--images", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["vision"]["recorded"]
    assert result["frames"] == len(labels)
    assert result["wrong"] == 0
    assert result["right"] >= 9 * len(labels) - 2


def test_label_and_bench_refuse_what_is_not_a_recording(tmp_path: Path, capsys) -> None:
    assert main(["label", str(tmp_path / "none")]) == 2
    assert "not found" in capsys.readouterr().err
    (tmp_path / "labels.jsonl").write_text('{"file": "a.png", "cells": [1]}\n')
    assert main(["bench", "--only", "vision", "--images", str(tmp_path)]) == 2
    assert "line 1" in capsys.readouterr().err


def test_nine_letters_make_a_label() -> None:
    assert parse_cells("xoe eee eee") == ["drone", "human", "empty"] + ["empty"] * 6
    assert parse_cells("xoe") is None
    assert parse_cells("xozeeeeee") is None


@pytest.mark.parametrize("seed", range(4))
def test_calibration_then_reading_on_an_empty_and_played_board(seed: int) -> None:
    """Any grid of the independent model, bordered or borderless: found on the empty board, then
    the played board read through that calibration with the empty board as confirmed."""
    rng = np.random.default_rng([seed, 11])
    world = random_world(rng, "moderate", (1280, 720))
    empty, _ = render_world(empty_twin(world), rng)
    played, _ = render_world(world, rng)
    found = find_board(empty, grid_size_m=world.camera.grid_size_m)
    error = np.abs(np.array(found.calibration.corners_px) - np.array(world.camera.corners_px)).max()
    assert error < 4.0, (world.factors["grid"], error)
    reader = BoardReader(found.calibration)
    reader.confirm(empty)
    reading = reader.read(played)
    for state, v in zip(reading.cells, world.cells, strict=True):
        assert state.value in (WORDS[v], "unknown")
    assert sum(s.value == WORDS[v] for s, v in zip(reading.cells, world.cells, strict=True)) >= 8


def test_the_board_model_is_seeded() -> None:
    a = random_world(np.random.default_rng(5), "hard", (640, 480), hand=True)
    b = random_world(np.random.default_rng(5), "hard", (640, 480), hand=True)
    assert a == b
    ia, _ = render_world(a, np.random.default_rng(1))
    ib, _ = render_world(b, np.random.default_rng(1))
    assert ia.tobytes() == ib.tobytes()


def test_calibrate_camera_keeps_the_empty_board_and_read_board_starts_from_it(tmp_path: Path, capsys) -> None:
    rng = np.random.default_rng([2, 12])
    world = random_world(rng, "clean", (1280, 720), cells=(1, -1, 0, 0, 1, -1, -1, 0, 0))
    empty, _ = render_world(empty_twin(world), rng)
    played, _ = render_world(world, rng)
    cv2.imwrite(str(tmp_path / "empty.png"), empty)
    cv2.imwrite(str(tmp_path / "played.png"), played)
    size = ",".join(str(v) for v in world.camera.grid_size_m)
    camera = tmp_path / "camera.toml"
    assert (
        main(["calibrate-camera", str(tmp_path / "empty.png"), "--out", str(camera), "--grid-size-m", size])
        == 0
    )
    capsys.readouterr()
    assert (tmp_path / "camera.empty.png").is_file()
    assert main(["read-board", str(tmp_path / "played.png"), "--json", "--calib", str(camera)]) == 0
    cells = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["cells"]
    assert all(c in (WORDS[v], "unknown") for c, v in zip(cells, world.cells, strict=True))
    assert sum(c == WORDS[v] for c, v in zip(cells, world.cells, strict=True)) >= 8
    assert (
        main(["read-board", str(tmp_path / "played.png"), "--reference", str(tmp_path / "nothing.png")]) == 2
    )
