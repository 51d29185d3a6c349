"""Benchmark: reading boards of the independent model (`swarmplay_rt.vision.world`) on seeds kept
out of all tuning (HELDOUT_SEED and up), true corners given: cells right / unknown / wrong per
level and per factor, hands flagged and false flags, and calibrate-camera then reading on pairs
of the same board empty and played."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from swarmplay_rt.bench import Figures
from swarmplay_rt.errors import InputError
from swarmplay_rt.vision.find_board import find_board
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.world import (
    LEVELS,
    card_factors,
    drone_factors,
    empty_twin,
    random_world,
    render_world,
)

TITLE = "Board reading on held-out boards of an independent model"
HELDOUT_SEED = 900_000  # tuning used seeds below 1000; these were never looked at while tuning
WORDS = {0: "empty", 1: "drone", -1: "human"}


def _verdict(state: str, truth: str) -> str:
    return "right" if state == truth else ("unknown" if state == "unknown" else "wrong")


def _tally() -> dict[str, int]:
    return {"right": 0, "unknown": 0, "wrong": 0}


def _read_set(images: int, size: tuple[int, int], hand: bool) -> Figures:
    levels: dict[str, dict[str, int]] = {}
    factors: dict[str, dict[str, dict[str, int]]] = defaultdict(lambda: defaultdict(_tally))
    for level in LEVELS:
        tally = _tally()
        flags = 0
        for k in range(images):
            rng = np.random.default_rng([HELDOUT_SEED + k, LEVELS.index(level), int(hand)])
            world = random_world(rng, level, size, hand=hand)
            image, covered = render_world(world, rng)
            reading = BoardReader(world.camera).read(image)
            flags += reading.hand_over_board
            cards = {c.cell: c for c in world.cards}
            drones = {d.cell: d for d in world.drones}
            for i, state in enumerate(reading.cells):
                v = _verdict(state.value, WORDS[world.cells[i]])
                tally[v] += 1
                per_cell = dict(world.factors, level=level, piece=WORDS[world.cells[i]])
                if i + 1 in cards:
                    per_cell.update(card_factors(cards[i + 1], world.cell_m, world.line_m))
                if i + 1 in drones:
                    per_cell.update(drone_factors(drones[i + 1]))
                if hand:
                    per_cell["under_hand"] = "yes" if i + 1 in covered else "no"
                for name, value in per_cell.items():
                    factors[name][value][v] += 1
        levels[level] = {"images": images, **tally, "hand_flags": flags}
    return {"levels": levels, "factors": {k: dict(v) for k, v in factors.items()}}


def _pairs(count: int, size: tuple[int, int]) -> Figures:
    out = {"pairs": count, "calibrated": 0, "max_corner_error_px": 0.0, **_tally()}
    for k in range(count):
        level = LEVELS[k % 3]
        rng = np.random.default_rng([HELDOUT_SEED + k, 7])
        world = random_world(rng, level, size)
        empty, _ = render_world(empty_twin(world), rng)
        played, _ = render_world(world, rng)
        try:
            found = find_board(empty, grid_size_m=world.camera.grid_size_m)
        except InputError:  # a board not found is counted, not raised
            continue
        out["calibrated"] += 1
        error = float(
            np.abs(np.array(found.calibration.corners_px) - np.array(world.camera.corners_px)).max()
        )
        out["max_corner_error_px"] = max(out["max_corner_error_px"], error)
        reader = BoardReader(found.calibration)
        reader.confirm(empty)
        for i, state in enumerate(reader.read(played).cells):
            out[_verdict(state.value, WORDS[world.cells[i]])] += 1
    return out


def run(quick: bool) -> Figures:
    size = (1280, 720)
    n = 4 if quick else 80
    return {
        "image_size": list(size),
        "heldout_seed": HELDOUT_SEED,
        "no_hands": _read_set(n, size, hand=False),
        "hands": _read_set(n // 2, size, hand=True),
        "calibration_pairs": _pairs(3 if quick else 30, size),
    }


def _pct(t: dict[str, int]) -> str:
    cells = t["right"] + t["unknown"] + t["wrong"]
    if not cells:
        return "| 0 | - | - | - |"
    return (
        f"| {cells} | {100 * t['right'] / cells:.1f}% | {100 * t['unknown'] / cells:.1f}% "
        f"| {100 * t['wrong'] / cells:.2f}% ({t['wrong']}) |"
    )


def markdown(result: Figures) -> str:
    w, h = result["image_size"]
    lines = [
        f"Images at {w}x{h} from `swarmplay_rt.vision.world`, an independent model of the board (mark",
        "35-95% of the cell, ring or disc, white/grey/kraft cards askew to 45 degrees and over lines,",
        "bordered and borderless grids with 5-20 mm lines in dark colours, Crazyflie looks, lamps and",
        f"glare, tilt to 15 degrees), seeds from {result['heldout_seed']} on, never used in tuning. True",
        "corners given. Cells right / unknown / wrong:",
        "",
        "| set | level | images | cells | right | unknown | wrong | hand flags |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name in ("no_hands", "hands"):
        for level, t in result[name]["levels"].items():
            lines.append(f"| {name} | {level} | {t['images']} " + _pct(t) + f" {t['hand_flags']} |")
    lines += [
        "",
        "Per factor (hand-free set, all levels):",
        "",
        "| factor | value | cells | right | unknown | wrong |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for factor, values in sorted(result["no_hands"]["factors"].items()):
        for value, t in sorted(values.items()):
            lines.append(f"| {factor} | {value} " + _pct(t))
    under = result["hands"]["factors"].get("under_hand", {})
    if under:
        lines += [
            "",
            "Hand set, cells under the hand or not:",
            "",
            "| under hand | cells | right | unknown | wrong |",
            "|---|---:|---:|---:|---:|",
        ]
        for value, t in sorted(under.items()):
            lines.append(f"| {value} " + _pct(t))
    p = result["calibration_pairs"]
    lines += [
        "",
        f"calibrate-camera on the empty board, then reading the played board through that calibration "
        f"(the empty image kept as the confirmed board): {p['calibrated']} of {p['pairs']} boards found "
        f"(largest corner error {p['max_corner_error_px']:.1f} px); cells right {p['right']}, unknown "
        f"{p['unknown']}, wrong {p['wrong']}.",
    ]
    return "\n".join(lines)
