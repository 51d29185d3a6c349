"""`swarmplay record-camera --out DIR`: save timestamped frames from the ceiling camera."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from swarmplay_rt.errors import InputError

NAME = "record-camera"
HELP = "save timestamped frames from the camera (during play) into a directory, for labelling"
ORDER = 62


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", type=Path, required=True, help="directory for frame_<t_ns>.png and frames.jsonl"
    )
    parser.add_argument(
        "--source",
        default="0",
        help="camera: device index, /dev/videoN, video file or image pattern (default 0)",
    )
    parser.add_argument("--every-s", type=float, default=1.0, help="seconds between saved frames (default 1)")
    parser.add_argument(
        "--frames", type=int, default=0, help="stop after this many frames (default: until Ctrl-C)"
    )
    parser.add_argument("--width", type=int, help="ask the camera for this width")
    parser.add_argument("--height", type=int, help="ask the camera for this height")
    parser.add_argument("--json", action="store_true", help="print a summary as one JSON line")


def run(args: argparse.Namespace) -> int:
    from swarmplay_rt.adapters.camera_cv import CameraSettings, OpenCvCamera
    from swarmplay_rt.rt.clock import WallClock
    from swarmplay_rt.vision.recording import save_frame

    if not args.every_s > 0:
        raise InputError(f"--every-s must be a positive number of seconds, got {args.every_s}")
    if args.frames < 0:
        raise InputError(f"--frames must be 0 (no limit) or more, got {args.frames}")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot make the output directory ({exc})", source=str(args.out)) from None
    clock = WallClock()
    source = int(args.source) if str(args.source).isdigit() else str(args.source)
    camera = OpenCvCamera(source, clock, CameraSettings(width=args.width, height=args.height), loop=False)
    saved = 0
    last_seq = -1
    try:
        next_due = time.monotonic()
        idle_since = time.monotonic()
        while args.frames == 0 or saved < args.frames:
            camera.request()
            frame = None
            while frame is None:
                frame = camera.latest()
                if frame is None:
                    if time.monotonic() - idle_since > 5.0:  # a file that ended, or a camera gone
                        break
                    time.sleep(0.005)
            if frame is None:
                break
            idle_since = time.monotonic()
            if frame.seq != last_seq:
                save_frame(args.out, frame.image, frame.timestamp_ns, frame.seq)
                saved += 1
                last_seq = frame.seq
            next_due += args.every_s
            time.sleep(max(0.0, next_due - time.monotonic()))
    except KeyboardInterrupt:
        pass
    finally:
        camera.close()
    summary = {"out": str(args.out), "frames": saved}
    print(json.dumps(summary) if args.json else f"saved {saved} frames in {args.out}")
    return 0
