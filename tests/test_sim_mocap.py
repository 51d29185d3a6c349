"""Simulated mocap: one frame of latency, noise about 0.5 mm, seeded dropouts and outliers."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.arena import load_arena
from swarmplay_rt.rt.clock import SimClock
from swarmplay_rt.sim import SimMocap, SwarmSim

P = 10_000_000


def test_latest_frame_is_one_period_old_and_noisy_around_the_truth():
    arena = load_arena()
    clock = SimClock()
    sim = SwarmSim(
        arena, 5, np.random.default_rng(1), mocap_options={"dropout_prob": 0.0, "outlier_prob": 0.0}
    )
    clock.add_listener(sim.advance_to)
    errs = []
    for k in range(1, 201):
        clock.sleep_until(k * P)
        f = sim.mocap.latest()
        assert f.timestamp_ns == (k - 1) * P
        errs.append(f.positions_m - sim.positions_m)  # drones rest, so truth is constant
    e = np.array(errs)
    assert np.std(e) == pytest.approx(0.0005, rel=0.15)
    assert np.all(np.abs(e) < 0.004)


def _frames(mocap: SimMocap, n_frames: int, n: int) -> list:
    pos = np.zeros((n, 3))
    att = np.zeros((n, 3))
    out = []
    for k in range(n_frames):
        mocap.capture(k * P, pos, att)
        f = mocap.latest()
        if f is not None:
            out.append(f)
    return out


def test_dropouts_are_nan_and_unseen_and_come_in_bursts():
    frames = _frames(SimMocap(10, np.random.default_rng(3), dropout_prob=0.02, burst_prob=0.6), 2000, 10)
    seen = np.array([f.seen for f in frames])
    pos = np.array([f.positions_m for f in frames])
    assert 0.02 < 1.0 - seen.mean() < 0.1
    assert np.all(np.isnan(pos[~seen]))
    assert np.all(np.isfinite(pos[seen]))
    quat = np.array([f.quaternions_xyzw for f in frames])
    assert np.all(np.isnan(quat[~seen]))
    # bursts: some dropouts last longer than one frame
    runs = (~seen[1:] & ~seen[:-1]).sum()
    assert runs > 0


def test_outliers_are_rare_and_far():
    frames = _frames(SimMocap(10, np.random.default_rng(4), dropout_prob=0.0, outlier_prob=0.01), 2000, 10)
    pos = np.array([f.positions_m for f in frames])
    far = np.linalg.norm(pos, axis=2) > 0.04
    assert 0.005 < far.mean() < 0.02


def test_same_seed_same_frames():
    a = _frames(SimMocap(4, np.random.default_rng(9)), 300, 4)
    b = _frames(SimMocap(4, np.random.default_rng(9)), 300, 4)
    assert all(
        np.array_equal(x.positions_m, y.positions_m, equal_nan=True) for x, y in zip(a, b, strict=True)
    )


def test_blocked_bodies_are_not_seen():
    m = SimMocap(3, np.random.default_rng(0), dropout_prob=0.0)
    m.blocked[1] = True
    frames = _frames(m, 5, 3)
    assert not any(f.seen[1] for f in frames)
    assert all(f.seen[0] and f.seen[2] for f in frames)
