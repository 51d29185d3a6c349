"""Disturbances of the simulated rig (--disturb): parsing, exit 2 on bad input, and each one's effect."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from swarmplay_rt.arena import load_arena
from swarmplay_rt.errors import InputError
from swarmplay_rt.ports import SetpointBatch, SetpointMode
from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.sim import SwarmSim
from swarmplay_rt.sim.disturbances import KNOWN, Disturbances, parse_disturbances

P = 10_000_000


class Rig:
    def __init__(self, disturbances: Disturbances | None = None, n: int = 2, seed: int = 3) -> None:
        self.clock = SimClock()
        self.sim = SwarmSim(load_arena(), n, np.random.default_rng(seed), disturbances=disturbances)
        self.clock.add_listener(self.sim.advance_to)
        self.sp = SetpointBatch.zeros(n)

    def send(self, seconds: float, mode: SetpointMode, thrust: int = 0) -> None:
        self.sp.mode[:] = mode
        self.sp.thrust[:] = thrust
        for _ in range(round(seconds * 1e9 / P)):
            self.sim.radio.submit(self.clock.now_ns(), self.sp)
            self.clock.sleep_until(self.clock.now_ns() + P)


def test_the_names_of_the_design_are_known():
    assert set(KNOWN) == {
        "trim_deg",
        "draft_m_s2",
        "gust_m_s",
        "mocap_noise_mm",
        "mocap_latency_ms",
        "radio_loss",
        "radio_latency_ms",
        "mass_g",
        "battery_v",
    }


def test_parse_reads_every_name_and_keeps_the_rest_default():
    d = parse_disturbances(
        "trim_deg=2, draft_m_s2=0.5,mocap_noise_mm=2,radio_loss=0.1,mass_g=34,battery_v=3.7"
    )
    assert (d.trim_deg, d.draft_m_s2, d.mocap_noise_mm, d.radio_loss, d.mass_g, d.battery_v) == (
        2.0,
        0.5,
        2.0,
        0.1,
        34.0,
        3.7,
    )
    assert d.gust_m_s == 0.0 and d.mocap_latency_ms is None
    assert set(d.asked()) == {"trim_deg", "draft_m_s2", "mocap_noise_mm", "radio_loss", "mass_g", "battery_v"}


@pytest.mark.parametrize(
    "text, words",
    [
        ("wind=3", "unknown disturbance 'wind'"),
        ("radio_loss=1.5", "radio_loss=1.5 out of range 0..1"),
        ("mass_g=abc", "not a number"),
        ("trim_deg", "not NAME=VALUE"),
        ("trim_deg=1,trim_deg=2", "given twice"),
        ("gust_m_s=nan", "out of range"),
        ("battery_v=2.5", "out of range 3..4.2"),
        ("trim_deg=1,,mass_g=30", "empty item"),
    ],
)
def test_bad_disturbances_are_refused_with_what_was_wrong(text, words):
    with pytest.raises(InputError, match=words.replace(".", r"\.")):
        parse_disturbances(text)


@pytest.mark.parametrize(
    "argv",
    [
        ["demo", "--games", "1", "--disturb", "wind=3"],
        ["demo", "--games", "1", "--disturb", "radio_loss=2"],
        ["kiosk", "--sim", "--max-games", "1", "--disturb", "mass_g=100"],
        ["kiosk", "--max-games", "1", "--disturb", "mass_g=30"],  # the real rig has no --disturb
    ],
)
def test_the_commands_exit_2_with_one_line(argv):
    done = subprocess.run(
        [sys.executable, "-m", "swarmplay_rt", *argv],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--disturb" in lines[0]


def test_trim_mass_and_battery_apply_to_every_drone():
    rig = Rig(Disturbances(trim_deg=2.0, mass_g=34.0, battery_v=3.7), n=4)
    ph = rig.sim.physics
    assert np.degrees(np.hypot(ph.trim_rad[:, 0], ph.trim_rad[:, 1])) == pytest.approx([2.0] * 4)
    assert len({round(float(a), 6) for a in np.arctan2(ph.trim_rad[:, 1], ph.trim_rad[:, 0])}) == 4
    assert ph.mass_kg == pytest.approx([0.034] * 4)
    rig.send(0.05, SetpointMode.MOTORS_OFF)
    assert rig.sim.radio.link_status().battery_v == pytest.approx([3.7] * 4)
    default = Rig(n=4).sim.physics
    assert np.all(ph.hover_command_frac() > default.hover_command_frac())


def test_mocap_noise_and_latency():
    rig = Rig(Disturbances(mocap_noise_mm=5.0, mocap_latency_ms=50.0), n=2)
    truth = rig.sim.positions_m.copy()
    rig.send(0.04, SetpointMode.SILENT)
    assert rig.sim.mocap.latest() is None  # nothing has arrived yet
    errors = []
    for _ in range(200):
        rig.send(0.01, SetpointMode.SILENT)
        frame = rig.sim.mocap.latest()
        errors.append(frame.positions_m[frame.seen] - truth[frame.seen])
    e = np.concatenate(errors)
    robust_sd = 1.4826 * np.median(np.abs(e))  # the mocap's rare 5-30 cm outliers left out
    assert robust_sd == pytest.approx(0.005, rel=0.15)
    # delivered 50 ms after capture, stamped as if 10 ms late (the adapter's assumption)
    assert rig.sim.mocap._seq - frame.seq == 5
    assert frame.timestamp_ns == rig.sim.t_ns - 10_000_000


def test_default_mocap_is_one_frame_late_and_stamped_with_its_capture_time():
    rig = Rig(n=1)
    rig.send(0.1, SetpointMode.SILENT)
    frame = rig.sim.mocap.latest()
    assert rig.sim.mocap._seq - frame.seq == 1
    assert frame.timestamp_ns == rig.sim.t_ns - 10_000_000


def test_radio_loss_drops_about_that_share_of_packets():
    rig = Rig(Disturbances(radio_loss=0.3), n=2)
    rig.send(5.0, SetpointMode.MOTORS_OFF)
    sent = 2 * 500
    assert rig.sim.radio.lost / sent == pytest.approx(0.3, abs=0.05)
    assert rig.sim.radio.link_status().link_quality == pytest.approx([0.7, 0.7])


def test_radio_latency_delays_the_setpoints():
    rig = Rig(Disturbances(radio_latency_ms=100.0), n=1)
    rig.send(0.1, SetpointMode.MOTORS_OFF)
    ph = rig.sim.physics
    start = rig.clock.now_ns()
    rig.send(0.09, SetpointMode.FLY, thrust=45000)
    assert ph.sp_thrust[0] == 0.0  # still on the way
    rig.send(0.03, SetpointMode.FLY, thrust=45000)
    assert ph.sp_thrust[0] == 45000
    assert ph.sp_time_ns[0] >= start + 100_000_000


def _hovering(disturbances: Disturbances, seconds: float, seed: int = 3) -> tuple[Rig, list[np.ndarray]]:
    rig = Rig(disturbances, n=1, seed=seed)
    rig.send(0.05, SetpointMode.MOTORS_OFF)
    hover = int(rig.sim.physics.hover_command_frac()[0] * 65535)
    rig.send(0.6, SetpointMode.FLY, thrust=int(hover * 1.15))
    acc = []
    for _ in range(round(seconds * 100)):
        rig.send(0.01, SetpointMode.FLY, thrust=hover)
        acc.append(rig.sim.physics.ext_acc_m_s2[0].copy())
    return rig, acc


def test_a_draft_pushes_airborne_drones_one_way_with_turbulence():
    rig, acc = _hovering(Disturbances(draft_m_s2=0.5), 2.0)
    a = np.array(acc)[:, :2]
    mean = a.mean(axis=0)
    assert np.hypot(*mean) == pytest.approx(0.5, rel=0.3)
    assert np.std(a - mean) > 0.02  # turbulence
    assert not rig.sim.airborne.all() or np.all(a[:, 0] * mean[0] + a[:, 1] * mean[1] > 0)
    direction = rig.sim.air.draft_dir.copy()
    rig.sim.new_game()
    assert not np.allclose(rig.sim.air.draft_dir, direction)
    resting = Rig(Disturbances(draft_m_s2=0.5), n=1)
    resting.send(1.0, SetpointMode.MOTORS_OFF)
    assert not resting.sim.physics.ext_acc_m_s2.any()  # nothing on a drone on its pad


def test_gusts_change_an_airborne_drones_velocity_by_up_to_their_speed():
    rig, acc = _hovering(Disturbances(gust_m_s=1.0), 20.0)
    a = np.hypot(*np.array(acc)[:, :2].T)
    assert rig.sim.air.gusts >= 1
    # each gust: 0.5..1 times the speed within 0.1 s
    assert 5.0 <= a.max() <= 10.0 + 1e-9
    assert math.isclose(a.min(), 0.0)


def test_same_seed_same_disturbed_flight():
    def fly() -> bytes:
        rig, _ = _hovering(
            Disturbances(draft_m_s2=0.5, gust_m_s=1.0, radio_loss=0.2, mocap_noise_mm=3.0, trim_deg=2.0), 3.0
        )
        return rig.sim.positions_m.tobytes() + rig.sim.mocap.latest().positions_m.tobytes()

    assert fly() == fly()


def test_the_demo_rig_is_built_with_the_disturbances():
    from swarmplay_rt.app import SimOptions, build_sim_world

    rig = build_sim_world(SimOptions(seed=1, games=1, disturbances=Disturbances(mass_g=40.0, radio_loss=0.2)))
    assert rig.sim.physics.mass_kg == pytest.approx([0.040] * rig.sim.n)
    assert rig.sim.radio.loss_prob == 0.2
    plain = build_sim_world(SimOptions(seed=1, games=1))
    assert plain.sim.disturbances.asked() == {} and plain.sim.radio.loss_prob == 0.0
