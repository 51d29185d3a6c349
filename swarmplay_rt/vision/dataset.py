"""Seeded synthetic board images with ground truth, from clean to hard.

Levels:
- clean: camera straight down, cards nearly square in their cells, even light, little noise;
- moderate: camera tilted up to ~7 degrees and turned, cards rotated and off centre, a light
  gradient, a soft shadow, sensor noise, slight blur;
- hard: tilted up to ~14 degrees, lens barrel/pincushion distortion, strong gradient and shadows,
  heavy noise, motion blur, JPEG artefacts, cards up to 15 degrees and 2 cm off, and a hand or an
  arm over the board in a third of the images.
Ground truth: cells, board corners (cells 1, 3, 9, 7), the camera, the hand's cell and the cells
it covers. `tools/make_vision_dataset.py` writes them out; the benchmark and tests use them directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmplay_rt.vision.calibration import CameraCalibration, calibration_to_toml
from swarmplay_rt.vision.camera_model import overhead_camera
from swarmplay_rt.vision.render import BoardRenderer, BoardScene, difficulty_named

LEVELS = ("clean", "moderate", "hard")
WORDS = {0: "empty", 1: "drone", -1: "human"}

_CAMERA = {  # max tilt (rad), max yaw (rad), lens k1 range
    "clean": (0.0, 0.02, (0.0, 0.0)),
    "moderate": (0.12, 0.15, (0.0, 0.0)),
    "hard": (0.24, 0.3, (-0.18, 0.06)),
}
_CARDS = {"clean": (0.005, 0.05), "moderate": (0.015, 0.18), "hard": (0.02, 0.26)}  # max offset m, angle rad
HAND_SHARE = {"clean": 0.0, "moderate": 0.0, "hard": 0.33}


@dataclass(frozen=True)
class Sample:
    image: np.ndarray
    scene: BoardScene
    camera: CameraCalibration
    difficulty: str
    occluded_cells: tuple[int, ...]

    def truth(self) -> dict[str, object]:
        """JSON-serialisable ground truth."""
        return {
            "difficulty": self.difficulty,
            "cells": [WORDS[v] for v in self.scene.cells],
            "values": list(self.scene.cells),
            "corners_px": [[round(x, 3), round(y, 3)] for x, y in self.camera.corners_px],
            "image_size": list(self.camera.image_size),
            "hand_cell": self.scene.hand_cell,
            "occluded_cells": list(self.occluded_cells),
            "camera_toml": calibration_to_toml(self.camera),
        }


def random_camera(rng: np.random.Generator, difficulty: str, size: tuple[int, int]) -> CameraCalibration:
    difficulty_named(difficulty)
    tilt, yaw, (k_lo, k_hi) = _CAMERA[difficulty]
    k1 = float(rng.uniform(k_lo, k_hi)) if k_hi > k_lo else 0.0
    return overhead_camera(
        size,
        tilt_x_rad=float(rng.uniform(-tilt, tilt)) * 0.7,
        tilt_y_rad=float(rng.uniform(-tilt, tilt)) * 0.7,
        yaw_rad=float(rng.uniform(-yaw, yaw)),
        dist=(k1, 0.0, 0.0, 0.0, 0.0),
        fill=float(rng.uniform(0.8, 0.92)),
    )


def random_cells(rng: np.random.Generator, max_pieces: int = 9) -> tuple[int, ...]:
    """A position a game could reach: drones and O cards differ in number by at most one."""
    pieces = int(rng.integers(0, max_pieces + 1))
    order = rng.permutation(9)
    first = 1 if rng.random() < 0.5 else -1
    cells = [0] * 9
    for k in range(pieces):
        cells[int(order[k])] = first if k % 2 == 0 else -first
    return tuple(cells)


def random_scene(
    rng: np.random.Generator,
    difficulty: str,
    cells: tuple[int, ...] | None = None,
    hand_cell: int | None = -1,
) -> BoardScene:
    """A scene with placements for the level; hand_cell=-1 draws one as the level says, None: none."""
    offset, angle = _CARDS[difficulty]
    cells = random_cells(rng) if cells is None else cells
    offsets = tuple(
        (
            float(rng.uniform(-offset, offset)),
            float(rng.uniform(-offset, offset)),
            float(rng.uniform(-angle, angle)),
        )
        for _ in range(9)
    )
    rings = tuple(bool(v) for v in rng.integers(0, 2, 9))
    if hand_cell == -1:
        hand_cell = int(rng.integers(1, 10)) if rng.random() < HAND_SHARE[difficulty] else None
    return BoardScene(cells, hand_cell=hand_cell, card_offsets=offsets, card_rings=rings)


def make_sample(
    rng: np.random.Generator,
    difficulty: str,
    size: tuple[int, int] = (640, 480),
    camera: CameraCalibration | None = None,
    scene: BoardScene | None = None,
) -> Sample:
    camera = camera if camera is not None else random_camera(rng, difficulty, size)
    scene = scene if scene is not None else random_scene(rng, difficulty)
    image, info = BoardRenderer(camera, size).render(scene, rng, difficulty, with_info=True)
    return Sample(
        image=image, scene=scene, camera=camera, difficulty=difficulty, occluded_cells=info.occluded_cells
    )


@dataclass(frozen=True)
class TurnSequence:
    """Frames of one human turn: the hand comes in (with a card or not), leaves, the board rests.

    move_cell: the cell the card lands on, or None when the hand leaves without placing one.
    """

    frames: tuple[tuple[int, np.ndarray], ...]  # (t_ns, image)
    believed: tuple[int, ...]
    move_cell: int | None
    camera: CameraCalibration


def make_turn(
    rng: np.random.Generator,
    difficulty: str,
    size: tuple[int, int] = (640, 480),
    *,
    place: bool = True,
    frame_ns: int = 33_333_333,
    hand_frames: int = 12,
    rest_frames: int = 20,
) -> TurnSequence:
    """A turn at 30 FPS: `hand_frames` with the card in the hand, as many with it put down and the
    hand still there (or the hand leaving empty when `place` is False), then `rest_frames` still."""
    camera = random_camera(rng, difficulty, size)
    renderer = BoardRenderer(camera, size)
    while True:
        believed = random_cells(rng, max_pieces=7)
        empty = [i + 1 for i, v in enumerate(believed) if v == 0]
        if empty:
            break
    cell = int(rng.choice(empty))
    after = list(believed)
    if place:
        after[cell - 1] = -1
    base = random_scene(rng, difficulty, believed, hand_cell=None)
    final = BoardScene(tuple(after), None, base.card_offsets, base.card_rings)
    scenes = [BoardScene(believed, cell, base.card_offsets, base.card_rings)] * hand_frames
    scenes += [BoardScene(tuple(after), cell, base.card_offsets, base.card_rings)] * hand_frames
    scenes += [final] * rest_frames
    frames = []
    for k, scene in enumerate(scenes):
        image = renderer.render(scene, rng, difficulty)
        assert isinstance(image, np.ndarray)
        frames.append((k * frame_ns, image))
    return TurnSequence(tuple(frames), believed, cell if place else None, camera)
