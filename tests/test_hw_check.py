"""`swarmplay check` and the hardware wiring: the simulated rig is ready, faults become rows with fixes."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmplay_rt.adapters.hardware import build_hardware_ports, camera_device_settings
from swarmplay_rt.app.probe_rig import ProbeRig
from swarmplay_rt.cli import main
from swarmplay_rt.commands.check import CheckTimeouts, exit_code, format_table, run_checks
from swarmplay_rt.drones import load_drones
from swarmplay_rt.errors import InputError
from swarmplay_rt.ports import CameraFrame, LinkStatus
from swarmplay_rt.rt.clock import SimClock, WallClock
from swarmplay_rt.sim.mocap import SimMocap
from swarmplay_rt.vision.camera_model import default_sim_calibration
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.render import BoardScene, render_board

CALIB = Path(__file__).resolve().parent.parent / "calib"


def last_json(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


def test_check_sim_reports_a_ready_rig(capsys) -> None:
    assert main(["check", "--sim", "--json"]) == 0
    report = last_json(capsys.readouterr().out)
    assert report["ready"] and report["exit_code"] == 0 and report["mode"] == "sim"
    n = len(load_drones(CALIB / "drones.toml"))
    kinds = [row["check"] for row in report["checks"]]
    assert kinds.count("radio") == n and kinds.count("battery") == n and kinds.count("rigid body") == n
    assert {"mocap", "camera", "board", "policy"} <= set(kinds)
    assert all(row["ok"] and row["fix"] == "" for row in report["checks"])


def test_check_sim_table(capsys) -> None:
    assert main(["check", "--sim"]) == 0
    out = capsys.readouterr().out
    assert out.strip().splitlines()[-1].startswith("READY: all ")
    assert "FAIL" not in out


class FakeRadio:
    """Drone 2's link never answers; drone 3's battery is low."""

    def __init__(self, n: int) -> None:
        self.n = n

    def link_status(self) -> LinkStatus:
        ok = np.ones(self.n, dtype=bool)
        ok[1] = False
        battery = np.full(self.n, 4.1)
        battery[2] = 3.55
        return LinkStatus(link_ok=ok, link_quality=np.where(ok, 0.95, 0.0), battery_v=battery)


class FrameFeeder:
    """A SimMocap fed with still drones at every 10 ms of simulated time; drone 4 is hidden."""

    def __init__(self, clock: SimClock, n: int, period_ns: int = 10_000_000) -> None:
        self.mocap = SimMocap(n, np.random.default_rng(3), dropout_prob=0.0, outlier_prob=0.0)
        self.mocap.blocked[3] = True
        self.next_ns = 0
        self.n = n
        self.period_ns = period_ns
        clock.add_listener(self.advance)

    def advance(self, t_ns: int) -> None:
        while self.next_ns <= t_ns:
            self.mocap.capture(self.next_ns, np.zeros((self.n, 3)), np.zeros((self.n, 3)))
            self.next_ns += self.period_ns


class StillCamera:
    def __init__(self, image: np.ndarray | None) -> None:
        self.image = image
        self.requests = 0

    def request(self) -> None:
        self.requests += 1

    def latest(self) -> CameraFrame | None:
        return None if self.image is None else CameraFrame(0, 1, self.image)

    def close(self) -> None:
        pass


def fake_rig(camera_image: np.ndarray | None, mocap_period_ns: int = 10_000_000) -> ProbeRig:
    drones = load_drones(CALIB / "drones.toml")
    clock = SimClock()
    feeder = FrameFeeder(clock, len(drones), mocap_period_ns)
    calibration = default_sim_calibration()
    return ProbeRig(
        clock=clock,
        radio=FakeRadio(len(drones)),
        mocap=feeder.mocap,
        camera=StillCamera(camera_image),
        drones=drones,
        reader=BoardReader(calibration),
        simulated=True,
    )


def test_each_fault_is_a_failing_row_with_a_fix_and_the_check_ends_on_time() -> None:
    image = render_board(
        BoardScene(cells=(0, 0, 0, 0, -1, 0, 0, 0, 0)),
        default_sim_calibration(),
        np.random.default_rng(4),
        difficulty="clean",
    )
    rig = fake_rig(image)
    timeouts = CheckTimeouts(radio_s=2.0, battery_s=1.0, mocap_s=3.0, camera_s=1.0)
    rows = run_checks(rig, policy_path=None, timeouts=timeouts)
    assert rig.clock.now_ns() <= 3_000_000_000 + 10_000_000  # never past the longest timeout
    failing = {(r.check, r.item): r for r in rows if not r.ok}
    assert set(failing) == {
        ("radio", "drone 2"),
        ("battery", "drone 2"),
        ("battery", "drone 3"),
        ("rigid body", "cf4 (drone 4)"),
        ("board", "grid"),
    }
    assert "3.55 V, needs 3.80 V" in failing[("battery", "drone 3")].detail
    assert "charged battery in drone 3" in failing[("battery", "drone 3")].fix
    assert "switch drone 2 on" in failing[("radio", "drone 2")].fix
    assert "'cf4'" in failing[("rigid body", "cf4 (drone 4)")].fix
    assert "cell 5 human" in failing[("board", "grid")].detail
    assert all(r.fix for r in failing.values())
    assert exit_code(rows) == 1
    table = format_table(rows)
    assert table.strip().splitlines()[-1] == f"NOT READY: 5 of {len(rows)} checks fail"
    assert table.count("fix: ") == 5


def test_a_camera_without_frames_times_out() -> None:
    rig = fake_rig(None)
    rows = run_checks(
        rig, policy_path=None, timeouts=CheckTimeouts(radio_s=0.5, battery_s=0.5, mocap_s=1.5, camera_s=1.2)
    )
    camera = next(r for r in rows if r.check == "camera")
    assert not camera.ok and camera.detail == "no frame"
    assert rig.camera.requests >= 2  # asked again while waiting


def test_a_broken_policy_is_a_bad_input_row(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "policy.npz"
    bad.write_bytes(b"not a zip file")
    assert main(["check", "--sim", "--json", "--policy", str(bad)]) == 2
    report = last_json(capsys.readouterr().out)
    policy = next(r for r in report["checks"] if r["check"] == "policy")
    assert not policy["ok"] and policy["bad_input"] and "swarmplay train" in policy["fix"]


def test_a_broken_calib_file_is_exit_2_in_one_line(tmp_path: Path, capsys) -> None:
    calib = tmp_path / "calib"
    shutil.copytree(CALIB, calib)
    (calib / "drones.toml").write_text("format_version = 1\n[mocap]\ntype = 'kinect'\n")
    assert main(["check", "--sim", "--calib", str(calib)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "drones.toml" in err and "type must be one of" in err


def dry_run_calib(tmp_path: Path, n_frames: int = 3) -> tuple[Path, str]:
    """A calib folder for the real adapters with no hardware: mock mocap, image files as the camera."""
    calib = tmp_path / "calib"
    shutil.copytree(CALIB, calib)
    text = (calib / "drones.toml").read_text()
    (calib / "drones.toml").write_text(text.replace('type = "vicon"', 'type = "mock"'))
    image = render_board(
        BoardScene(cells=(0,) * 9), default_sim_calibration(), np.random.default_rng(5), difficulty="clean"
    )
    for k in range(n_frames):
        cv2.imwrite(str(tmp_path / f"board_{k:03d}.png"), image)
    return calib, str(tmp_path / "board_%03d.png")


def test_hardware_ports_from_the_calib_files(tmp_path: Path) -> None:
    calib, frames = dry_run_calib(tmp_path)
    ports = build_hardware_ports(calib, WallClock(), camera_source=frames)
    try:
        assert ports.n_drones == len(ports.drones) == ports.radio.n_drones
        end = time.monotonic() + 10
        while (ports.mocap.latest() is None or ports.camera.latest() is None) and time.monotonic() < end:
            ports.camera.request() if ports.camera.latest() is None else None
            time.sleep(0.01)
        frame = ports.mocap.latest()
        assert frame is not None and frame.seen.all()
        pads = ports.arena.pads_m[: ports.n_drones]
        np.testing.assert_allclose(
            frame.positions_m[:, :2], pads[:, :2], atol=1e-5
        )  # mock bodies on the pads
        assert ports.camera.latest().image.shape[:2] == (480, 640)
        assert not ports.radio.link_status().link_ok.any()  # no Crazyradio here
        assert not ports.ready()
        assert any("mocap: connected to mock" in m for m in ports.drain_messages())
    finally:
        ports.close()


def test_hardware_check_without_hardware_is_not_ready_and_ends(tmp_path: Path, capsys) -> None:
    calib, frames = dry_run_calib(tmp_path)
    code = main(["check", "--calib", str(calib), "--camera", frames, "--timeout", "0.5", "--json"])
    report = last_json(capsys.readouterr().out)
    assert code == 1 and report["mode"] == "hardware" and not report["ready"]
    radio = [r for r in report["checks"] if r["check"] == "radio"]
    assert radio and not any(r["ok"] for r in radio)
    assert next(r for r in report["checks"] if r["check"] == "camera")["ok"]


def test_more_drones_than_pads_is_refused(tmp_path: Path) -> None:
    calib = tmp_path / "calib"
    shutil.copytree(CALIB, calib)
    text = (calib / "drones.toml").read_text()
    extra = "".join(
        f'\n[[drone]]\nnumber = {k}\nuri = "radio://0/80/2M/E7E7E7E7{k:02X}"\nrigid_body = "cf{k}"\n'
        for k in range(8, 12)
    )
    (calib / "drones.toml").write_text(text + extra)
    with pytest.raises(InputError, match="11 drones but only 7 pads"):
        build_hardware_ports(calib, WallClock())


def test_camera_device_table(tmp_path: Path) -> None:
    camera = tmp_path / "camera.toml"
    base = (CALIB / "camera.toml").read_text()
    camera.write_text(base)
    source, settings = camera_device_settings(tmp_path)
    assert source == 0 and (settings.width, settings.height) == (640, 480) and settings.mjpg
    camera.write_text(
        base + '\n[device]\nsource = "/dev/video2"\nwidth = 1280\nheight = 720\nexposure = 150\n'
    )
    source, settings = camera_device_settings(tmp_path)
    assert source == "/dev/video2" and (settings.width, settings.height, settings.exposure) == (
        1280,
        720,
        150,
    )
    camera.write_text(base + "\n[device]\nzoom = 2\n")
    with pytest.raises(InputError, match="unknown setting zoom"):
        camera_device_settings(tmp_path)


def test_a_moved_camera_is_told_with_how_far(tmp_path: Path) -> None:
    from swarmplay_rt.vision.calibration import CameraCalibration

    calibration = default_sim_calibration()
    moved = CameraCalibration(
        calibration.image_size,
        tuple((x + 25.0, y + 12.0) for x, y in calibration.corners_px),
        grid_size_m=calibration.grid_size_m,
    )
    image = render_board(BoardScene(cells=(0,) * 9), moved, np.random.default_rng(2), difficulty="moderate")
    rows = run_checks(
        fake_rig(image), policy_path=None, timeouts=CheckTimeouts(radio_s=0.5, battery_s=0.5, mocap_s=1.5)
    )
    board = next(r for r in rows if r.check == "board")
    assert not board.ok
    assert "px from its calibrated place" in board.detail and "calibrate-camera" in board.fix


def test_the_mocap_rate_counts_frames_the_check_did_not_sample() -> None:
    rig = fake_rig(None, mocap_period_ns=2_500_000)  # 400 Hz, sampled every 10 ms
    rows = run_checks(
        rig, policy_path=None, timeouts=CheckTimeouts(radio_s=0.5, battery_s=0.5, mocap_s=1.5, camera_s=0.1)
    )
    mocap = next(r for r in rows if r.check == "mocap")
    assert mocap.ok and mocap.detail == "400 frames/s (expected 100)"
