"""`swarmplay check`: the preflight before an exhibition, one row per thing that must be ready.

Rows: every drone's radio link answers; every drone's battery (pm.vbat, resting) is at least the
`[battery] ready_v` of calib/drones.toml; the mocap delivers frames at its expected rate and sees
every drone's rigid body; the camera delivers a frame; the board reader finds the grid through the
camera calibration, with the board clear; the policy loads. A failing row says what to fix.

`--sim` runs the same checks against the simulated rig (SimRadio, SimMocap, SimCamera) on a
simulated clock (both rigs are built by swarmplay_rt.app.probe_rig). Every check has a timeout (on
the rig's clock, and a wall-clock guard), so the command always ends. Exit codes: 0 all ready,
1 something is not ready, 2 a bad input file (a broken calib file stops before any check; a broken
policy file is reported in its row).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from swarmplay_rt.app.probe_rig import ProbeRig
from swarmplay_rt.units import NS_PER_S

NAME = "check"
HELP = "preflight: radio links, batteries, mocap bodies, camera and board, policy (--sim: the simulated rig)"
ORDER = 90

DEFAULT_CALIB_DIR = Path(__file__).resolve().parent.parent.parent / "calib"
POLL_NS = 10_000_000
MOCAP_WINDOW_S = 1.0  # frames are counted over this long once the first has come
MIN_RATE_SHARE = 0.9  # of the expected mocap rate
MIN_SEEN_SHARE = 0.9  # of the frames in the window, per rigid body
CAMERA_RETRY_S = 0.5
MAX_DRIFT_SHARE = 0.015  # of the image width: the grid may sit this far from its calibrated place


@dataclass
class CheckRow:
    """One line of the report. fix: what to do when ok is False. bad_input: the failure is a broken file."""

    check: str
    item: str
    ok: bool
    detail: str
    fix: str = ""
    bad_input: bool = False


@dataclass(frozen=True)
class CheckTimeouts:
    """Seconds on the rig's clock each check may take (wall_guard_s bounds the whole run on the wall)."""

    radio_s: float = 12.0
    battery_s: float = 3.0
    mocap_s: float = 8.0
    camera_s: float = 5.0
    wall_guard_s: float = 60.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sim", action="store_true", help="check the simulated rig instead of the hardware")
    parser.add_argument(
        "--calib",
        metavar="DIR",
        type=Path,
        default=DEFAULT_CALIB_DIR,
        help="calibration folder (default: calib/)",
    )
    parser.add_argument(
        "--policy", metavar="FILE", help="policy file to load (default: the shipped policy.npz)"
    )
    parser.add_argument(
        "--camera", metavar="SOURCE", help="camera device index or path instead of camera.toml's"
    )
    parser.add_argument(
        "--timeout", metavar="S", type=float, help="seconds each check may take (default: per check)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated rig (--sim)")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.commands import _validate as valid
    from swarmplay_rt.errors import InputError

    valid.seed("--seed", args.seed)
    if args.timeout is not None and not 0 < args.timeout <= 600:  # NaN fails too
        raise InputError(f"--timeout must be between 0 and 600 seconds, not {args.timeout}")
    calib_dir = Path(args.calib)
    if not calib_dir.is_dir():
        raise InputError("calibration folder not found", source=str(calib_dir))
    from swarmplay_rt.app.probe_rig import build_hardware_probe, build_sim_probe

    rig, close = (
        build_sim_probe(calib_dir, seed=args.seed)
        if args.sim
        else build_hardware_probe(calib_dir, args.camera)
    )
    try:
        timeouts = timeouts_for(rig, args.timeout)
        rows = run_checks(rig, policy_path=args.policy, timeouts=timeouts)
    finally:
        close()
    rows += preflight_rows(calib_dir, args.policy, sim=args.sim)
    code = exit_code(rows)
    if args.json:
        print(json.dumps(report_dict(rows, mode="sim" if args.sim else "hardware", code=code)))
    else:
        sys.stdout.write(format_table(rows))
    return code


def timeouts_for(rig: ProbeRig, override_s: float | None) -> CheckTimeouts:
    if override_s is not None:
        return CheckTimeouts(
            radio_s=override_s,
            battery_s=override_s,
            mocap_s=override_s,
            camera_s=override_s,
            wall_guard_s=max(60.0, 4 * override_s),
        )
    radio = rig.drones.radio
    mocap = rig.drones.mocap
    return CheckTimeouts(
        radio_s=radio.connect_timeout_s + 2.0,
        mocap_s=mocap.connect_timeout_s + MOCAP_WINDOW_S + 2.0,
    )


# ---------------------------------------------------------------------------------------------
# The checks


def run_checks(rig: ProbeRig, *, policy_path: str | None, timeouts: CheckTimeouts) -> list[CheckRow]:
    """Watch the rig until every check has decided or timed out; one row per check."""
    clock = rig.clock
    n = len(rig.drones)
    start_ns = clock.now_ns()
    wall_end = time.monotonic() + timeouts.wall_guard_s
    radio_deadline = start_ns + _ns(timeouts.radio_s)
    mocap_deadline = start_ns + _ns(timeouts.mocap_s)
    camera_deadline = start_ns + _ns(timeouts.camera_s)

    link_seen_ns: list[int | None] = [None] * n
    battery_v: list[float | None] = [None] * n
    quality = [0.0] * n
    frames: dict[int, tuple[int, Any]] = {}  # seq -> (timestamp_ns, seen)
    first_frame_ns: int | None = None
    camera_frame = None
    last_request_ns = start_ns
    if rig.camera is not None:
        rig.camera.request()

    while True:
        now = clock.now_ns()
        status = rig.radio.link_status()
        for i in range(n):
            if link_seen_ns[i] is None and bool(status.link_ok[i]):
                link_seen_ns[i] = now
            if link_seen_ns[i] is not None and bool(status.link_ok[i]):
                quality[i] = float(status.link_quality[i])
                v = float(status.battery_v[i])
                if math.isfinite(v):
                    battery_v[i] = v
        frame = rig.mocap.latest()
        if (
            frame is not None
            and frame.seq not in frames
            and (first_frame_ns is None or now - first_frame_ns <= _ns(MOCAP_WINDOW_S))
        ):
            if first_frame_ns is None:
                first_frame_ns = now
            frames[frame.seq] = (int(frame.timestamp_ns), frame.seen.copy())
        if camera_frame is None and rig.camera is not None:
            camera_frame = rig.camera.latest()
            if camera_frame is None and now - last_request_ns >= _ns(CAMERA_RETRY_S):
                rig.camera.request()
                last_request_ns = now

        radio_done = all(
            battery_v[i] is not None
            or (link_seen_ns[i] is None and now >= radio_deadline)
            # The battery log starts only once the drone's tables are loaded (seconds on a first
            # connection without a cache): wait for it as long as for the link itself.
            or (
                link_seen_ns[i] is not None
                and now >= max(radio_deadline, link_seen_ns[i] + _ns(timeouts.battery_s))
            )
            for i in range(n)
        )
        mocap_done = (
            first_frame_ns is not None and now >= first_frame_ns + _ns(MOCAP_WINDOW_S)
        ) or now >= mocap_deadline
        camera_done = camera_frame is not None or rig.camera is None or now >= camera_deadline
        if (radio_done and mocap_done and camera_done) or time.monotonic() > wall_end:
            break
        clock.sleep_until(now + POLL_NS)

    rows = _radio_rows(rig, link_seen_ns, battery_v, quality)
    rows += _mocap_rows(rig, frames)
    rows += _camera_rows(rig, camera_frame)
    rows.append(_policy_row(policy_path))
    return rows


def _radio_rows(
    rig: ProbeRig, link_seen_ns: list[int | None], battery_v: list[float | None], quality: list[float]
) -> list[CheckRow]:
    from swarmplay_rt.adapters.cflib_radio import CflibRadio

    # Per-drone packet counts come from the cflib adapter; the simulated radio keeps none.
    stats = rig.radio.stats() if isinstance(rig.radio, CflibRadio) else None
    ready_v = rig.drones.battery.ready_v
    links, batteries = [], []
    for spec in rig.drones.drones:
        i = spec.index
        item = f"drone {spec.number}"
        if link_seen_ns[i] is not None:
            links.append(CheckRow("radio", item, True, f"{spec.uri} answers, link quality {quality[i]:.0%}"))
        else:
            why = stats[i].last_error if stats is not None else ""
            detail = f"{spec.uri}: no answer" + (f" ({why})" if why else "")
            links.append(
                CheckRow(
                    "radio",
                    item,
                    False,
                    detail,
                    f"switch drone {spec.number} on; check that a Crazyradio is plugged in "
                    "(lsusb: 1915:7777) with the udev rule installed, and that the URI in "
                    "calib/drones.toml matches the drone's channel and address (docs/HARDWARE.md, step 1)",
                )
            )
        v = battery_v[i]
        if v is None:
            batteries.append(
                CheckRow(
                    "battery",
                    item,
                    False,
                    "no reading" + ("" if link_seen_ns[i] is not None else " (no link)"),
                    "fix the radio link first"
                    if link_seen_ns[i] is None
                    else "the pm.vbat log did not arrive: update the drone's firmware",
                )
            )
        elif v < ready_v:
            batteries.append(
                CheckRow(
                    "battery",
                    item,
                    False,
                    f"{v:.2f} V, needs {ready_v:.2f} V",
                    f"put a charged battery in drone {spec.number} (or swap in a spare)",
                )
            )
        else:
            batteries.append(CheckRow("battery", item, True, f"{v:.2f} V (ready from {ready_v:.2f} V)"))
    return links + batteries


def _mocap_rows(rig: ProbeRig, frames: dict[int, tuple[int, Any]]) -> list[CheckRow]:
    import numpy as np

    config = rig.drones.mocap
    where = "simulated" if rig.simulated else config.type
    if not rig.simulated and config.type != "mock":
        where += f" at {config.host}"
    from swarmplay_rt.adapters.mocap_motioncapture import MotionCaptureMocap

    stats = rig.mocap.stats() if isinstance(rig.mocap, MotionCaptureMocap) else None
    rows: list[CheckRow] = []
    # The check samples the newest frame each poll and may skip some: count frames by their
    # sequence numbers, not by how many it happened to see.
    rate = 0.0
    if len(frames) >= 2:
        first, last = min(frames), max(frames)
        span_ns = frames[last][0] - frames[first][0]
        rate = (last - first) * 1e9 / span_ns if span_ns > 0 else 0.0
    expected = config.expected_rate_hz
    if not frames:
        why = "no frames"
        if stats is not None and not stats.connected:
            why += f" (not connected{': ' + stats.last_error if stats.last_error else ''})"
        elif stats is not None:
            why += " (connected, but nothing streams)"
        rows.append(
            CheckRow(
                "mocap",
                where,
                False,
                why,
                "start the mocap software and enable its data stream; check the host in calib/drones.toml "
                "[mocap] and that this PC is on the mocap network (docs/HARDWARE.md, step 2)",
            )
        )
    elif rate < MIN_RATE_SHARE * expected:
        rows.append(
            CheckRow(
                "mocap",
                where,
                False,
                f"{rate:.0f} frames/s, expected {expected:.0f}",
                "set the mocap system's frame rate (or expected_rate_hz in calib/drones.toml) and check the "
                "network is not saturated",
            )
        )
    else:
        rows.append(CheckRow("mocap", where, True, f"{rate:.0f} frames/s (expected {expected:.0f})"))

    seen = np.mean([s for _, s in frames.values()], axis=0) if frames else np.zeros(len(rig.drones))
    unknown = tuple(stats.unknown_bodies) if stats is not None else ()
    for spec in rig.drones.drones:
        share = float(seen[spec.index])
        item = f"{spec.rigid_body} (drone {spec.number})"
        if frames and share >= MIN_SEEN_SHARE:
            rows.append(CheckRow("rigid body", item, True, f"seen in {share:.0%} of frames"))
        else:
            hint = f"; the system streams {', '.join(unknown)}" if unknown else ""
            rows.append(
                CheckRow(
                    "rigid body",
                    item,
                    False,
                    f"seen in {share:.0%} of frames" if frames else "no frames",
                    f"put drone {spec.number} on its pad in view, clean its markers, enable the object "
                    f"{spec.rigid_body!r} in the mocap software (the name must match calib/drones.toml)"
                    f"{hint}",
                )
            )
    return rows


def _camera_rows(rig: ProbeRig, frame: Any) -> list[CheckRow]:
    if frame is None:
        return [
            CheckRow(
                "camera",
                "frame",
                False,
                f"cannot open: {rig.camera_problem}" if rig.camera is None else "no frame",
                "check the camera's USB cable and `v4l2-ctl --list-devices`, and the device in "
                "calib/camera.toml (docs/HARDWARE.md, step 3)",
            ),
            CheckRow("board", "grid", False, "no frame to look at", "fix the camera first"),
        ]
    image = frame.image
    size = f"{image.shape[1]}x{image.shape[0]}"
    rows = [CheckRow("camera", "frame", True, f"{size} frame")]
    if rig.reader is None:
        rows.append(
            CheckRow(
                "board",
                "grid",
                False,
                rig.reader_problem or "no camera calibration",
                "photograph the empty board and run "
                "`swarmplay calibrate-camera IMAGE --out calib/camera.toml`",
                bad_input=True,
            )
        )
        return rows
    reading = rig.reader.read(image)
    if reading.problem is not None:
        drift = camera_drift_px(rig.reader.calibration, image)
        moved = f"; the grid is {drift:.0f} px from its calibrated place" if drift is not None else ""
        rows.append(
            CheckRow(
                "board",
                "grid",
                False,
                f"not found: {reading.problem}{moved}",
                "check the camera has not moved and the board is lit and in view; if it moved, re-run "
                "`swarmplay calibrate-camera` (docs/HARDWARE.md, step 4)",
            )
        )
        return rows
    cells = [c.value for c in reading.cells]
    if reading.hand_over_board:
        rows.append(
            CheckRow("board", "grid", False, "something covers the board", "clear the board and step back")
        )
    elif any(c != "empty" for c in cells):
        listing = ", ".join(f"{k + 1} {c}" for k, c in enumerate(cells) if c != "empty")
        rows.append(
            CheckRow(
                "board",
                "grid",
                False,
                f"grid found, but not clear: cell {listing}",
                "remove the O cards and drones from the board before the first game",
            )
        )
    else:
        drift = camera_drift_px(rig.reader.calibration, image)
        limit = MAX_DRIFT_SHARE * image.shape[1]
        if drift is not None and drift > limit:
            rows.append(
                CheckRow(
                    "board",
                    "grid",
                    False,
                    f"grid found {drift:.0f} px away from where calib/camera.toml puts it",
                    "the camera (or the board) has moved: put it back, or photograph the empty board and "
                    "re-run `swarmplay calibrate-camera` (docs/HARDWARE.md, step 4)",
                )
            )
        else:
            where = f", within {drift:.1f} px of the calibration" if drift is not None else ""
            rows.append(CheckRow("board", "grid", True, f"grid found, all nine cells empty{where}"))
    return rows


def camera_drift_px(calibration: Any, image: Any) -> float | None:
    """How far (pixels, worst corner) the grid found in `image` lies from the calibrated grid; None
    when the grid finder cannot find it on its own."""
    import numpy as np

    from swarmplay_rt.errors import InputError
    from swarmplay_rt.vision.find_board import find_board

    size = (int(image.shape[1]), int(image.shape[0]))
    expected = calibration if tuple(calibration.image_size) == size else calibration.scaled_to(size)
    try:
        found = find_board(image, grid_size_m=tuple(expected.grid_size_m), lens=expected.lens)
    except InputError:
        return None
    corners = np.asarray(found.calibration.corners_px, dtype=float)
    reference = np.asarray(expected.corners_px, dtype=float)
    # The finder numbers the corners from the image's top-left; compare under every rotation.
    return float(min(np.linalg.norm(np.roll(corners, k, axis=0) - reference, axis=1).max() for k in range(4)))


def preflight_rows(calib_dir: Path, policy_path: str | None, *, sim: bool) -> list[CheckRow]:
    """The preflight findings (app/preflight.py) over the files this check loaded, as rows."""
    from swarmplay_rt.adapters.hardware import load_rig_files
    from swarmplay_rt.app.preflight import preflight
    from swarmplay_rt.errors import InputError
    from swarmplay_rt.strategy.policy import load_policy

    drones, arena = load_rig_files(calib_dir)
    try:
        policy = load_policy(policy_path)
    except InputError:
        policy = None  # the policy row already says why
    camera_file = calib_dir / "camera.toml"
    if camera_file.is_file() or not sim:
        from swarmplay_rt.vision.calibration import load_calibration

        camera = load_calibration(camera_file)
    else:
        from swarmplay_rt.vision.camera_model import default_sim_calibration

        camera = default_sim_calibration()
    findings = preflight(arena, drones, camera, policy)
    return [CheckRow(f.check, f.item, f.ok, f.detail, f.fix) for f in findings]


def _policy_row(policy_path: str | None) -> CheckRow:
    from swarmplay_rt.errors import InputError
    from swarmplay_rt.strategy.policy import load_policy
    from swarmplay_rt.strategy.recipe import REGENERATE_COMMAND

    try:
        policy = load_policy(policy_path)
    except InputError as exc:
        return CheckRow(
            "policy",
            str(policy_path or "policy.npz"),
            False,
            str(exc),
            f"regenerate the shipped table: `{REGENERATE_COMMAND}`",
            bad_input=True,
        )
    meta = policy.metadata
    return CheckRow(
        "policy",
        Path(policy.source).name,
        True,
        f"{meta.get('algorithm', '?')}, {int(meta.get('episodes', 0))} episodes",
    )


# ---------------------------------------------------------------------------------------------
# Reporting


def exit_code(rows: list[CheckRow]) -> int:
    if any(r.bad_input for r in rows):
        return 2
    return 0 if all(r.ok for r in rows) else 1


def report_dict(rows: list[CheckRow], *, mode: str, code: int) -> dict[str, Any]:
    return {
        "ready": all(r.ok for r in rows),
        "mode": mode,
        "exit_code": code,
        "passed": sum(r.ok for r in rows),
        "failed": sum(not r.ok for r in rows),
        "checks": [asdict(r) for r in rows],
    }


def format_table(rows: list[CheckRow]) -> str:
    widths = [max(len(getattr(r, f)) for r in rows) for f in ("check", "item")]
    lines = [f"{'':4}  {'CHECK':<{widths[0]}}  {'ITEM':<{widths[1]}}  DETAIL"]
    for r in rows:
        mark = " ok " if r.ok else "FAIL"
        lines.append(f"{mark}  {r.check:<{widths[0]}}  {r.item:<{widths[1]}}  {r.detail}")
        if not r.ok and r.fix:
            lines.append(f"{'':4}  {'':<{widths[0]}}  fix: {r.fix}")
    failed = sum(not r.ok for r in rows)
    if failed:
        lines.append(f"NOT READY: {failed} of {len(rows)} checks fail")
    else:
        lines.append(f"READY: all {len(rows)} checks pass")
    return "\n".join(lines) + "\n"


def _ns(seconds: float) -> int:
    return round(seconds * NS_PER_S)
