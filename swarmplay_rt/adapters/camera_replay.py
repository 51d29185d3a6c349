"""Replay recorded board images as a camera (CameraPort): a folder of images or a video file.

Each `request()` steps to the next recorded frame (in file-name order for a folder), stamps it
with the loop's clock and makes it the `latest()`; a file that cannot be decoded becomes a
blank frame (the reader reports it unreadable) and `error` says which. Replay is for offline
runs and tests, so the frame is decoded right in `request()`; at the end it starts again
(`loop=True`) or delivers nothing more (`finished`).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from swarmplay_rt.errors import InputError
from swarmplay_rt.ports import CameraFrame, Clock

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp"}


class ReplayCamera:
    def __init__(self, source: str | Path, clock: Clock, *, loop: bool = True) -> None:
        self.source = Path(source)
        self._clock = clock
        self._loop = loop
        self._files: list[Path] = []
        self._cap: cv2.VideoCapture | None = None
        if self.source.is_dir():
            self._files = sorted(p for p in self.source.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            if not self._files:
                raise InputError(
                    f"no images ({', '.join(sorted(IMAGE_SUFFIXES))}) in the folder", source=str(source)
                )
        elif self.source.is_file():
            self._cap = cv2.VideoCapture(str(self.source))
            if not self._cap.isOpened():
                raise InputError("not a video file OpenCV can open", source=str(source))
        else:
            raise InputError(
                "replay source not found (give a folder of images or a video file)", source=str(source)
            )
        self._index = 0
        self._seq = 0
        self._latest: CameraFrame | None = None
        self.finished = False
        self.current_name: str | None = None
        self.error: str | None = None  # the last frame that could not be decoded

    def _next_image(self) -> np.ndarray | None:
        if self._cap is not None:
            ok, image = self._cap.read()
            if not ok and self._loop and self._seq > 0:
                self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
                ok, image = self._cap.read()
            self.current_name = f"{self.source.name}#{self._index}"
            self._index += 1
            return image if ok else None
        if self._index >= len(self._files):
            if not self._loop:
                return None
            self._index = 0
        path = self._files[self._index]
        self._index += 1
        self.current_name = path.name
        decoded: np.ndarray | None
        try:
            decoded = cv2.imdecode(np.fromfile(str(path), dtype=np.uint8), cv2.IMREAD_COLOR)
        except (OSError, cv2.error):
            decoded = None
        if decoded is None:  # a broken file is a garbage frame: the reader says so, nothing raises
            self.error = f"{path.name}: not an image OpenCV can decode"
            return np.zeros((16, 16, 3), np.uint8)
        return decoded

    def request(self) -> None:
        if self.finished:
            return
        image = self._next_image()
        if image is None:
            self.finished = True
            self._latest = None
            return
        self._seq += 1
        self._latest = CameraFrame(timestamp_ns=self._clock.now_ns(), seq=self._seq, image=image)

    def latest(self) -> CameraFrame | None:
        return self._latest

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
        self._latest = None
        self.finished = True
