"""`read-board` and `calibrate-camera` as contracted: JSON cells, exit 2 with a reason on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmplay_rt.cli import main
from swarmplay_rt.vision.calibration import load_calibration
from swarmplay_rt.vision.camera_model import default_sim_calibration, overhead_camera
from swarmplay_rt.vision.render import BoardScene, render_board

CELLS = (1, -1, 0, 0, 1, -1, -1, 0, 1)
WORDS = {0: "empty", 1: "drone", -1: "human"}


@pytest.fixture(scope="module")
def photos(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("vision_cli")
    cam = overhead_camera((800, 600), tilt_x_rad=0.15, yaw_rad=0.1)
    rng = np.random.default_rng(4)
    out = {"game": folder / "game.png", "empty": folder / "empty.jpg", "sim": folder / "sim.png"}
    cv2.imwrite(str(out["game"]), render_board(BoardScene(CELLS), cam, rng, "moderate"))
    cv2.imwrite(str(out["empty"]), render_board(BoardScene((0,) * 9), cam, rng, "clean"))
    cv2.imwrite(str(out["sim"]), render_board(BoardScene(CELLS), default_sim_calibration(), rng, "moderate"))
    out["corners"] = ",".join(f"{v:.2f}" for xy in cam.corners_px for v in xy)  # type: ignore[assignment]
    return out


def run_json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_read_board_with_corners(photos, capsys) -> None:
    out = run_json(capsys, ["read-board", str(photos["game"]), "--json", "--corners", str(photos["corners"])])
    assert out["cells"] == [WORDS[v] for v in CELLS]
    assert out["hand_over_board"] is False


def test_calibrate_then_read_with_the_file(photos, capsys, tmp_path: Path) -> None:
    target = tmp_path / "camera.toml"
    assert main(["calibrate-camera", str(photos["empty"]), "--out", str(target)]) == 0
    capsys.readouterr()
    assert load_calibration(target).image_size == (800, 600)
    out = run_json(capsys, ["read-board", str(photos["game"]), "--json", "--calib", str(target)])
    assert out["cells"] == [WORDS[v] for v in CELLS]


def test_default_calibration_and_baseline_read_the_simulated_camera(photos, capsys, monkeypatch) -> None:
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    out = run_json(capsys, ["read-board", str(photos["sim"]), "--json", "--calib", "calib/camera.toml"])
    assert out["cells"] == [WORDS[v] for v in CELLS]
    base = run_json(
        capsys, ["read-board", str(photos["sim"]), "--json", "--calib", "calib/camera.toml", "--baseline"]
    )
    assert len(base["cells"]) == 9 and base["reader"] == "baseline"


def test_without_calibration_the_grid_is_found_in_the_image(photos, capsys) -> None:
    out = run_json(capsys, ["read-board", str(photos["game"]), "--json"])
    assert out["cells"] == [WORDS[v] for v in CELLS]


@pytest.mark.parametrize(
    ("argv_tail", "words"),
    [
        (["{missing}"], "not found"),
        (["{text}"], "not an image"),
        (["{game}", "--corners", "1,2,3"], "eight"),
        (["{game}", "--calib", "{text}"], "TOML"),
    ],
)
def test_bad_input_exits_2_with_one_line(photos, capsys, tmp_path: Path, argv_tail, words: str) -> None:
    text = tmp_path / "notes.txt"
    text.write_text("this is not an image = [")
    names = {"missing": str(tmp_path / "absent.png"), "text": str(text), "game": str(photos["game"])}
    argv = ["read-board", *[a.format(**names) for a in argv_tail], "--json"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1


def test_calibrate_camera_without_a_grid_exits_2(capsys, tmp_path: Path) -> None:
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((240, 320, 3), 128, np.uint8))
    assert main(["calibrate-camera", str(blank), "--out", str(tmp_path / "c.toml")]) == 2
    assert "no 3 x 3 grid" in capsys.readouterr().err
    assert not (tmp_path / "c.toml").exists()


def test_calibrate_camera_with_manual_corners(capsys, tmp_path: Path) -> None:
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((240, 320, 3), 128, np.uint8))
    target = tmp_path / "c.toml"
    assert (
        main(
            ["calibrate-camera", str(blank), "--out", str(target), "--corners", "10,10,300,12,298,230,12,228"]
        )
        == 0
    )
    assert load_calibration(target).corners_px[2] == (298.0, 230.0)
