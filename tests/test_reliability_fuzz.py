"""Fuzzing the loaders and the command line: whatever the bytes or the numbers, the answer is a
value or a one-line InputError (never a traceback), in bounded memory, and never a hang (an alarm
is the anti-hang guard, far above what any case needs)."""

from __future__ import annotations

import contextlib
import math
import signal
import tracemalloc
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmplay_rt import bounded, cli
from swarmplay_rt.arena import load_arena
from swarmplay_rt.commands import demo, kiosk
from swarmplay_rt.drones import load_drones
from swarmplay_rt.errors import InputError
from swarmplay_rt.match.records import read_records
from swarmplay_rt.strategy.policy import default_policy_path, load_policy
from swarmplay_rt.vision.calibration import load_calibration

REPO = Path(__file__).resolve().parent.parent
MEMORY_LIMIT_BYTES = 200 * 1024 * 1024
GUARD_S = 60  # anti-hang only


@contextlib.contextmanager
def bounded_run() -> Iterator[None]:
    def hung(signum: int, frame: object) -> None:
        raise AssertionError("hung")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(GUARD_S)
    tracemalloc.start()
    try:
        yield
        _, peak = tracemalloc.get_traced_memory()
        assert peak < MEMORY_LIMIT_BYTES, f"{peak / 1e6:.0f} MB"
    finally:
        tracemalloc.stop()
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def record_line() -> bytes:
    return b'{"game":1,"outcome":"draw","first_mover":"drones","strategy":"rl","moves":[{"cell":5}]}\n'


def png_bytes() -> bytes:
    import cv2
    import numpy as np

    ok, data = cv2.imencode(".png", np.full((48, 64, 3), 200, np.uint8))
    assert ok
    return data.tobytes()


LOADERS: dict[str, tuple[Callable[[Path], object], Callable[[], bytes], str]] = {
    "arena": (load_arena, (REPO / "calib" / "arena.toml").read_bytes, "arena.toml"),
    "drones": (load_drones, (REPO / "calib" / "drones.toml").read_bytes, "drones.toml"),
    "camera": (load_calibration, (REPO / "calib" / "camera.toml").read_bytes, "camera.toml"),
    "policy": (load_policy, default_policy_path().read_bytes, "policy.npz"),
    "records": (read_records, lambda: record_line() * 3, "games.jsonl"),
    "image": (bounded.read_image, png_bytes, "board.png"),
}


@st.composite
def mutated(draw: st.DrawFn, original: bytes) -> bytes:
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 8))):
        how = draw(st.sampled_from(("flip", "cut", "insert", "repeat", "overwrite")))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if how == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif how == "cut":
            del data[at : at + draw(st.integers(1, 4096))]
        elif how == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=64))
        elif how == "repeat":
            data[at:at] = data[at : at + 64] * draw(st.integers(2, 2000))
        else:
            chunk = draw(st.sampled_from((b"nan", b"inf", b"[[[[", b"9" * 50, b"\xff", b"\x00", b"-1e999")))
            data[at : at + len(chunk)] = chunk
    return bytes(data)


@pytest.mark.parametrize("name", list(LOADERS))
def test_loaders_under_mutated_input(tmp_path_factory, name):
    load, original, file_name = LOADERS[name]
    folder = tmp_path_factory.mktemp(name)
    path = folder / file_name

    @settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(data=mutated(original()))
    def check(data: bytes) -> None:
        path.write_bytes(data)
        with bounded_run():
            try:
                load(path)
            except InputError as exc:
                assert "\n" not in str(exc)

    check()


NUMBER_TEXT = st.one_of(
    st.integers(-(2**70), 2**70).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(("inf", "-inf", "nan", "1e999", "0x10", "", "-0", "1_000", "٣", " 5 ", "5e-324")),
)
OPTIONS = {
    demo: ("--games", "--seed", "--drones", "--think", "--mistakes", "--display-port"),
    kiosk: (
        "--max-games",
        "--seed",
        "--drones",
        "--think",
        "--mistakes",
        "--abandon-after",
        "--connect-timeout",
    ),
}


@pytest.mark.parametrize("command", [demo, kiosk], ids=["demo", "kiosk"])
def test_command_line_numbers_are_checked_or_refused_in_one_line(command):
    parser = cli.build_parser()

    @settings(max_examples=150, deadline=None)
    @given(values=st.lists(st.tuples(st.sampled_from(OPTIONS[command]), NUMBER_TEXT), max_size=4))
    def check(values: list[tuple[str, str]]) -> None:
        argv = [command.NAME, *(["--sim"] if command is kiosk else [])]
        for option, text in values:
            argv += [f"{option}={text}"]
        with bounded_run():
            try:
                args = parser.parse_args(argv)
            except SystemExit as stop:
                assert stop.code == 2
                return
            try:
                command._check(args)
            except InputError as exc:
                assert "\n" not in str(exc)
                return
        # Accepted: every number is one a run can use.
        for option, _ in values:
            value = getattr(args, option.lstrip("-").replace("-", "_"))
            assert math.isfinite(value), (option, value)
        assert 0 <= args.seed < 2**32

    check()
