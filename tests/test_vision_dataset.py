"""Synthetic data: seeded and byte-identical, ground truth that reads back, the generator CLI,
and on the hardest level no wrong cell and no wrong confirmed move in debounced turns."""

from __future__ import annotations

import importlib.util
import json
import tomllib
from pathlib import Path

import numpy as np

from swarmplay_rt.vision.baseline import BaselineReader
from swarmplay_rt.vision.calibration import calibration_from_dict
from swarmplay_rt.vision.dataset import WORDS, make_sample, make_turn
from swarmplay_rt.vision.debounce import Debouncer, Verdict
from swarmplay_rt.vision.reader import BoardReader

ROOT = Path(__file__).resolve().parents[1]


def test_same_seed_same_bytes_and_truth() -> None:
    a = make_sample(np.random.default_rng(9), "hard")
    b = make_sample(np.random.default_rng(9), "hard")
    assert a.image.tobytes() == b.image.tobytes()
    assert a.truth() == b.truth()
    c = make_sample(np.random.default_rng(10), "hard")
    assert c.image.tobytes() != a.image.tobytes()


def test_truth_holds_the_camera_that_reads_the_image() -> None:
    sample = make_sample(np.random.default_rng(2), "moderate")
    truth = json.loads(json.dumps(sample.truth()))
    camera = calibration_from_dict(tomllib.loads(truth["camera_toml"]))
    assert np.allclose(camera.corners_px, truth["corners_px"], atol=1e-3)
    reading = BoardReader(camera).read(sample.image)
    assert [c.value for c in reading.cells] == truth["cells"]


def test_hard_level_cells_are_right_or_unknown_never_wrong() -> None:
    rng = np.random.default_rng(31)
    unknown = 0
    for _ in range(12):
        sample = make_sample(rng, "hard")
        reading = BoardReader(sample.camera).read(sample.image)
        for cell, state in enumerate(reading.cells):
            assert state.value in (WORDS[sample.scene.cells[cell]], "unknown")
            unknown += state.value == "unknown"
    assert unknown < 12 * 9 // 3  # unknown is the exception, not the rule


def test_debounced_hard_turns_confirm_only_the_real_move() -> None:
    rng = np.random.default_rng(5)
    for place in (True, True, False):
        turn = make_turn(rng, "hard", place=place, hand_frames=6, rest_frames=18)
        reader = BoardReader(turn.camera)
        debouncer = Debouncer(min_frames=3, min_stable_ns=500_000_000)
        moves = []
        for t_ns, image in turn.frames:
            result = debouncer.update(t_ns, reader.read(image), turn.believed)
            assert result.verdict is not Verdict.ILLEGAL
            if result.is_move:
                moves.append(result.cell)
        assert set(moves) == ({turn.move_cell} if place else set())


def test_the_paper_pipeline_fails_where_ours_does_not() -> None:
    """On tilted (moderate) images the paper's axis-aligned crop misreads cells; ours reads them all."""
    rng = np.random.default_rng(8)
    ours = paper = 0
    for _ in range(6):
        sample = make_sample(rng, "moderate")
        truth = [WORDS[v] for v in sample.scene.cells]
        ours += sum(
            c.value == t
            for c, t in zip(BoardReader(sample.camera).read(sample.image).cells, truth, strict=True)
        )
        paper += sum(
            c.value == t
            for c, t in zip(BaselineReader(sample.camera).read(sample.image).cells, truth, strict=True)
        )
    assert ours == 54
    assert paper < ours


def test_generator_cli_writes_images_and_truth(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location(
        "make_vision_dataset", ROOT / "tools" / "make_vision_dataset.py"
    )
    tool = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(tool)
    assert (
        tool.main(["--out", str(tmp_path), "--count", "2", "--levels", "clean,hard", "--size", "320x240"])
        == 0
    )
    index = json.loads((tmp_path / "index.json").read_text())
    assert index["levels"]["hard"] == ["0000.png", "0001.png"]
    truth = json.loads((tmp_path / "hard" / "0001.json").read_text())
    assert len(truth["cells"]) == 9 and len(truth["corners_px"]) == 4
    assert (tmp_path / "clean" / "0000.png").stat().st_size > 1000
    assert tool.main(["--out", str(tmp_path), "--levels", "impossible"]) == 2
