"""The real ceiling camera on `cv2.VideoCapture` (CameraPort).

A device index (`0`), a device path (`/dev/video0`), a video file, an image-sequence pattern
(`frames/img_%04d.png`) or a stream URL. Settings are applied when the camera opens, read back
and reported (`settings_report`), because webcams quietly ignore what they do not support:
- MJPG, which a C920 needs for 720p/1080p at 30 FPS over USB 2;
- resolution and frame rate;
- fixed exposure: with V4L2, `CAP_PROP_AUTO_EXPOSURE` takes the raw V4L2 value, 1 manual and
  3 auto (not OpenCV's 0.25 / 0.75 of other backends), then `CAP_PROP_EXPOSURE` in V4L2 units
  (100 us steps on a C920);
- fixed focus: autofocus off, then `CAP_PROP_FOCUS` (0..255 on a C920).
A grabbing thread reads frames continuously and keeps only the latest one, so the V4L2 queue
never holds stale frames and the tick loop never blocks: `request()` only notes the sequence
number, `latest()` returns the newest frame grabbed after it (or None). Files are paced at their
frame rate and loop, so a recorded session replays like a live camera.
"""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.ports import CameraFrame, Clock

V4L2_EXPOSURE_MANUAL = 1
V4L2_EXPOSURE_AUTO = 3


@dataclass(frozen=True)
class CameraSettings:
    """What to ask the camera for; None leaves a setting as the device has it."""

    width: int | None = None
    height: int | None = None
    fps: float | None = None
    mjpg: bool = True
    exposure: float | None = None  # manual exposure (V4L2 units); None: leave auto exposure on
    focus: float | None = None  # manual focus; None: leave autofocus as it is
    buffer_size: int | None = 1


def _is_live(source: int | str) -> bool:
    if isinstance(source, int):
        return True
    return source.startswith("/dev/") or "://" in source


def _fourcc_text(value: float) -> str:
    code = int(value)
    return "".join(chr((code >> (8 * i)) & 0xFF) for i in range(4)).strip("\x00") or "?"


class OpenCvCamera:
    """CameraPort over cv2.VideoCapture with a latest-frame-only grabbing thread.

    source: device index, device path, file, image-sequence pattern or URL.
    clock: stamps each frame when it is grabbed (the loop's clock).
    backend: a cv2.CAP_* API preference; default V4L2 for devices on Linux, else any.
    loop: for files, start again at the end (default True); live sources never end.
    Raises InputError when the source cannot be opened.
    """

    def __init__(
        self,
        source: int | str,
        clock: Clock,
        settings: CameraSettings | None = None,
        *,
        backend: int | None = None,
        loop: bool = True,
    ) -> None:
        if isinstance(source, str) and source.isdigit():
            source = int(source)
        self.source = source
        self.settings = settings or CameraSettings()
        self._clock = clock
        self._live = _is_live(source)
        self._loop = loop
        if backend is None:
            device = isinstance(source, int) or source.startswith("/dev/")
            backend = cv2.CAP_V4L2 if device and sys.platform.startswith("linux") else cv2.CAP_ANY
        if not self._live and "%" not in str(source) and not Path(str(source)).exists():
            raise InputError(
                f"camera source {source!r} does not exist (a device index, /dev/videoN, a file or a URL)"
            )
        cap = cv2.VideoCapture(source, backend)
        if not cap.isOpened() and backend != cv2.CAP_ANY:
            cap = cv2.VideoCapture(source, cv2.CAP_ANY)
        if not cap.isOpened():
            raise InputError(
                f"cannot open camera {source!r}: no such device or file, no permission (video group?), "
                "busy in another program, or a format OpenCV cannot decode"
            )
        self._cap = cap
        self.backend_name = cap.getBackendName()
        self.settings_report = self._apply_settings()
        self._frame_period_s = 0.0
        if not self._live:
            fps = cap.get(cv2.CAP_PROP_FPS)
            self._frame_period_s = 1.0 / fps if fps and 1.0 <= fps <= 240.0 else 1.0 / 30.0
        self._lock = threading.Lock()
        self._latest: CameraFrame | None = None
        self._seq = 0
        self._requested_seq = 0
        self._failures = 0
        self.error: str | None = None
        self.ended = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._grab_loop, name=f"camera-{source}", daemon=True)
        self._thread.start()

    # -- settings -----------------------------------------------------------------------------

    def _apply_settings(self) -> dict[str, dict[str, Any]]:
        """Apply the requested settings in the order V4L2 needs, read each back, say what held."""
        cap, s = self._cap, self.settings
        wanted: list[tuple[str, int, float]] = []
        if s.mjpg:
            wanted.append(("fourcc", cv2.CAP_PROP_FOURCC, float(cv2.VideoWriter.fourcc(*"MJPG"))))
        if s.width is not None:
            wanted.append(("width", cv2.CAP_PROP_FRAME_WIDTH, float(s.width)))
        if s.height is not None:
            wanted.append(("height", cv2.CAP_PROP_FRAME_HEIGHT, float(s.height)))
        if s.fps is not None:
            wanted.append(("fps", cv2.CAP_PROP_FPS, float(s.fps)))
        if s.buffer_size is not None:
            wanted.append(("buffer_size", cv2.CAP_PROP_BUFFERSIZE, float(s.buffer_size)))
        if s.exposure is not None:
            wanted.append(("auto_exposure", cv2.CAP_PROP_AUTO_EXPOSURE, float(V4L2_EXPOSURE_MANUAL)))
            wanted.append(("exposure", cv2.CAP_PROP_EXPOSURE, float(s.exposure)))
        if s.focus is not None:
            wanted.append(("autofocus", cv2.CAP_PROP_AUTOFOCUS, 0.0))
            wanted.append(("focus", cv2.CAP_PROP_FOCUS, float(s.focus)))
        report: dict[str, dict[str, Any]] = {}
        for name, prop, value in wanted:
            accepted = bool(cap.set(prop, value)) if self._live else False
            actual = cap.get(prop)
            held = abs(actual - value) < 1e-3 * max(1.0, abs(value))
            entry: dict[str, Any] = {"requested": value, "actual": actual, "accepted": accepted, "held": held}
            if name == "fourcc":
                entry["requested"], entry["actual"] = "MJPG", _fourcc_text(actual)
            report[name] = entry
        for name, prop in (("width", cv2.CAP_PROP_FRAME_WIDTH), ("height", cv2.CAP_PROP_FRAME_HEIGHT)):
            report.setdefault(
                name, {"requested": None, "actual": cap.get(prop), "accepted": None, "held": None}
            )
        return report

    def describe_settings(self) -> str:
        """One line per setting: requested, what the device reports now, whether it held."""
        lines = [f"camera {self.source!r} via {self.backend_name}"]
        for name, e in self.settings_report.items():
            state = "" if e["held"] is None else ("held" if e["held"] else "NOT held")
            lines.append(
                f"  {name}: requested {e['requested']}, device reports {e['actual']} {state}".rstrip()
            )
        return "\n".join(lines)

    # -- grabbing thread ----------------------------------------------------------------------

    def _grab_loop(self) -> None:
        next_due = time.monotonic()
        while not self._stop.is_set():
            try:
                ok, image = self._cap.read()
            except cv2.error as exc:  # a driver fault: count it like a missed frame, keep the thread
                ok, image = False, None
                self.error = f"camera {self.source!r}: {exc}"
            if not ok or image is None:
                if not self._live and self._loop and self._seq > 0:
                    self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
                    if self._failures > 2:  # cannot rewind (an image sequence, a pipe): stop here
                        self.ended = True
                        return
                    self._failures += 1
                    continue
                if not self._live:
                    self.ended = True
                    return
                self._failures += 1
                if self._failures >= 50:
                    self.error = f"camera {self.source!r} stopped delivering frames"
                self._stop.wait(0.02)
                continue
            self._failures = 0
            frame = CameraFrame(
                timestamp_ns=self._clock.now_ns(), seq=self._seq + 1, image=np.ascontiguousarray(image)
            )
            with self._lock:
                self._seq += 1
                self._latest = frame
            if self._frame_period_s:
                next_due += self._frame_period_s
                delay = next_due - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                else:
                    next_due = time.monotonic()

    # -- CameraPort ---------------------------------------------------------------------------

    def request(self) -> None:
        with self._lock:
            self._requested_seq = self._seq

    def latest(self) -> CameraFrame | None:
        with self._lock:
            frame = self._latest
            if frame is None or frame.seq <= self._requested_seq:
                return None
            return frame

    @property
    def frames_grabbed(self) -> int:
        return self._seq

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._cap.release()
