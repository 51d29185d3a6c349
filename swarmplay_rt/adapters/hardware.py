"""Wiring of the real rig: the cflib radio, the motion capture and the webcam, from the calib files.

    ports = build_hardware_ports(Path("calib"), WallClock())
    try:
        ... ports.radio, ports.mocap, ports.camera drive the same loop the simulation drives ...
    finally:
        ports.close()

Reads calib/drones.toml (roster, radio, mocap), calib/arena.toml (one pad per drone; the "mock"
mocap type puts each drone's body on its pad) and the optional [device] table of calib/camera.toml
(the webcam's source and settings; the rest of that file is the vision calibration). Bad files
raise InputError before anything is opened. Nothing here blocks: the adapters connect on their
own threads, and the preflight check (`swarmplay check`) or the loop itself sees when they are
ready.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarmplay_rt.drones import DronesConfig, load_drones
from swarmplay_rt.errors import InputError
from swarmplay_rt.ports import CameraPort, Clock

logger = logging.getLogger(__name__)

DRONES_FILE = "drones.toml"
ARENA_FILE = "arena.toml"
CAMERA_FILE = "camera.toml"


@dataclass
class HardwarePorts:
    """The real adapters, all started. `close()` stops them (drones' links last)."""

    radio: Any  # swarmplay_rt.adapters.cflib_radio.CflibRadio (a RadioPort)
    mocap: Any  # swarmplay_rt.adapters.mocap_motioncapture.MotionCaptureMocap (a MocapPort)
    camera: CameraPort | None  # None only in `swarmplay check`, where a missing camera is a finding
    drones: DronesConfig
    arena: Any = None  # swarmplay_rt.arena.Arena
    _closed: bool = field(default=False, repr=False)

    @property
    def n_drones(self) -> int:
        return len(self.drones)

    def ready(self) -> bool:
        """Every drone's link is set up (tables loaded) and the mocap is connected. Never blocks."""
        radio_ready = self.radio is not None and all(self.radio.is_ready(i) for i in range(self.n_drones))
        return radio_ready and self.mocap is not None and bool(self.mocap.connected)

    def drain_messages(self) -> list[str]:
        """The radio's and the mocap's operator messages since the last call (bounded queues)."""
        out: list[str] = []
        for port in (self.radio, self.mocap):
            if port is not None:
                out.extend(port.drain_messages())
        return out

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for name in ("camera", "mocap", "radio"):
            port = getattr(self, name)
            if port is None:
                continue
            try:
                port.close()
            except Exception:  # closing one device must not leave the others open
                logger.exception("closing the %s failed", name)


def load_rig_files(calib_dir: Path) -> tuple[DronesConfig, Any]:
    """drones.toml and arena.toml, checked against each other (one pad per drone)."""
    from swarmplay_rt.arena import load_arena

    drones = load_drones(Path(calib_dir) / DRONES_FILE)
    arena = load_arena(Path(calib_dir) / ARENA_FILE)
    if len(drones) > arena.n_pads:
        raise InputError(
            f"{len(drones)} drones but only {arena.n_pads} pads in {Path(calib_dir) / ARENA_FILE}; "
            "add pads or remove drones",
            source=drones.source,
        )
    return drones, arena


def build_radio(drones: DronesConfig, clock: Clock) -> Any:
    from swarmplay_rt.adapters.cflib_radio import CflibRadio

    # cflib logs every failed connection attempt with a traceback; the adapter reports the reason
    # itself (stats, messages), so keep cflib's own records off the operator's terminal.
    cflib_logger = logging.getLogger("cflib")
    if not cflib_logger.handlers:
        cflib_logger.addHandler(logging.NullHandler())
    r = drones.radio
    return CflibRadio(
        drones.uris,
        clock,
        send_rate_hz=r.send_rate_hz,
        link_timeout_ns=int(r.link_timeout_ms * 1_000_000),
        connect_timeout_s=r.connect_timeout_s,
        reconnect_interval_s=r.reconnect_interval_s,
        submit_timeout_s=r.submit_timeout_ms / 1000.0,
        battery_log_period_ms=r.battery_log_period_ms,
        toc_cache_dir=r.toc_cache_dir,
    )


def build_mocap(drones: DronesConfig, arena: Any, clock: Clock) -> Any:
    from swarmplay_rt.adapters.mocap_motioncapture import MotionCaptureMocap, mock_rigid_bodies

    m = drones.mocap
    options = dict(m.options)
    if m.type == "mock" and "rigid_bodies" not in options:
        # A dry run without a mocap system: every drone sits still on its pad.
        rest_z = float(arena.rest_offset_m)
        options["rigid_bodies"] = mock_rigid_bodies(
            {
                d.rigid_body: (float(p[0]), float(p[1]), float(p[2]) + rest_z)
                for d, p in zip(drones.drones, arena.pads_m, strict=False)
            }
        )
        # The mock sleeps a whole period per frame on top of its own work: ask for more than expected.
        options.setdefault("frequency", str(round(1.25 * m.expected_rate_hz)))
    return MotionCaptureMocap(
        drones.rigid_bodies,
        clock,
        kind=m.type,
        host="" if m.type == "mock" else m.host,
        options=options,
        connect_timeout_s=m.connect_timeout_s,
        latency_ns=int(m.latency_ms * 1_000_000),
    )


def camera_device_settings(calib_dir: Path) -> tuple[str | int, Any]:
    """The webcam's source and CameraSettings: the optional [device] table of calib/camera.toml.

    [device] keys: source (index or path, default 0), width/height (default: the calibrated
    [image] size, so frames match the calibration), fps (default 30), mjpg (default true),
    exposure and focus (manual values; absent: automatic).
    """
    import tomllib

    from swarmplay_rt.adapters.camera_cv import CameraSettings

    path = Path(calib_dir) / CAMERA_FILE
    source_text = str(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(
            "camera calibration not found; run `swarmplay calibrate-camera`", source=source_text
        ) from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"cannot be read ({exc})", source=source_text) from None
    image = data.get("image", {}) if isinstance(data.get("image"), dict) else {}
    device = data.get("device", {})
    if not isinstance(device, dict):
        raise InputError("[device] must be a table", source=source_text)
    unknown = sorted(set(device) - {"source", "width", "height", "fps", "mjpg", "exposure", "focus"})
    if unknown:
        raise InputError(f"[device]: unknown setting {', '.join(unknown)}", source=source_text)
    source = device.get("source", 0)
    if isinstance(source, bool) or not isinstance(source, int | str):
        raise InputError("[device] source must be a device index or a path", source=source_text)

    def number(key: str, default: float | None) -> Any:
        value = device.get(key, default)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float) or value < 0):
            raise InputError(f"[device] {key} must be a positive number, found {value!r}", source=source_text)
        return value

    mjpg = device.get("mjpg", True)
    if not isinstance(mjpg, bool):
        raise InputError("[device] mjpg must be true or false", source=source_text)
    width, height = number("width", image.get("width")), number("height", image.get("height"))
    settings = CameraSettings(
        width=None if width is None else int(width),
        height=None if height is None else int(height),
        fps=number("fps", 30.0),
        mjpg=mjpg,
        exposure=number("exposure", None),
        focus=number("focus", None),
    )
    return source, settings


def build_camera(calib_dir: Path, clock: Clock, camera_source: str | int | None = None) -> CameraPort:
    """The webcam (swarmplay_rt.adapters.camera_cv.OpenCvCamera) with calib/camera.toml's device settings.

    Raises InputError when the camera cannot be opened (camera_cv's message says why).
    """
    from swarmplay_rt.adapters.camera_cv import OpenCvCamera

    source, settings = camera_device_settings(calib_dir)
    if camera_source is not None:
        source = camera_source
    return OpenCvCamera(source, clock, settings)


def build_hardware_ports(
    calib_dir: Path, clock: Clock, *, camera_source: str | int | None = None
) -> HardwarePorts:
    """The real radio, mocap and camera adapters from the calib files, started.

    camera_source: a device index, a device path or a video file instead of the camera.toml device.
    Raises InputError for a bad calib file (nothing is left open then).
    """
    calib_dir = Path(calib_dir)
    drones, arena = load_rig_files(calib_dir)
    opened: list[Any] = []
    try:
        camera = build_camera(calib_dir, clock, camera_source)
        opened.append(camera)
        mocap = build_mocap(drones, arena, clock)
        opened.append(mocap)
        radio = build_radio(drones, clock)
        opened.append(radio)
    except BaseException:
        for port in reversed(opened):
            try:
                port.close()
            except Exception:
                logger.exception("closing after a failed start")
        raise
    return HardwarePorts(radio=radio, mocap=mocap, camera=camera, drones=drones, arena=arena)
