"""`swarmplay label DIR`: the operator marks the truth of recorded frames at a terminal prompt."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "label"
HELP = "mark the true cells of recorded camera frames (a terminal prompt), for bench --images"
ORDER = 63


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("directory", type=Path, help="a directory from record-camera")
    parser.add_argument("--count", type=int, default=10, help="label at most this many unlabelled frames")
    parser.add_argument(
        "--calib", type=Path, help="camera file, to print the reader's guess beside each frame"
    )
    parser.epilog = (
        "For each frame type nine letters for cells 1..9 (e empty, o O card, x drone), add h if a "
        "hand is over the board (e.g. 'eoxeeeeee h'); an empty line skips the frame, q stops."
    )


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.commands.read_board import load_image
    from swarmplay_rt.vision.recording import append_label, load_labels, parse_cells, recorded_frames

    names = recorded_frames(args.directory)
    done = load_labels(args.directory)
    reader = None
    if args.calib is not None:
        from swarmplay_rt.vision.calibration import load_calibration
        from swarmplay_rt.vision.reader import BoardReader

        reader = BoardReader(load_calibration(args.calib), confirm_frames=0)
    todo = [n for n in names if n not in done][: max(0, args.count)]
    labelled = 0
    for name in todo:
        guess = ""
        if reader is not None:
            reading = reader.read(load_image(args.directory / name))
            marks = {"empty": "e", "human": "o", "drone": "x", "unknown": "?"}
            guess = " (reader: " + "".join(marks[c.value] for c in reading.cells) + ")"
        while True:
            print(f"{args.directory / name}{guess}: cells 1..9 [e/o/x] [h]? ", end="", flush=True)
            line = sys.stdin.readline()
            if not line or line.strip().lower() == "q":
                print(f"labelled {labelled} frames")
                return 0
            if not line.strip():
                break
            words = line.split()
            cells = parse_cells(words[0])
            hand = len(words) > 1 and words[1].lower() == "h"
            if cells is None or len(words) > 2 or (len(words) == 2 and not hand):
                print("  nine letters e/o/x, then h if a hand is over the board; empty line skips, q stops")
                continue
            append_label(args.directory, name, cells, hand)
            labelled += 1
            break
    print(f"labelled {labelled} frames")
    return 0
