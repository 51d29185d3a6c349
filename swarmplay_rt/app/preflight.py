"""Preflight: what the loaded calibration and policy say about whether the rig can fly at all.

Each loader checks its own file; these checks look across the files and at what the values mean
for flying, and catch rigs that load cleanly but cannot work: no cruise altitude left under the
geofence ceiling, one Crazyflie listed twice under two spellings of its address, arena cells
mirrored against the camera's grid, pads closer than the separation, a table that never learned.
Pure: data in, findings out (`swarmplay check` shows them as rows; any failure is exit 1).
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

# The 2.4 GHz ISM band ends at 2483.5 MHz and Crazyradio channel c is 2400 + c MHz (nRF24LU1+
# datasheet): channels 0..83. The radio can tune to 125, the band cannot.
ISM_LAST_CHANNEL = 83
# What the flight stack keeps clear under the ceiling: arena.cruise_layers_m() stops 0.2 m below it.
CEILING_MARGIN_M = 0.2
# The arena cells and the camera's grid describe one board when every cell agrees within this.
CELL_AGREEMENT_M = 0.02

_URI = re.compile(r"^radio://(\d+|[0-9a-f]+)/(\d+)(?:/(250k|1m|2m))?(?:/([0-9a-f]{1,10}))?$", re.IGNORECASE)
DEFAULT_RATE = "2M"
DEFAULT_ADDRESS = 0xE7E7E7E7E7  # cflib's default radio address


@dataclass(frozen=True)
class Finding:
    """One preflight result. fix: what to change when ok is False."""

    check: str
    item: str
    ok: bool
    detail: str
    fix: str = ""


def radio_identity(uri: str) -> tuple[int, str, int] | None:
    """(channel, data rate, address) a URI reaches, however it is spelled (case, zero padding,
    defaults left out); None for a URI that is not a Crazyradio one. The dongle does not matter:
    two dongles on one channel and address talk to the same Crazyflie."""
    match = _URI.match(uri.strip())
    if match is None:
        return None
    _, channel, rate, address = match.groups()
    return int(channel), (rate or DEFAULT_RATE).upper(), int(address, 16) if address else DEFAULT_ADDRESS


def check_altitudes(arena: Any) -> list[Finding]:
    ceiling = float(arena.geofence_max_m[2])
    cruise = float(arena.cruise_altitude_m)
    room = ceiling - CEILING_MARGIN_M - cruise
    ok = room >= 0.0 and len(arena.cruise_layers_m()) >= 1
    detail = (
        f"cruise {cruise:.2f} m, ceiling {ceiling:.2f} m: {len(arena.cruise_layers_m())} transit layer(s)"
        if ok
        else f"cruise {cruise:.2f} m leaves no transit layer under the ceiling {ceiling:.2f} m "
        f"(needs {CEILING_MARGIN_M:.1f} m clear)"
    )
    return [
        Finding("altitude", "cruise", ok, detail, "" if ok else "raise the geofence ceiling or lower cruise")
    ]


def check_radio(drones: Any) -> list[Finding]:
    findings: list[Finding] = []
    seen: dict[tuple[int, str, int], int] = {}
    for spec in drones.drones:
        identity = radio_identity(spec.uri)
        if identity is None:
            continue  # another link type (a simulated or a USB link): nothing to compare
        channel = identity[0]
        if channel > ISM_LAST_CHANNEL:
            findings.append(
                Finding(
                    "radio plan",
                    f"drone {spec.number}",
                    False,
                    f"channel {channel} is {2400 + channel} MHz, outside the 2.4 GHz ISM band "
                    f"(channels 0..{ISM_LAST_CHANNEL})",
                    "choose a channel 0..83 (the Bitcraze default is 80)",
                )
            )
        other = seen.setdefault(identity, spec.number)
        if other != spec.number:
            findings.append(
                Finding(
                    "radio plan",
                    f"drone {spec.number}",
                    False,
                    f"{spec.uri} reaches the same Crazyflie as drone {other} "
                    f"(channel {channel}, {identity[1]}, address {identity[2]:010X})",
                    "give each drone its own radio address",
                )
            )
    if not findings:
        findings.append(
            Finding("radio plan", "addresses", True, f"{len(drones.drones)} distinct, all in the band")
        )
    return findings


def check_rigid_bodies(drones: Any) -> list[Finding]:
    by_name: dict[str, int] = {}
    findings = []
    for spec in drones.drones:
        key = spec.rigid_body.strip().casefold()
        other = by_name.setdefault(key, spec.number)
        if other != spec.number:
            findings.append(
                Finding(
                    "rigid body names",
                    f"drone {spec.number}",
                    False,
                    f"{spec.rigid_body!r} is drone {other}'s body under another spelling",
                    "name each drone's own object of the mocap software",
                )
            )
    return findings or [Finding("rigid body names", "distinct", True, f"{len(by_name)} distinct")]


def expected_cells_m(arena: Any, camera: Any) -> np.ndarray:
    """Where the camera file's grid puts the centres of cells 1..9 in the world (metres, x, y).
    Board frame: x from cell 1 towards cell 3, y from cell 1 towards cell 7, origin at the board's
    corner beside cell 1; the world's x runs along the board's x and its y against the board's y."""
    grid_w, grid_h = camera.grid_size_m
    off_x, off_y = camera.grid_offset_m
    board_w, board_h = camera.board_size_m
    cells = []
    for cell in range(1, 10):
        row, col = divmod(cell - 1, 3)
        bx = off_x + (col + 0.5) * grid_w / 3
        by = off_y + (row + 0.5) * grid_h / 3
        cells.append(np.asarray(arena.board_center_m[:2]) + np.array([bx - board_w / 2, board_h / 2 - by]))
    return np.array(cells)


def check_board(arena: Any, camera: Any) -> list[Finding]:
    if camera is None:
        return []
    expected = expected_cells_m(arena, camera)
    actual = np.asarray(arena.cells_m)[:, :2]
    error = np.hypot(*(actual - expected).T)
    worst = int(np.argmax(error))
    if float(error.max()) <= CELL_AGREEMENT_M:
        return [
            Finding(
                "board",
                "cells",
                True,
                f"arena cells on the camera's grid (within {error.max() * 100:.1f} cm)",
            )
        ]
    mirrored = np.hypot(*(actual - expected[[2, 1, 0, 5, 4, 3, 8, 7, 6]]).T).max() <= CELL_AGREEMENT_M or (
        np.hypot(*(actual - expected[[6, 7, 8, 3, 4, 5, 0, 1, 2]]).T).max() <= CELL_AGREEMENT_M
    )
    how = "mirrored against" if mirrored else "off"
    return [
        Finding(
            "board",
            f"cell {worst + 1}",
            False,
            f"arena cells are {how} the camera file's grid: cell {worst + 1} is "
            f"{error[worst] * 100:.0f} cm from where the camera sees it",
            "calibrate the camera on this board and keep the arena's cell numbering",
        )
    ]


def check_pads(arena: Any, n_drones: int) -> list[Finding]:
    pads = np.asarray(arena.pads_m)
    findings = []
    if n_drones > len(pads):
        findings.append(
            Finding("pads", "count", False, f"{n_drones} drones but {len(pads)} pads", "add a pad per drone")
        )
    separation = float(arena.separation_horizontal_m)
    for a, b in itertools.combinations(range(len(pads)), 2):
        gap = float(np.hypot(*(pads[a, :2] - pads[b, :2])))
        if gap < separation:
            findings.append(
                Finding(
                    "pads",
                    f"pads {a + 1} and {b + 1}",
                    False,
                    f"{gap:.2f} m apart, less than the separation {separation:.2f} m: their drones "
                    "could not take off at once",
                    "move the pads apart",
                )
            )
    return findings or [
        Finding("pads", "spacing", True, f"{len(pads)} pads at least {separation:.2f} m apart")
    ]


def check_policy(policy: Any) -> list[Finding]:
    from swarmplay_rt.strategy.evaluate import shipping_verdict
    from swarmplay_rt.strategy.recipe import REGENERATE_COMMAND

    if policy is None:
        return []
    episodes = policy.metadata.get("episodes")
    verdict = shipping_verdict(policy.q, episodes=int(episodes) if episodes is not None else None)
    if verdict.ok:
        return [Finding("policy", "play", True, "no sequence of moves beats it, either first mover")]
    return [
        Finding(
            "policy",
            "play",
            False,
            verdict.reason,
            f"regenerate the shipped table: `{REGENERATE_COMMAND}`",
        )
    ]


def preflight(arena: Any, drones: Any, camera: Any = None, policy: Any = None) -> list[Finding]:
    """Every preflight finding for the loaded files (camera and policy optional)."""
    findings = check_altitudes(arena)
    if drones is not None:
        findings += check_radio(drones) + check_rigid_bodies(drones)
    findings += check_board(arena, camera)
    findings += check_pads(arena, len(drones.drones) if drones is not None else 0)
    findings += check_policy(policy)
    return findings
