"""The shipped rig files leave the flight room: pads apart by more than the planned separation,
radio channels inside the 2.4 GHz ISM band, the playing drones spread over the dongles."""

from __future__ import annotations

import itertools
from collections import Counter
from pathlib import Path

import numpy as np

from swarmplay_rt.arena import load_arena
from swarmplay_rt.drones import load_drones
from swarmplay_rt.flight.scheduling import PLAN_MARGIN_H_M

CALIB = Path(__file__).resolve().parents[1] / "calib"
PLAYERS = 5
# ISM band 2400-2483.5 MHz; a Crazyradio channel is 2400 + channel MHz (1 MHz wide at 2M).
ISM_TOP_CHANNEL = 80


def test_pads_are_apart_by_more_than_the_planned_separation_with_room_to_spare():
    arena = load_arena(CALIB / "arena.toml")
    planned = arena.separation_horizontal_m + PLAN_MARGIN_H_M
    gaps = [float(np.hypot(*(a[:2] - b[:2]))) for a, b in itertools.combinations(arena.pads_m, 2)]
    # A drone set down 2.5 cm off its pad towards its neighbour still has a clear start.
    assert min(gaps) >= planned + 0.05


def _dongle_and_channel(uri: str) -> tuple[str, int]:
    dongle, channel = uri.removeprefix("radio://").split("/")[:2]
    return dongle, int(channel)


def test_radio_channels_inside_the_ism_band_and_players_spread_over_dongles():
    drones = load_drones(CALIB / "drones.toml")
    links = [_dongle_and_channel(u) for u in drones.uris]
    assert all(0 <= ch <= ISM_TOP_CHANNEL for _, ch in links)
    per_dongle = Counter(d for d, _ in links[:PLAYERS])
    assert len(per_dongle) >= 2
    assert max(per_dongle.values()) <= 3
    # One channel per dongle: two dongles on one channel would share its air time.
    channel_of = {d: {ch for dd, ch in links if dd == d} for d, _ in links}
    assert all(len(chs) == 1 for chs in channel_of.values())
    assert len({next(iter(c)) for c in channel_of.values()}) == len(channel_of)
