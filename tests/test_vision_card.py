"""`calibrate-camera --card PHOTO`: the board's O card learned from a photo with one card on the
empty board (vision/world.py boards, tuning seeds), kept in camera.toml, used by the reader;
bad input is one line and exit 2."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmplay_rt.cli import main
from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.calibration import (
    CardMark,
    calibration_to_toml,
    load_calibration,
    save_calibration,
)
from swarmplay_rt.vision.camera_model import default_sim_calibration
from swarmplay_rt.vision.card import learn_card
from swarmplay_rt.vision.find_board import find_board
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.world import LEVELS, empty_twin, random_world, render_world


def _one_card_board(seed: int, level: str, cell: int = 5):
    rng = np.random.default_rng([seed, 3])
    cells = tuple(-1 if i + 1 == cell else 0 for i in range(9))
    world = random_world(rng, level, (1280, 720), cells=cells)
    empty, _ = render_world(empty_twin(world), rng)
    photo, _ = render_world(world, rng)
    return world, empty, photo, rng


@pytest.mark.parametrize("k", [0, 2, 3, 8, 10, 11])
def test_the_card_is_learned_as_it_was_made(k: int) -> None:
    world, empty, photo, _ = _one_card_board(6000 + k, LEVELS[k % 3], cell=1 + k % 9)
    card = learn_card(empty, photo, find_board(empty, grid_size_m=world.camera.grid_size_m).calibration)
    made = world.cards[0]
    assert card.mark_cell == pytest.approx(made.mark_m / world.cell_m, abs=0.03)
    if made.ring_m is None:
        assert card.ring == 0.0
    else:
        assert card.ring == pytest.approx(made.ring_m / made.mark_m, abs=0.05)
    assert 0.0 < card.ink < 0.5


def test_the_reader_reads_a_board_whose_cards_are_smaller_than_it_would_assume() -> None:
    rng = np.random.default_rng([8000, 3])
    world = random_world(rng, "moderate", (1280, 720), cells=(-1, 0, 0, 0, -1, 0, 0, 0, -1))
    small = tuple(  # rings 22% of the cell: below what the reader takes for an O unaided
        replace(c, mark_m=0.22 * world.cell_m, ring_m=0.05 * world.cell_m, card_m=0.3 * world.cell_m)
        for c in world.cards
    )
    world = replace(world, cards=small)
    one = replace(world, cells=(0, 0, 0, 0, -1, 0, 0, 0, 0), cards=(small[1],))
    empty, _ = render_world(empty_twin(world), rng)
    photo, _ = render_world(one, rng)
    played, _ = render_world(world, rng)
    cal = find_board(empty, grid_size_m=world.camera.grid_size_m).calibration
    unaided = [c.value for c in BoardReader(cal).read(played).cells]
    assert "human" not in unaided and "unknown" in unaided  # unsure, never wrong
    learned = replace(cal, card=learn_card(empty, photo, cal))
    cells = [c.value for c in BoardReader(learned).read(played).cells]
    assert cells == ["human", "empty", "empty", "empty", "human", "empty", "empty", "empty", "human"]


def test_a_card_of_another_size_is_not_this_boards_o() -> None:
    world, empty, photo, _ = _one_card_board(6003, "clean")
    cal = find_board(empty, grid_size_m=world.camera.grid_size_m).calibration
    made = learn_card(empty, photo, cal)
    other = replace(made, mark_cell=made.mark_cell * 1.6 if made.mark_cell < 0.6 else made.mark_cell / 1.6)
    assert BoardReader(cal).read(photo).cells[4].value == "human"
    assert BoardReader(replace(cal, card=made)).read(photo).cells[4].value == "human"
    assert BoardReader(replace(cal, card=other)).read(photo).cells[4].value == "unknown"


def test_the_card_is_kept_in_the_camera_file_and_old_files_still_load(tmp_path: Path) -> None:
    cal = replace(default_sim_calibration(), card=CardMark(mark_cell=0.82, ring=0.12, ink=0.2))
    path = tmp_path / "camera.toml"
    save_calibration(cal, path)
    assert tomllib.loads(path.read_text())["card"] == {"mark_cell": 0.82, "ring": 0.12, "ink": 0.2}
    assert load_calibration(path).card == cal.card
    old = tmp_path / "old.toml"
    old.write_text(calibration_to_toml(default_sim_calibration()))
    assert "[card]" not in old.read_text() and load_calibration(old).card is None
    old.write_text(calibration_to_toml(cal).replace("ring = 0.12", "ring = 0.9"))
    with pytest.raises(InputError, match=r"old.toml.*\[card\] ring"):
        load_calibration(old)


@pytest.fixture(scope="module")
def photos(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("card")
    world, empty, photo, rng = _one_card_board(6003, "clean")
    two = replace(
        world,
        cells=(0, 0, -1, 0, -1, 0, 0, 0, 0),
        cards=(world.cards[0], replace(world.cards[0], cell=3)),
    )
    both, _ = render_world(two, rng)
    files = {"empty": empty, "card": photo, "two": both, "small": cv2.resize(photo, (640, 360))}
    out = {name: folder / f"{name}.png" for name in files}
    for name, image in files.items():
        cv2.imwrite(str(out[name]), image)
    out["text"] = folder / "notes.png"
    out["text"].write_text("not a photo")
    out["grid"] = Path(",".join(str(v) for v in world.camera.grid_size_m))
    return out


def test_calibrate_camera_learns_the_card(photos, tmp_path: Path, capsys) -> None:
    out = tmp_path / "camera.toml"
    grid = str(photos["grid"])
    argv = ["calibrate-camera", str(photos["empty"]), "--out", str(out), "--grid-size-m", grid]
    assert main([*argv, "--card", str(photos["card"]), "--json"]) == 0
    card = load_calibration(out).card
    assert card is not None and 0.3 < card.mark_cell < 1.0
    assert '"card": {"mark_cell"' in capsys.readouterr().out


@pytest.mark.parametrize(
    ("photo", "words"),
    [
        ("empty", "no O card found"),
        ("two", "2 things found on the board (on cells 3, 5)"),
        ("text", "notes.png"),
        ("small", "the card photo is 640x360"),
    ],
)
def test_a_bad_card_photo_is_one_line_and_exit_2(
    photos, tmp_path: Path, capsys, photo: str, words: str
) -> None:
    out = tmp_path / "camera.toml"
    argv = ["calibrate-camera", str(photos["empty"]), "--out", str(out), "--grid-size-m", str(photos["grid"])]
    assert main([*argv, "--card", str(photos[photo])]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists()
