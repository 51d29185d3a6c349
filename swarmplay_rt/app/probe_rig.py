"""The rig `swarmplay check` probes: its ports (real or simulated), the roster and the board reader.

Unlike the playing rigs (sim_rig, hardware_rig) nothing here starts a session or a loop: the check
polls the ports itself. A camera that fails to open, or a camera calibration that does not load, is
kept as a finding (camera_problem, reader_problem) for the check's rows, not raised.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass
class ProbeRig:
    """What the checks look at: the ports (real or simulated), the roster and the board reader."""

    clock: Any
    radio: Any
    mocap: Any
    camera: Any
    drones: Any  # swarmplay_rt.drones.DronesConfig
    reader: Any  # swarmplay_rt.vision.reader.BoardReader, or None when the calibration failed
    reader_problem: str = ""  # why there is no reader
    camera_problem: str = ""  # why there is no camera (camera is None then)
    simulated: bool = False


def build_sim_probe(calib_dir: Path, *, seed: int = 0) -> tuple[ProbeRig, Callable[[], None]]:
    """The simulated rig of `swarmplay demo`, one drone per roster entry, on a simulated clock."""
    import numpy as np

    from swarmplay_rt.adapters.camera_sim import SimCamera
    from swarmplay_rt.adapters.hardware import load_rig_files
    from swarmplay_rt.rt.clock import SimClock
    from swarmplay_rt.sim import SwarmSim
    from swarmplay_rt.vision.render import BoardScene

    drones, arena = load_rig_files(calib_dir)
    calibration = _camera_calibration(calib_dir, sim=True)
    sim_rng, camera_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    clock = SimClock()
    sim = SwarmSim(arena, len(drones), sim_rng)
    clock.add_listener(sim.advance_to)
    camera = SimCamera(lambda: BoardScene(cells=(0,) * 9), clock, camera_rng, calibration=calibration)
    rig = ProbeRig(
        clock=clock,
        radio=sim.radio,
        mocap=sim.mocap,
        camera=camera,
        drones=drones,
        reader=_reader(calibration),
        simulated=True,
    )
    return rig, camera.close


def build_hardware_probe(calib_dir: Path, camera_source: str | None) -> tuple[ProbeRig, Callable[[], None]]:
    """The real adapters (hardware.py's builders), with a camera that fails to open kept as a failing row."""
    from swarmplay_rt.adapters.hardware import (
        HardwarePorts,
        build_camera,
        build_mocap,
        build_radio,
        load_rig_files,
    )
    from swarmplay_rt.errors import InputError
    from swarmplay_rt.rt.clock import WallClock

    drones, arena = load_rig_files(calib_dir)
    source: str | int | None = camera_source
    if isinstance(source, str) and source.isdigit():
        source = int(source)
    reader, problem = None, ""
    try:
        reader = _reader(_camera_calibration(calib_dir, sim=False))
    except InputError as exc:
        problem = str(exc)
    import cv2

    # OpenCV prints its backends' warnings while probing a missing camera; the row says why instead.
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    clock = WallClock()
    camera, camera_problem = None, ""
    try:
        camera = build_camera(calib_dir, clock, source)
    except InputError as exc:  # no camera attached is a finding of the check, not a bad file
        if "camera.toml" in str(exc):
            raise
        camera_problem = str(exc)
    except Exception as exc:
        camera_problem = f"{type(exc).__name__}: {exc}"
    ports = HardwarePorts(radio=None, mocap=None, camera=camera, drones=drones, arena=arena)
    try:
        ports.mocap = build_mocap(drones, arena, clock)
        ports.radio = build_radio(drones, clock)
    except BaseException:
        ports.close()
        raise
    rig = ProbeRig(
        clock=clock,
        radio=ports.radio,
        mocap=ports.mocap,
        camera=camera,
        drones=drones,
        reader=reader,
        reader_problem=problem,
        camera_problem=camera_problem,
    )
    return rig, ports.close


def _camera_calibration(calib_dir: Path, *, sim: bool) -> Any:
    from swarmplay_rt.vision.calibration import load_calibration

    path = calib_dir / "camera.toml"
    if sim and not path.is_file():
        from swarmplay_rt.vision.camera_model import default_sim_calibration

        return default_sim_calibration()
    return load_calibration(path)


def _reader(calibration: Any) -> Any:
    from swarmplay_rt.vision.reader import BoardReader

    return BoardReader(calibration)
