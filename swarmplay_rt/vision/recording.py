"""The rig's own images as a regression set: recorded frames, the operator's truth, and a score.

A recording directory holds `frame_<t_ns>.png` (t_ns: the camera clock's timestamp of the grab,
integer nanoseconds), `frames.jsonl` (one `{"file", "t_ns", "seq"}` per frame) and, once
labelled, `labels.jsonl` (one `{"file", "cells": [9 of "empty"|"human"|"drone"], "hand": bool}`
per labelled frame; the last line for a file wins). A camera file (`camera.toml`) beside them,
or the one given, says where the grid is.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import TypedDict

import cv2
import numpy as np

from swarmplay_rt.errors import InputError

FRAMES = "frames.jsonl"
LABELS = "labels.jsonl"
WORDS = ("empty", "human", "drone")
LETTERS = {"e": "empty", ".": "empty", "o": "human", "h": "human", "x": "drone", "d": "drone"}


def frame_name(t_ns: int) -> str:
    return f"frame_{int(t_ns):020d}.png"


def save_frame(directory: Path, image: np.ndarray, t_ns: int, seq: int) -> Path:
    """Write one frame losslessly and note it in frames.jsonl."""
    path = directory / frame_name(t_ns)
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise InputError("the frame could not be encoded as PNG", source=str(path))
    try:
        path.write_bytes(data.tobytes())
        with (directory / FRAMES).open("a", encoding="utf-8") as out:
            out.write(json.dumps({"file": path.name, "t_ns": int(t_ns), "seq": int(seq)}) + "\n")
    except OSError as exc:
        raise InputError(f"cannot write the frame ({exc})", source=str(path)) from None
    return path


def recorded_frames(directory: Path) -> list[str]:
    """The frame files of a recording, in time order; InputError when there are none."""
    if not directory.is_dir():
        raise InputError("recording directory not found", source=str(directory))
    names = sorted(p.name for p in directory.glob("frame_*.png"))
    if not names:
        raise InputError("no frame_*.png in the recording directory", source=str(directory))
    return names


def parse_cells(text: str) -> list[str] | None:
    """Nine letters (e/. empty, o/h human, x/d drone; spaces ignored) -> nine words, or None."""
    letters = [c for c in text.strip().lower() if not c.isspace() and c not in ",|"]
    if len(letters) != 9 or any(c not in LETTERS for c in letters):
        return None
    return [LETTERS[c] for c in letters]


class Label(TypedDict):
    """The operator's truth of one frame: the nine cells ("empty", "human", "drone") and a hand."""

    cells: list[str]
    hand: bool


def load_labels(directory: Path) -> dict[str, Label]:
    """file -> {"cells", "hand"}; InputError naming the line when one is malformed."""
    path = directory / LABELS
    if not path.is_file():
        return {}
    out: dict[str, Label] = {}
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            item = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(f"line {number} is not JSON ({exc.msg})", source=str(path)) from None
        cells = item.get("cells") if isinstance(item, dict) else None
        if (
            not isinstance(item, dict)
            or not isinstance(item.get("file"), str)
            or not isinstance(cells, list)
            or len(cells) != 9
            or any(c not in WORDS for c in cells)
            or not isinstance(item.get("hand", False), bool)
        ):
            raise InputError(
                f'line {number} must be {{"file": NAME, "cells": [9 of empty/human/drone], "hand": BOOL}}',
                source=str(path),
            )
        out[item["file"]] = {"cells": cells, "hand": bool(item.get("hand", False))}
    return out


def append_label(directory: Path, name: str, cells: list[str], hand: bool) -> None:
    try:
        with (directory / LABELS).open("a", encoding="utf-8") as out:
            out.write(json.dumps({"file": name, "cells": cells, "hand": bool(hand)}) + "\n")
    except OSError as exc:
        raise InputError(f"cannot write the labels ({exc})", source=str(directory / LABELS)) from None


def labelled_images(directory: Path) -> Iterator[tuple[str, np.ndarray, Label]]:
    """(file, image, label) of every labelled frame whose file can be read."""
    for name, label in sorted(load_labels(directory).items()):
        data = np.fromfile(str(directory / name), dtype=np.uint8) if (directory / name).is_file() else None
        image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data is not None and data.size else None
        if image is None:
            raise InputError("a labelled frame is missing or not an image", source=str(directory / name))
        yield name, image, label
