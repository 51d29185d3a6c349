"""The simulated ceiling camera: renders the board from the world's state when asked (CameraPort).

Frames are requested at turn boundaries only, so `request()` renders synchronously (a few
milliseconds at the default 640x480) and `latest()` hands that frame over. Seeded: the generator
passed in drives the noise and the hand's pose, so a run is reproducible.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from swarmplay_rt.ports import CameraFrame, Clock
from swarmplay_rt.vision.calibration import CameraCalibration
from swarmplay_rt.vision.camera_model import DEFAULT_SIM_SIZE, default_sim_calibration
from swarmplay_rt.vision.render import BoardRenderer, BoardScene, difficulty_named


class SimCamera:
    """CameraPort over `render_board`.

    scene_source: called at each request for the physical truth (cells, hand, card placements).
    calibration: the simulated camera's view (default: `default_sim_calibration(size)`, which is
    what calib/camera.toml holds at 640x480); the reader should use the same one.
    difficulty: "clean", "moderate" (default: light gradient, noise, mild JPEG) or "hard".
    """

    def __init__(
        self,
        scene_source: Callable[[], BoardScene],
        clock: Clock,
        rng: np.random.Generator,
        calibration: CameraCalibration | None = None,
        size: tuple[int, int] = DEFAULT_SIM_SIZE,
        *,
        difficulty: str = "moderate",
    ) -> None:
        difficulty_named(difficulty)
        self.calibration = calibration if calibration is not None else default_sim_calibration(size)
        self._renderer = BoardRenderer(self.calibration, size)
        self._scene_source = scene_source
        self._clock = clock
        self._rng = rng
        self._difficulty = difficulty
        self._seq = 0
        self._latest: CameraFrame | None = None
        self._closed = False

    def request(self) -> None:
        if self._closed:
            return
        t_ns = self._clock.now_ns()
        image = self._renderer.render(self._scene_source(), self._rng, self._difficulty)
        assert isinstance(image, np.ndarray)
        self._seq += 1
        self._latest = CameraFrame(timestamp_ns=t_ns, seq=self._seq, image=image)

    def latest(self) -> CameraFrame | None:
        return self._latest

    def close(self) -> None:
        self._closed = True
        self._latest = None
