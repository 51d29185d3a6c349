#!/usr/bin/env python3
"""A fixed set of board images and the reader's readings of them, to show that a change to the
reader's code leaves every reading as it was (or to see exactly which ones it changes).

    python tools/vision_readings.py make --out out/readings          # the images, once
    python tools/vision_readings.py read out/readings > after.jsonl  # one line per frame read
    python tools/vision_readings.py compare before.jsonl after.jsonl # exit 1 on any difference

`make` writes PNG frames and camera files (TOML) of every difficulty level of both renderers
(`vision.dataset`: the simulator's boards; `vision.world`: the independent model), with and
without hands, at 640x480, 1280x720 and 1920x1080, colour and grey, a learned O card, garbage
frames, and sequences read by one reader (a whole debounced turn, an arm held still long enough
to be dropped, boards confirmed empty then read again and again). `read` reads them group by
group, each group with a fresh `BoardReader`, and prints every field of every reading (cells,
confidences as exact floats, the hand flag, the problem). Read the same folder with two versions
of the code (e.g. the other version's tree first on PYTHONPATH, `python -S` so an installed copy
does not win) and compare.
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

import cv2
import numpy as np

from swarmplay_rt.vision.calibration import CardMark, calibration_from_dict, calibration_to_toml
from swarmplay_rt.vision.camera_model import overhead_camera
from swarmplay_rt.vision.dataset import make_sample, make_turn, random_scene
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.render import BoardRenderer
from swarmplay_rt.vision.world import LEVELS, empty_twin, random_world, render_world

SEED = 31337
SIZES = ((640, 480), (1280, 720), (1920, 1080))


class _Writer:
    """Frames and camera files into one folder, and the groups that read them."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.groups: list[dict] = []
        out.mkdir(parents=True, exist_ok=True)

    def image(self, name: str, image: np.ndarray) -> str:
        path = self.out / f"{name}.png"
        if not cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
            raise OSError(f"could not write {path}")
        return path.name

    def camera(self, name: str, cal) -> str:
        path = self.out / f"{name}.toml"
        path.write_text(calibration_to_toml(cal))
        return path.name

    def group(self, name: str, cal, frames: list[str], confirm: str | None = None, **extra) -> None:
        self.groups.append(
            {"name": name, "camera": self.camera(name, cal), "confirm": confirm, "frames": frames, **extra}
        )


def _grey(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def make(out: Path) -> int:
    w = _Writer(out)
    # the simulator's boards: every level, each size, hands drawn as the level says and forced
    for li, level in enumerate(LEVELS):
        rng = np.random.default_rng([SEED, 1, li])
        for k in range(15):
            size = SIZES[k % 3]
            scene = random_scene(rng, level, hand_cell=int(rng.integers(1, 10))) if k >= 10 else None
            sample = make_sample(rng, level, size, scene=scene)
            name = f"sim_{level}_{k:02d}"
            frame = _grey(sample.image) if k % 5 == 4 else sample.image
            w.group(name, sample.camera, [w.image(name, frame)])
    # the independent model: every level, with and without a hand; some confirmed empty first
    # and read four times (the confirmed looks, the streak towards confirming)
    for li, level in enumerate(LEVELS):
        for hand in (False, True):
            for k in range(10):
                rng = np.random.default_rng([SEED, 2, li, int(hand), k])
                size = SIZES[1 + k % 2]
                world = random_world(rng, level, size, hand=hand)
                image, _ = render_world(world, rng)
                name = f"world_{level}_{'hand' if hand else 'free'}_{k:02d}"
                frame = w.image(name, _grey(image) if k == 9 else image)
                if k % 3 == 0:
                    empty, _ = render_world(empty_twin(world), rng)
                    w.group(name, world.camera, [frame] * 4, confirm=w.image(f"{name}_empty", empty))
                else:
                    w.group(name, world.camera, [frame])
                if k in (1, 2) and world.cards:  # the same board through a learned O card
                    card = world.cards[0]
                    ring = 0.0 if card.ring_m is None else card.ring_m / card.mark_m
                    learned = CardMark(card.mark_m / world.cell_m, ring, 0.2)
                    w.group(f"{name}_card", _with_card(world.camera, learned), [frame])
    # sequences through one reader: debounced turns, an arm held still past STILL_FRAMES
    for k, (level, size, hand_frames) in enumerate(
        (("moderate", SIZES[0], 12), ("hard", SIZES[0], 12), ("hard", SIZES[0], 24), ("hard", SIZES[1], 8))
    ):
        rng = np.random.default_rng([SEED, 3, k])
        turn = make_turn(rng, level, size, place=k != 1, hand_frames=hand_frames, rest_frames=8)
        name = f"turn_{level}_{k}"
        frames = [w.image(f"{name}_{i:03d}", image) for i, (_, image) in enumerate(turn.frames)]
        w.group(name, turn.camera, frames)
    # the frames `swarmplay bench --only vision` times
    for size in SIZES[1:]:
        rng = np.random.default_rng([SEED, 4, size[0]])
        cam = overhead_camera(size, tilt_x_rad=0.08, yaw_rad=0.05, dist=(-0.08, 0.0, 0.0, 0.0, 0.0))
        renderer = BoardRenderer(cam)
        frames = [
            w.image(f"bench_{size[0]}_{i}", renderer.render(random_scene(rng, "hard"), rng, "hard"))
            for i in range(4)
        ]
        w.group(f"bench_{size[0]}", cam, frames)
    # garbage: too dark, noise, another size than the camera file's
    rng = np.random.default_rng([SEED, 5])
    cam = overhead_camera(SIZES[1])
    dark = np.full((720, 1280, 3), 12, np.uint8)
    noise = rng.integers(0, 256, (720, 1280, 3), dtype=np.uint8)
    other = make_sample(rng, "moderate", SIZES[2], camera=cam.scaled_to(SIZES[2])).image
    w.group("garbage", cam, [w.image("dark", dark), w.image("noise", noise), w.image("other_size", other)])
    (out / "groups.json").write_text(json.dumps(w.groups, indent=1) + "\n")
    print(f"{len(w.groups)} groups, {sum(len(g['frames']) for g in w.groups)} frames in {out}")
    return 0


def _with_card(cal, card: CardMark):
    data = tomllib.loads(calibration_to_toml(cal))
    data["card"] = {"mark_cell": card.mark_cell, "ring": card.ring, "ink": card.ink}
    return calibration_from_dict(data)


def read(folder: Path) -> int:
    groups = json.loads((folder / "groups.json").read_text())
    for group in groups:
        cal = calibration_from_dict(tomllib.loads((folder / group["camera"]).read_text()))
        reader = BoardReader(cal)
        if group["confirm"]:
            reader.confirm(cv2.imread(str(folder / group["confirm"]), cv2.IMREAD_UNCHANGED))
        for i, name in enumerate(group["frames"]):
            r = reader.read(cv2.imread(str(folder / name), cv2.IMREAD_UNCHANGED))
            line = {
                "group": group["name"],
                "frame": i,
                "cells": [c.value for c in r.cells],
                "confidence": [float(v) for v in r.confidence],
                "hand_over_board": bool(r.hand_over_board),
                "problem": r.problem,
            }
            print(json.dumps(line))
    return 0


def compare(before: Path, after: Path) -> int:
    a, b = before.read_text().splitlines(), after.read_text().splitlines()
    if len(a) != len(b):
        print(f"{len(a)} readings in {before}, {len(b)} in {after}")
        return 1
    differ = [(x, y) for x, y in zip(a, b, strict=True) if x != y]
    for x, y in differ[:20]:
        print(f"- {x}\n+ {y}")
    print(f"{len(a)} readings, {len(differ)} differ")
    return 1 if differ else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("make").add_argument("--out", type=Path, required=True)
    sub.add_parser("read").add_argument("folder", type=Path)
    p = sub.add_parser("compare")
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    args = parser.parse_args(argv)
    if args.command == "make":
        return make(args.out)
    if args.command == "read":
        return read(args.folder)
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
