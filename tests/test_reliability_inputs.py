"""Bad input never crashes the kiosk and never runs foreign code: through the real CLI, every bad
policy file, calibration file and argument gives exit code 2 with one line naming what is wrong,
before anything flies. The cases are listed in BAD_INPUTS so the reliability table can count them.
"""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from swarmplay_rt import cli
from swarmplay_rt.strategy.policy import default_policy_path

REPO = Path(__file__).resolve().parent.parent
CALIB = REPO / "calib"


class RunsCode:
    """Unpickling this runs a shell command that leaves a marker file behind."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _policy_arrays() -> dict[str, np.ndarray]:
    with np.load(default_policy_path(), allow_pickle=False) as npz:
        return {name: npz[name] for name in npz.files}


def pickled_object_array(tmp: Path, marker: Path) -> Path:
    arrays = _policy_arrays()
    arrays["q"] = np.array([RunsCode(marker)], dtype=object)
    path = tmp / "policy.npz"
    np.savez(path, **arrays)  # numpy pickles object arrays on save
    return path


def raw_pickle(tmp: Path, marker: Path) -> Path:
    path = tmp / "policy.npz"
    path.write_bytes(pickle.dumps(RunsCode(marker)))
    return path


def npy_pickle(tmp: Path, marker: Path) -> Path:
    path = tmp / "policy.npz"
    np.save(path.with_suffix(".npy"), np.array([RunsCode(marker)], dtype=object), allow_pickle=True)
    path.with_suffix(".npy").rename(path)
    return path


def wrong_shape(tmp: Path, marker: Path) -> Path:
    arrays = _policy_arrays()
    arrays["q"] = arrays["q"][:100]
    path = tmp / "policy.npz"
    np.savez(path, **arrays)
    return path


def nan_values(tmp: Path, marker: Path) -> Path:
    arrays = _policy_arrays()
    q = arrays["q"].copy()
    q[5, 3] = np.nan
    arrays["q"] = q
    path = tmp / "policy.npz"
    np.savez(path, **arrays)
    return path


def not_a_zip(tmp: Path, marker: Path) -> Path:
    path = tmp / "policy.npz"
    path.write_bytes(b"PK\x03\x04 this is not really a zip archive")
    return path


POLICIES: dict[str, Callable[[Path, Path], Path]] = {
    "policy: object array with a pickle payload": pickled_object_array,
    "policy: a raw pickle named .npz": raw_pickle,
    "policy: a pickled .npy named .npz": npy_pickle,
    "policy: q of the wrong shape": wrong_shape,
    "policy: NaN in q": nan_values,
    "policy: broken archive": not_a_zip,
}


@pytest.mark.parametrize("case", list(POLICIES))
def test_bad_policy_is_refused_without_running_code(tmp_path, capsys, case):
    marker = tmp_path / "code-ran"
    path = POLICIES[case](tmp_path, marker)
    for argv in (
        ["eval", str(path), "--json"],
        ["kiosk", "--sim", "--fast", "--max-games", "1", "--policy", str(path)],
    ):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(path) in err, err
    assert not marker.exists(), "unpickling ran foreign code"


def test_pickle_payload_refused_in_a_fresh_process(tmp_path):
    """The same, through the installed command in its own process (nothing imported beforehand)."""
    marker = tmp_path / "code-ran"
    path = pickled_object_array(tmp_path, marker)
    # The payload is live: unpickling it on purpose runs the command.
    with np.load(path, allow_pickle=True) as npz:
        npz["q"]
    assert marker.exists()
    marker.unlink()
    proc = subprocess.run(
        [sys.executable, "-m", "swarmplay_rt", "eval", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "pickle" in proc.stderr.lower()
    assert not marker.exists()


# ---------------------------------------------------------------------------------------------
# Calibration files: (file, text edit) -> the loader must name the problem.

CALIB_EDITS: dict[str, tuple[str, str, str]] = {
    "arena: missing [separation] horizontal_m": ("arena.toml", "horizontal_m = 0.25\n", ""),
    "arena: board size of the wrong type": ("arena.toml", "size_m = [1.0, 1.2]", 'size_m = "big"'),
    "arena: speed limit out of range": (
        "arena.toml",
        "max_velocity_m_s = [1.0, 1.0, 1.0]",
        "max_velocity_m_s = [100.0, 1.0, 1.0]",
    ),
    "arena: geofence inverted": ("arena.toml", "max_m = [0.9, 1.3, 2.2]", "max_m = [-2.0, 1.3, 2.2]"),
    "arena: not TOML": ("arena.toml", "[board]", "[board"),
    "drones: missing rigid_body": ("drones.toml", 'rigid_body = "cf3"\n', ""),
    "drones: uri of the wrong type": ("drones.toml", 'uri = "radio://0/80/2M/E7E7E7E702"', "uri = 42"),
    "drones: radio channel out of range": (
        "drones.toml",
        'uri = "radio://0/80/2M/E7E7E7E701"',
        'uri = "radio://0/200/2M/E7E7E7E701"',
    ),
    "drones: two drones on one rigid body": ("drones.toml", 'rigid_body = "cf2"', 'rigid_body = "cf1"'),
    "drones: unknown format_version": ("drones.toml", "format_version = 1", "format_version = 99"),
    "camera: missing image size": ("camera.toml", "height = 480\n", ""),
    "camera: corners of the wrong type": (
        "camera.toml",
        "corners_px = [[147.2, 34.8], [492.8, 34.8], [492.8, 445.2], [147.2, 445.2]]",
        'corners_px = "top left"',
    ),
    "camera: corners outside the image": (
        "camera.toml",
        "[492.8, 445.2], [147.2, 445.2]]",
        "[4928.0, 4452.0], [147.2, 445.2]]",
    ),
}


def _broken_calib(tmp_path: Path, case: str) -> Path:
    name, old, new = CALIB_EDITS[case]
    folder = tmp_path / "calib"
    shutil.copytree(CALIB, folder)
    path = folder / name
    text = path.read_text()
    assert old in text, f"the calibration file changed: update the case {case!r}"
    path.write_text(text.replace(old, new, 1))
    return folder


@pytest.mark.parametrize("case", list(CALIB_EDITS))
def test_bad_calibration_exits_2_before_anything_flies(tmp_path, capsys, case):
    folder = _broken_calib(tmp_path, case)
    file_name = CALIB_EDITS[case][0]
    for argv in (
        ["check", "--sim", "--calib", str(folder)],
        [
            "kiosk",
            "--calib",
            str(folder),
            "--connect-timeout",
            "0.1",
        ],  # the real rig: refused before any device
    ):
        assert cli.main(argv) == 2, (argv, capsys.readouterr())
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and file_name in err, err


# ---------------------------------------------------------------------------------------------
# CLI misuse

MISUSE: dict[str, list[str]] = {
    "demo: zero games": ["demo", "--games", "0"],
    "demo: games not a number": ["demo", "--games", "many"],
    "demo: unknown strategy": ["demo", "--strategy", "luck"],
    "demo: too few drones": ["demo", "--drones", "2"],
    "demo: mistake rate above 1": ["demo", "--mistakes", "1.5"],
    "demo: unknown fault": ["demo", "--faults", "meteor"],
    "kiosk: unknown schedule": ["kiosk", "--sim", "--schedule", "sometimes"],
    "kiosk: negative max games": ["kiosk", "--sim", "--max-games", "-1"],
    "kiosk: display port out of range": ["kiosk", "--sim", "--display-port", "70000"],
    "kiosk: unknown option": ["kiosk", "--sim", "--turbo"],
    "report: records file missing": ["report", "/nonexistent/games.jsonl"],
    "unknown command": ["fly-away"],
}


@pytest.mark.parametrize("case", list(MISUSE))
def test_cli_misuse_exits_2_with_one_line(capsys, case):
    with pytest.raises(SystemExit) as info:
        code = cli.main(MISUSE[case])
        raise SystemExit(code)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err


def test_a_drone_whose_body_is_never_seen_is_never_sent():
    """An unknown or missing rigid body at run time: that drone stays on its pad (a safe state)."""
    from swarmplay_rt.arena import load_arena
    from swarmplay_rt.flight import FlightStack
    from swarmplay_rt.ports import MocapFrame, SetpointBatch

    arena = load_arena()
    stack = FlightStack(arena, 3)
    out = SetpointBatch.zeros(3)
    pads = arena.pads_m[:3] + np.array([0.0, 0.0, arena.rest_offset_m])
    for k in range(1, 30):
        pos = pads.copy()
        pos[1] = np.nan  # drone 2's body is not in the stream
        seen = np.array([True, False, True])
        quat = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
        frame = MocapFrame(k * 10_000_000, k, pos, quat, seen)
        stack.step(k * 10_000_000, frame, None, out)
    assert stack.choose_drone_for_cell(1) in (0, 2)
    # Even the nearest cell to drone 2's pad gets another drone.
    cell_near_2 = int(np.argmin(np.hypot(*(arena.cells_m[:, :2] - arena.pads_m[1, :2]).T))) + 1
    assert stack.choose_drone_for_cell(cell_near_2) != 1
    assert stack.choose_drone_for_cell(cell_near_2, exclude=(0, 2)) is None


BAD_INPUTS = (
    *POLICIES,
    "policy: pickle payload in a fresh process",
    *CALIB_EDITS,
    *MISUSE,
    "mocap: a drone's rigid body never seen",
)
