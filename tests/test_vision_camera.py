"""Camera adapters for real: cv2.VideoCapture on a video written here and on an image sequence,
replay of a folder and a video, and the simulated camera read back by the board reader."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmplay_rt.adapters.camera_cv import CameraSettings, OpenCvCamera
from swarmplay_rt.adapters.camera_replay import ReplayCamera
from swarmplay_rt.adapters.camera_sim import SimCamera
from swarmplay_rt.errors import InputError
from swarmplay_rt.rt.clock import SimClock, WallClock
from swarmplay_rt.vision.camera_model import default_sim_calibration
from swarmplay_rt.vision.reader import BoardReader, CellState
from swarmplay_rt.vision.render import BoardScene

LEVELS = [20 * i + 10 for i in range(12)]


def frame_with_level(level: int) -> np.ndarray:
    image = np.full((120, 160, 3), level, np.uint8)
    cv2.putText(image, str(level), (10, 80), cv2.FONT_HERSHEY_SIMPLEX, 1.5, (255, 255, 255), 2)
    return image


@pytest.fixture(scope="module")
def video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("camera") / "board.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 60.0, (160, 120))
    assert writer.isOpened()
    for level in LEVELS:
        writer.write(frame_with_level(level))
    writer.release()
    return path


def wait_for_frame(camera, timeout_s: float = 5.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        frame = camera.latest()
        if frame is not None:
            return frame
        time.sleep(0.005)
    raise AssertionError("no frame arrived")


def nearest_level(image: np.ndarray) -> int:
    background = float(np.median(image))
    return min(LEVELS, key=lambda v: abs(v - background))


def test_video_file_through_videocapture_gives_fresh_frames_after_each_request(video: Path) -> None:
    camera = OpenCvCamera(str(video), WallClock(), CameraSettings(width=160, height=120))
    try:
        first = wait_for_frame(camera)
        assert first.image.shape == (120, 160, 3) and first.image.dtype == np.uint8
        assert nearest_level(first.image) in LEVELS
        camera.request()
        assert camera.latest() is None or camera.latest().seq > first.seq  # nothing stale after a request
        second = wait_for_frame(camera)
        assert second.seq > first.seq and second.timestamp_ns >= first.timestamp_ns
        assert "width" in camera.settings_report and camera.settings_report["width"]["actual"] == 160
        assert "fourcc" in camera.describe_settings()
    finally:
        camera.close()
    assert not camera._thread.is_alive()


def test_the_file_loops_so_frames_keep_coming(video: Path) -> None:
    camera = OpenCvCamera(str(video), WallClock(), loop=True)
    try:
        deadline = time.monotonic() + 5.0
        while camera.frames_grabbed <= len(LEVELS) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert camera.frames_grabbed > len(LEVELS)
    finally:
        camera.close()


def test_image_sequence_pattern(tmp_path: Path) -> None:
    for i, level in enumerate(LEVELS[:4]):
        cv2.imwrite(str(tmp_path / f"img_{i:03d}.png"), frame_with_level(level))
    camera = OpenCvCamera(str(tmp_path / "img_%03d.png"), WallClock(), loop=False)
    try:
        frame = wait_for_frame(camera)
        assert nearest_level(frame.image) in LEVELS[:4]
    finally:
        camera.close()


def test_a_camera_that_cannot_open_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        OpenCvCamera(str(tmp_path / "absent.avi"), WallClock())
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"not a video at all" * 10)
    with pytest.raises(InputError, match="cannot open camera"):
        OpenCvCamera(str(junk), WallClock())


def test_replay_folder_in_name_order_and_looping(tmp_path: Path) -> None:
    for i, level in enumerate(LEVELS[:3]):
        cv2.imwrite(str(tmp_path / f"frame_{i}.png"), frame_with_level(level))
    clock = SimClock(start_ns=5)
    camera = ReplayCamera(tmp_path, clock, loop=True)
    seen = []
    for _ in range(4):
        camera.request()
        frame = camera.latest()
        assert frame is not None and frame.timestamp_ns == 5
        seen.append(nearest_level(frame.image))
    assert seen == [*LEVELS[:3], LEVELS[0]]
    once = ReplayCamera(tmp_path, clock, loop=False)
    for _ in range(3):
        once.request()
    once.request()
    assert once.latest() is None and once.finished


def test_replay_video_and_bad_sources(video: Path, tmp_path: Path) -> None:
    camera = ReplayCamera(video, SimClock())
    camera.request()
    frame = camera.latest()
    assert frame is not None and nearest_level(frame.image) == LEVELS[0]
    camera.close()
    with pytest.raises(InputError, match="no images"):
        ReplayCamera(tmp_path, SimClock())
    with pytest.raises(InputError, match="not found"):
        ReplayCamera(tmp_path / "absent", SimClock())


def test_sim_camera_renders_the_scene_at_request_and_the_reader_reads_it() -> None:
    cells = (1, -1, 0, 0, 0, -1, 0, 1, 0)
    scene = {"now": BoardScene(cells)}
    clock = SimClock(start_ns=1_000)
    camera = SimCamera(lambda: scene["now"], clock, np.random.default_rng(3))
    assert camera.latest() is None
    camera.request()
    frame = camera.latest()
    assert frame is not None and frame.timestamp_ns == 1_000 and frame.image.shape == (480, 640, 3)
    reader = BoardReader(camera.calibration)
    words = {0: CellState.EMPTY, 1: CellState.DRONE, -1: CellState.HUMAN}
    assert reader.read(frame.image).cells == tuple(words[v] for v in cells)
    scene["now"] = BoardScene(cells, hand_cell=5)
    clock.advance(10_000_000)
    camera.request()
    later = camera.latest()
    assert later is not None and later.seq == frame.seq + 1
    assert reader.read(later.image).hand_over_board


def test_sim_camera_is_seeded() -> None:
    scene = BoardScene((0, -1, 1, 0, 0, 0, 0, 0, 0), hand_cell=2)
    images = []
    for _ in range(2):
        camera = SimCamera(lambda: scene, SimClock(), np.random.default_rng(42), difficulty="hard")
        camera.request()
        images.append(camera.latest().image)
    assert images[0].tobytes() == images[1].tobytes()


def test_replay_turns_a_broken_file_into_an_unreadable_frame(tmp_path: Path) -> None:
    cv2.imwrite(str(tmp_path / "a.png"), frame_with_level(LEVELS[0]))
    (tmp_path / "b.png").write_bytes(b"broken")
    camera = ReplayCamera(tmp_path, SimClock(), loop=False)
    camera.request()
    camera.request()
    frame = camera.latest()
    assert frame is not None and camera.error and "b.png" in camera.error
    assert BoardReader(default_sim_calibration()).read(frame.image).problem
