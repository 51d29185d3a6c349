#!/usr/bin/env python3
"""Write a seeded synthetic board-image data set: images plus ground truth as JSON.

    python tools/make_vision_dataset.py --out out/vision --count 50 --levels clean,moderate,hard \
        --size 1280x720 --seed 1

For every image `LEVEL/NNNN.png` (or .jpg) a `LEVEL/NNNN.json` holds the cells ("empty", "human",
"drone" for cells 1..9), the grid corners in pixels (cells 1, 3, 9, 7, clockwise), the hand's
cell and the cells it covers, and the camera file (TOML) that reads it; `index.json` lists them
all. Same seed, same bytes. The rendering is swarmplay_rt.vision.dataset / render.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.dataset import LEVELS, make_sample


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size must look like 1280x720, got {text!r}") from None
    if not (64 <= w <= 8192 and 64 <= h <= 8192):
        raise InputError(f"--size must be between 64x64 and 8192x8192, got {text!r}")
    return w, h


def write_dataset(
    out: Path, count: int, levels: list[str], size: tuple[int, int], *, seed: int, fmt: str
) -> dict:
    index = {"seed": seed, "image_size": list(size), "levels": {}}
    for level in levels:
        if level not in LEVELS:
            raise InputError(f"unknown level {level!r}; choose from {', '.join(LEVELS)}")
        folder = out / level
        folder.mkdir(parents=True, exist_ok=True)
        rng = np.random.default_rng([seed, LEVELS.index(level)])
        names = []
        for k in range(count):
            sample = make_sample(rng, level, size)
            name = f"{k:04d}.{fmt}"
            params = [cv2.IMWRITE_JPEG_QUALITY, 95] if fmt == "jpg" else [cv2.IMWRITE_PNG_COMPRESSION, 6]
            ok, data = cv2.imencode(f".{fmt}", sample.image, params)
            if not ok:
                raise InputError(f"could not encode {name}")
            (folder / name).write_bytes(data.tobytes())
            truth = {"image": name, "seed": seed, "index": k, **sample.truth()}
            (folder / f"{k:04d}.json").write_text(json.dumps(truth, indent=1) + "\n")
            names.append(name)
        index["levels"][level] = names
    (out / "index.json").write_text(json.dumps(index, indent=1) + "\n")
    return index


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder to write into")
    parser.add_argument("--count", type=int, default=20, help="images per level")
    parser.add_argument("--levels", default=",".join(LEVELS), help="comma-separated: clean,moderate,hard")
    parser.add_argument("--size", default="1280x720", help="image size WxH")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--format", choices=["png", "jpg"], default="png")
    args = parser.parse_args(argv)
    try:
        if args.count < 1:
            raise InputError("--count must be at least 1")
        index = write_dataset(
            args.out,
            args.count,
            [v.strip() for v in args.levels.split(",") if v.strip()],
            parse_size(args.size),
            seed=args.seed,
            fmt=args.format,
        )
    except InputError as exc:
        print(f"make_vision_dataset: {exc}", file=sys.stderr)
        return 2
    total = sum(len(v) for v in index["levels"].values())
    print(f"wrote {total} images with ground truth to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
