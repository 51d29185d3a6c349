"""The real rig (`swarmplay kiosk`): the cflib radio, the motion capture and the webcam on the wall clock,
wired from the calib files like the simulated rig (without the simulated person)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from swarmplay_rt.app.options import SimOptions
from swarmplay_rt.app.rig import Rig, SessionHook, assemble
from swarmplay_rt.ports import CuePort, RecordsPort
from swarmplay_rt.rt.loop import Stage


def _utc_stamp() -> dict[str, Any]:
    """When a game on the real rig was recorded (UTC). Simulated records never carry this."""
    import datetime

    return {"recorded_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}


def build_hardware_rig(
    options: SimOptions,
    calib_dir: Path,
    *,
    camera_source: str | int | None = None,
    records: RecordsPort | None = None,
    extra_cues: Sequence[CuePort] = (),
    on_event: SessionHook | None = None,
    extra_stages: Sequence[Stage] = (),
    clock: Any = None,
) -> Rig:
    """The real rig (cflib radio, motion capture, webcam) on the wall clock. `rig.hardware.close()`
    must be called at the end (the kiosk does).

    clock: a WallClock made before the rig (for resilient records); None: one is made.
    extra_cues, on_event, extra_stages: attached to the built rig (`Rig.attach`).
    """
    from swarmplay_rt.adapters.board_worker import BoardReadWorker
    from swarmplay_rt.adapters.hardware import build_hardware_ports
    from swarmplay_rt.rt.clock import WallClock
    from swarmplay_rt.vision.calibration import load_calibration
    from swarmplay_rt.vision.reader import reader_for

    clock = clock if clock is not None else WallClock()
    calibration = load_calibration(Path(calib_dir) / "camera.toml")
    ports = build_hardware_ports(Path(calib_dir), clock, camera_source=camera_source)
    assert ports.camera is not None  # build_hardware_ports raises when the camera does not open
    try:
        if ports.n_drones != options.n_drones:
            options = replace(options, n_drones=ports.n_drones)
        reader = reader_for(calibration, Path(calib_dir) / "camera.toml")
        rig = assemble(
            options,
            clock=clock,
            arena=ports.arena,
            mocap=ports.mocap,
            radio=ports.radio,
            camera=ports.camera,
            reader=reader,
            records=records,
            record_extra={"clock": "wall"},
            record_stamp=_utc_stamp,
            # the reading is picked up in the first tick after it is done, never waited for
            reads=BoardReadWorker(reader) if options.board_reads == "worker" else None,
        )
        rig.attach(cues=extra_cues, on_event=on_event, stages=extra_stages)
    except BaseException:
        ports.close()
        raise
    rig.hardware = ports
    return rig
