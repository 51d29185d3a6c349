"""Benchmark: board reading accuracy per difficulty level, ours beside the paper's pipeline on
the same images, debounced turns on the hardest level, and the time per frame at 720p and 1080p."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from swarmplay_rt.bench import Figures
from swarmplay_rt.ports import BoardReaderPort, Verdict
from swarmplay_rt.vision.baseline import BaselineReader
from swarmplay_rt.vision.calibration import CameraCalibration
from swarmplay_rt.vision.camera_model import overhead_camera
from swarmplay_rt.vision.dataset import LEVELS, WORDS, make_sample, make_turn, random_scene
from swarmplay_rt.vision.debounce import Debouncer
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.render import render_board

TITLE = "Board reading from the camera"
SEED = 20240611
REST_FRAMES = 30  # 1 s of still board after the hand has gone (a move needs 0.5 s of it)

READERS: dict[str, Callable[[CameraCalibration], BoardReaderPort]] = {
    "swarmplay": BoardReader,
    "paper": BaselineReader,
    "paper on our top-down warp": lambda cal: BaselineReader(cal, top_down=True),
}


def _accuracy(images_per_level: int, size: tuple[int, int]) -> Figures:
    out: Figures = {}
    for level in LEVELS:
        rng = np.random.default_rng([SEED, LEVELS.index(level)])
        tally = {name: {"right": 0, "unknown": 0, "wrong": 0} for name in READERS}
        hands = {"images": 0, "flagged": 0, "false_flags": 0, "wrong_cells_under_hand": 0}
        for _ in range(images_per_level):
            sample = make_sample(rng, level, size)
            truth = [WORDS[v] for v in sample.scene.cells]
            for name, make in READERS.items():
                reading = make(sample.camera).read(sample.image)
                for cell, state in enumerate(reading.cells):
                    key = (
                        "right"
                        if state.value == truth[cell]
                        else "unknown"
                        if state.value == "unknown"
                        else "wrong"
                    )
                    tally[name][key] += 1
                    if name == "swarmplay" and key == "wrong" and cell + 1 in sample.occluded_cells:
                        hands["wrong_cells_under_hand"] += 1
                if name == "swarmplay":
                    hand = sample.scene.hand_cell is not None
                    hands["images"] += hand
                    hands["flagged"] += hand and reading.hand_over_board
                    hands["false_flags"] += (not hand) and reading.hand_over_board
        cells = 9 * images_per_level
        out[level] = {
            "images": images_per_level,
            "cells": cells,
            **{
                name: {**t, "accuracy": t["right"] / cells, "wrong_rate": t["wrong"] / cells}
                for name, t in tally.items()
            },
            "hand": hands,
        }
    return out


def _turns(count: int, size: tuple[int, int]) -> Figures:
    """Debounced turns on the hard level: a confirmed move must be the card's cell, or nothing."""
    rng = np.random.default_rng([SEED, 99])
    result = {
        name: {"turns": 0, "moves_right": 0, "moves_wrong": 0, "moves_missed": 0, "illegal_reports": 0}
        for name in ("swarmplay", "paper")
    }
    for k in range(count):
        place = k % 4 != 3  # every fourth turn the hand comes and goes without a card
        turn = make_turn(rng, "hard", size, place=place, rest_frames=REST_FRAMES)
        for name, r in result.items():
            reader = READERS[name](turn.camera)
            debouncer = Debouncer(min_frames=3, min_stable_ns=500_000_000)
            first = None
            illegal = False
            for t_ns, image in turn.frames:
                verdict = debouncer.update(t_ns, reader.read(image), turn.believed)
                if verdict.verdict is Verdict.MOVE and first is None:
                    first = verdict.cell
                illegal |= verdict.verdict is Verdict.ILLEGAL
            r["turns"] += 1
            r["illegal_reports"] += illegal
            if first is not None and first == turn.move_cell:
                r["moves_right"] += 1
            elif first is not None:
                r["moves_wrong"] += 1
            elif turn.move_cell is not None:
                r["moves_missed"] += 1
    return result


def _timing(reps: int) -> Figures:
    """Wall and CPU time of one read, OpenCV held to one thread so the CPU time is the whole cost
    (the wall time on a shared virtual machine also holds the time other work takes the core)."""
    import cv2

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        return _timed_reads(reps)
    finally:
        cv2.setNumThreads(threads)


def _timed_reads(reps: int) -> Figures:
    out: dict[str, dict[str, float]] = {}
    for size in ((1280, 720), (1920, 1080)):
        rng = np.random.default_rng([SEED, size[0]])
        cam = overhead_camera(size, tilt_x_rad=0.08, yaw_rad=0.05, dist=(-0.08, 0.0, 0.0, 0.0, 0.0))
        frames = [render_board(random_scene(rng, "hard"), cam, rng, "hard") for _ in range(4)]
        row: dict[str, float] = {}
        for name in ("swarmplay", "paper"):
            reader = READERS[name](cam)
            reader.read(frames[0])  # warm-up: remap tables are built once per frame size
            wall, cpu = [], []
            for i in range(reps):
                frame = frames[i % len(frames)]
                c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
                reader.read(frame)
                wall.append(time.perf_counter_ns() - t0)
                cpu.append(time.thread_time_ns() - c0)
            row[f"{name}_median_ms"] = statistics.median(wall) / 1e6
            row[f"{name}_p90_ms"] = float(np.percentile(wall, 90)) / 1e6
            row[f"{name}_cpu_median_ms"] = statistics.median(cpu) / 1e6
        out[f"{size[0]}x{size[1]}"] = row
    return out


def recorded(directory: Path) -> Figures:
    """The reader on a labelled recording of the rig: cells right / unknown / wrong, hands."""
    from swarmplay_rt.errors import InputError
    from swarmplay_rt.vision.calibration import load_calibration
    from swarmplay_rt.vision.recording import labelled_images

    camera_file = directory / "camera.toml"
    if not camera_file.is_file():
        camera_file = Path("calib/camera.toml")
    calibration = load_calibration(camera_file)
    reader = BoardReader(calibration, confirm_frames=0)
    counts = dict.fromkeys(
        ("frames", "right", "unknown", "wrong", "hands", "hands_flagged", "false_hand_flags"), 0
    )
    wrong_frames: list[str] = []
    for name, image, label in labelled_images(directory):
        reading = reader.read(image)
        counts["frames"] += 1
        wrong = False
        for state, truth in zip(reading.cells, label["cells"], strict=True):
            key = "right" if state.value == truth else ("unknown" if state.value == "unknown" else "wrong")
            counts[key] += 1
            wrong |= key == "wrong"
        if wrong:
            wrong_frames.append(name)
        hand = bool(label["hand"])
        counts["hands"] += hand
        counts["hands_flagged"] += hand and reading.hand_over_board
        counts["false_hand_flags"] += (not hand) and reading.hand_over_board
    if counts["frames"] == 0:
        raise InputError("no labelled frames; run `swarmplay label DIR` first", source=str(directory))
    return {"directory": str(directory), "camera": str(camera_file), **counts, "wrong_frames": wrong_frames}


def run(quick: bool, images: Path | None = None) -> Figures:
    if images is not None:
        return {"recorded": recorded(images)}
    size = (640, 480) if quick else (1280, 720)
    return {
        "image_size": list(size),
        "accuracy": _accuracy(3 if quick else 60, size),
        "turns_hard": _turns(1 if quick else 24, (640, 480)),
        "timing": _timing(8 if quick else 300),
    }


def markdown(result: Figures) -> str:
    if "recorded" in result:
        r = result["recorded"]
        cells = r["right"] + r["unknown"] + r["wrong"]
        return (
            f"Labelled rig frames in `{r['directory']}` (camera file `{r['camera']}`): {r['frames']} frames, "
            f"{cells} cells: {r['right']} right, {r['unknown']} unknown, {r['wrong']} wrong; hands flagged "
            f"{r['hands_flagged']} of {r['hands']}, {r['false_hand_flags']} false hand flags."
        )
    w, h = result["image_size"]
    lines = [
        f"Synthetic images at {w}x{h} (`swarmplay_rt.vision.dataset`, seeded), every reader on the same",
        "images with the true calibration. A cell is right, unknown (ours only: a hand, or no match)",
        "or wrong. Hands appear in a third of the hard images.",
        "",
        "| level | images | swarmplay right | unknown | wrong | paper right | wrong "
        "| paper on top-down warp right |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for level, r in result["accuracy"].items():
        ours, paper, warp = r["swarmplay"], r["paper"], r["paper on our top-down warp"]
        cells = [
            f"{100 * ours['accuracy']:.1f}%",
            f"{100 * ours['unknown'] / r['cells']:.1f}%",
            f"{100 * ours['wrong_rate']:.2f}%",
            f"{100 * paper['accuracy']:.1f}%",
            f"{100 * paper['wrong_rate']:.1f}%",
            f"{100 * warp['accuracy']:.1f}%",
        ]
        lines.append(f"| {level} | {r['images']} | " + " | ".join(cells) + " |")
    hard = result["accuracy"].get("hard", {}).get("hand")
    if hard:
        lines += [
            "",
            f"Hard level hands: {hard['flagged']} of {hard['images']} images with a hand flagged, "
            f"{hard['false_flags']} false flags, {hard['wrong_cells_under_hand']} wrong cells under a hand.",
        ]
    lines += [
        "",
        "Debounced turns on the hard level (30 FPS; a move needs 3 frames and 0.5 s stable, no hand):",
        "the hand holds the card over the cell for 0.4 s, puts it down, stays 0.4 s, leaves; then 1 s",
        "of still board. Every fourth turn the hand leaves without a card. Missed = not confirmed",
        "within that second (an unknown frame restarts the count; a live camera goes on).",
        "",
        "| reader | turns | moves right | wrong moves confirmed | missed | illegal reports |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, t in result["turns_hard"].items():
        lines.append(
            f"| {name} | {t['turns']} | {t['moves_right']} | {t['moves_wrong']} | {t['moves_missed']} | "
            f"{t['illegal_reports']} |"
        )
    lines += [
        "",
        "Time per frame on this machine (one `read` of a hard image, OpenCV on one thread; wall",
        "median and p90, and the median CPU time of the reading thread):",
        "",
        "| frame | swarmplay median | p90 | CPU | paper median | p90 | CPU |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for size, t in result["timing"].items():
        keys = ("median_ms", "p90_ms", "cpu_median_ms")
        figures = [f"{t[f'{name}_{key}']:.2f} ms" for name in ("swarmplay", "paper") for key in keys]
        lines.append(f"| {size} | " + " | ".join(figures) + " |")
    return "\n".join(lines)
