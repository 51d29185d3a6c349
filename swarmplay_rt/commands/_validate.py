"""Checks of command-line numbers, each failing with a one-line InputError that names the option.

argparse turns the text into an int or a float; these say whether the number makes sense: a seed
in the range numpy's generators take, a finite time (`--think inf` would wait for ever), a count
within what the rig has, a display port that is free on its address.
"""

from __future__ import annotations

import errno
import math
import socket

from swarmplay_rt.errors import InputError

SEED_MAX = 2**32 - 1  # seeds are stored in records and policy files as unsigned 32-bit values


def seed(option: str, value: int) -> int:
    if not 0 <= value <= SEED_MAX:
        raise InputError(f"{option} must be 0..{SEED_MAX}, got {value}")
    return value


def count(option: str, value: int, low: int, high: int) -> int:
    if not low <= value <= high:
        raise InputError(f"{option} must be {low}..{high}, got {value}")
    return value


def number(option: str, value: float, low: float, high: float) -> float:
    """A finite number in [low, high] (NaN and infinities refused by name)."""
    if not math.isfinite(value):
        raise InputError(f"{option} must be a finite number, got {value}")
    if not low <= value <= high:
        raise InputError(f"{option} must be {low:g}..{high:g}, got {value:g}")
    return value


def free_port(option: str, host: str, port: int) -> int:
    """A TCP port that can be listened on at `host` now (0: the system picks one)."""
    count(option, port, 0, 65535)
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as exc:
        raise InputError(f"{option}: the address {host!r} cannot be resolved ({exc})") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            why = "in use" if exc.errno == errno.EADDRINUSE else (exc.strerror or str(exc))
            raise InputError(f"{option} {port} on {host} cannot be used ({why})") from None
    return port


def pads_in_arena() -> int:
    """Pads of the simulated arena (calib/arena.toml): the most drones a simulation can fly."""
    from swarmplay_rt.arena import load_arena

    return load_arena().n_pads
