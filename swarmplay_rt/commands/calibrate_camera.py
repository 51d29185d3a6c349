"""`swarmplay calibrate-camera IMAGE --out FILE`: find the grid in a photo of the empty board."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from swarmplay_rt.errors import InputError

if TYPE_CHECKING:
    import numpy as np

    from swarmplay_rt.vision.calibration import Lens

NAME = "calibrate-camera"
HELP = "find the board in a photo of the empty board and write the camera calibration (TOML)"
ORDER = 60


def _lengths(text: str, what: str) -> tuple[float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{what} must be two lengths in metres W,H, got {text!r}") from None
    if len(values) != 2 or not all(math.isfinite(v) and v > 0 for v in values):
        raise InputError(f"{what} must be two positive lengths in metres W,H, got {text!r}")
    return values[0], values[1]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from swarmplay_rt.vision.calibration import DEFAULT_GRID_SIZE_M

    parser.add_argument("image", type=Path, help="photo of the empty board from the mounted camera")
    parser.add_argument("--out", type=Path, default=Path("calib/camera.toml"), help="camera file to write")
    parser.add_argument(
        "--corners",
        metavar="x1,y1,x2,y2,x3,y3,x4,y4",
        help="give the outer grid corners by hand instead (cell 1's first, then clockwise)",
    )
    parser.add_argument(
        "--cell1",
        choices=["top-left", "top-right", "bottom-right", "bottom-left"],
        default="top-left",
        help="the image corner cell 1 is nearest (default top-left)",
    )
    parser.add_argument(
        "--grid-size-m",
        default=",".join(str(v) for v in DEFAULT_GRID_SIZE_M),
        metavar="W,H",
        help="grid width (cells 1 -> 3) and height (cells 1 -> 7) in metres",
    )
    parser.add_argument(
        "--lens",
        metavar="fx,fy,cx,cy,k1,k2,p1,p2[,k3]",
        help="known lens intrinsics and distortion (from a chessboard calibration), to undo the distortion",
    )
    parser.add_argument(
        "--card",
        type=Path,
        metavar="PHOTO",
        help="a photo of the same board with one O card on it: learn the card's mark (size, ring or "
        "disc, ink) for the reader",
    )
    parser.add_argument("--json", action="store_true", help="print what was found as one JSON line")


def _lens(text: str | None) -> Lens | None:
    from swarmplay_rt.vision.calibration import Lens

    if not text:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--lens must be numbers fx,fy,cx,cy,k1,k2,p1,p2[,k3], got {text!r}") from None
    if len(values) not in (8, 9):
        raise InputError(f"--lens needs 8 or 9 numbers (fx,fy,cx,cy,k1,k2,p1,p2[,k3]), got {len(values)}")
    fx, fy, cx, cy = values[:4]
    return Lens(fx, fy, cx, cy, dist=tuple(values[4:]))


def _keep_empty_photo(image: np.ndarray, out: Path) -> None:
    """The empty board beside the camera file: the reader starts from it as the confirmed board."""
    import cv2

    from swarmplay_rt.vision.reader import empty_board_photo

    path = empty_board_photo(out)
    ok, data = cv2.imencode(".png", image)
    try:
        if ok:
            path.write_bytes(data.tobytes())
    except OSError as exc:
        raise InputError(f"cannot write the empty board's photo ({exc})", source=str(path)) from None


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.commands.read_board import load_image
    from swarmplay_rt.vision.calibration import calibration_from_corners, parse_corners, save_calibration
    from swarmplay_rt.vision.find_board import find_board

    grid_size = _lengths(args.grid_size_m, "--grid-size-m")
    lens = _lens(args.lens)
    image = load_image(args.image)
    size = (image.shape[1], image.shape[0])
    if args.corners:
        cal = calibration_from_corners(parse_corners(args.corners), size, grid_size_m=grid_size, lens=lens)
        how, segments = "corners given by hand", None
    else:
        found = find_board(image, cell1_near=args.cell1, grid_size_m=grid_size, lens=lens)
        cal, segments = found.calibration, found.visible_segments
        how = f"found automatically ({segments} of 24 grid line segments seen)"
    if args.card is not None:
        from dataclasses import replace

        from swarmplay_rt.vision.card import learn_card

        photo = load_image(args.card)
        try:
            card = learn_card(image, photo, cal)
        except InputError as exc:
            raise InputError(str(exc), source=str(args.card)) from None
        cal = replace(cal, card=card)
        how += f"; O card learned from {args.card.name}"
    save_calibration(cal, args.out, comment=f"From {args.image.name}: {how}.")
    _keep_empty_photo(image, args.out)
    result = {
        "out": str(args.out),
        "image_size": list(cal.image_size),
        "corners_px": [[round(x, 2), round(y, 2)] for x, y in cal.corners_px],
        "visible_segments": segments,
        "card": None
        if cal.card is None
        else {"mark_cell": cal.card.mark_cell, "ring": cal.card.ring, "ink": cal.card.ink},
    }
    if args.json:
        print(json.dumps(result))
    else:
        corners = ", ".join(f"({x:.1f}, {y:.1f})" for x, y in cal.corners_px)
        card_text = ""
        if cal.card is not None:
            kind = "a disc" if cal.card.ring == 0 else f"a ring {cal.card.ring:.0%} of it wide"
            mark = f"{cal.card.mark_cell:.0%} of a cell"
            card_text = f"; the O card's mark {mark}, {kind}, ink {cal.card.ink:.2f}"
        print(f"wrote {args.out}: grid corners (cells 1, 3, 9, 7) {corners}; {how}{card_text}")
    return 0
