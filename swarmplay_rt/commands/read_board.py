"""`swarmplay read-board IMAGE`: read the nine cells of the board in a camera image."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from swarmplay_rt.errors import InputError

if TYPE_CHECKING:
    import numpy as np

    from swarmplay_rt.ports import BoardReaderPort
    from swarmplay_rt.vision.calibration import CameraCalibration

NAME = "read-board"
HELP = "read the board (empty / human / drone / unknown per cell) from a camera image"
ORDER = 50

DEFAULT_CALIBRATION = Path("calib/camera.toml")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("image", type=Path, help="camera image (PNG, JPEG, ...)")
    parser.add_argument("--json", action="store_true", help='print {"cells": [...], ...} as one JSON line')
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--calib", type=Path, metavar="FILE", help="camera calibration (TOML) from calibrate-camera"
    )
    where.add_argument(
        "--corners",
        metavar="x1,y1,x2,y2,x3,y3,x4,y4",
        help="outer grid corners in pixels: cell 1's first, then clockwise in the image (cells 1, 3, 9, 7)",
    )
    parser.add_argument(
        "--baseline", action="store_true", help="use the seed paper's density-threshold pipeline"
    )
    parser.add_argument(
        "--reference",
        type=Path,
        metavar="IMAGE",
        help="a photo of the same board empty, taken as the confirmed board (default: the one "
        "calibrate-camera kept beside --calib FILE, if any)",
    )
    parser.epilog = (
        "Without --calib or --corners the grid is found in the image itself; where it cannot be, "
        f"{DEFAULT_CALIBRATION} is used. Exit 2 when the image or the calibration cannot be read."
    )


def load_image(path: Path) -> np.ndarray:
    """The image as BGR uint8; InputError when the file is missing, is not a PNG, JPEG or BMP
    image, or its header claims more pixels than a camera frame has (checked before decoding)."""
    from swarmplay_rt import bounded

    if not path.exists():
        raise InputError("image file not found", source=str(path))
    image: np.ndarray = bounded.read_image(path)
    return image


def resolve_calibration(args: argparse.Namespace, image: np.ndarray) -> tuple[CameraCalibration, str]:
    from swarmplay_rt.vision.calibration import calibration_from_corners, load_calibration, parse_corners
    from swarmplay_rt.vision.find_board import find_board

    size = (image.shape[1], image.shape[0])
    if args.corners:
        return calibration_from_corners(parse_corners(args.corners), size), "corners"
    if args.calib:
        return load_calibration(args.calib), str(args.calib)
    try:
        return find_board(image).calibration, "found in the image"
    except InputError as not_found:
        if DEFAULT_CALIBRATION.is_file():
            return load_calibration(DEFAULT_CALIBRATION), str(DEFAULT_CALIBRATION)
        raise InputError(f"{not_found}; or pass --calib FILE") from None


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.vision.baseline import BaselineReader
    from swarmplay_rt.vision.reader import reader_for

    image = load_image(args.image)
    calibration, source = resolve_calibration(args, image)
    reader: BoardReaderPort
    if args.baseline:
        reader = BaselineReader(calibration)
    else:
        ours = reader_for(calibration, args.calib)
        if args.reference is not None:
            ours.confirm(load_image(args.reference))
        reader = ours
    reading = reader.read(image)
    if args.json:
        out = reading.to_json()
        out["reader"] = "baseline" if args.baseline else "swarmplay"
        out["calibration"] = source
        print(json.dumps(out))
        return 0
    marks = {"empty": ".", "human": "O", "drone": "X", "unknown": "?"}
    for row in range(3):
        print(" ".join(marks[c.value] for c in reading.cells[row * 3 : row * 3 + 3]))
    if reading.hand_over_board:
        print("a hand is over the board")
    if reading.problem:
        print(reading.problem)
    return 0
