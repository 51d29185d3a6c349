"""The typed boundaries hold: mypy, strict on the packages listed there ([tool.mypy] in
pyproject.toml), finds nothing. A flight stack that lost a member of the match's FlightPort (the
hand-over-board interlock, say) fails here instead of silently switching a safety rule off."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_strict_is_clean() -> None:
    if importlib.util.find_spec("mypy") is None:
        pytest.skip("mypy is not installed (it comes with the test extra: pip install -e '.[test]')")
    result = subprocess.run(
        [sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True, check=False, timeout=600
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_flight_stack_without_the_hand_interlock_is_not_a_flight_port(tmp_path: Path) -> None:
    if importlib.util.find_spec("mypy") is None:
        pytest.skip("mypy is not installed")
    probe = tmp_path / "no_interlock.py"
    probe.write_text(
        "from swarmplay_rt.flight import FlightStack\n"
        "from swarmplay_rt.match.flight_port import FlightPort\n"
        "class NoInterlock(FlightStack):\n"
        "    set_takeoff_hold = None\n"
        "def use(stack: NoInterlock) -> FlightPort:\n"
        "    return stack\n",
        encoding="utf-8",
    )
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", str(probe)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert result.returncode == 1 and "set_takeoff_hold" in result.stdout, result.stdout + result.stderr
