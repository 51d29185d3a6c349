"""Per-drone Kalman filters: accuracy, outlier gating, dropouts and health, NaN poses."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.flight.estimation import Health, SwarmEstimator
from swarmplay_rt.ports import MocapFrame

P = 10_000_000


def frame(k: int, pos: np.ndarray, seen: np.ndarray | None = None) -> MocapFrame:
    n = len(pos)
    seen = np.ones(n, dtype=bool) if seen is None else seen
    p = pos.copy()
    p[~seen] = np.nan
    return MocapFrame(timestamp_ns=k * P, seq=k, positions_m=p, quaternions_xyzw=np.zeros((n, 4)), seen=seen)


def truth(k: int) -> np.ndarray:
    """Three drones: at rest, constant velocity, and a circle."""
    t = k * P * 1e-9
    return np.array(
        [
            [0.0, 0.0, 0.5],
            [0.3 * t, -0.2 * t, 0.7],
            [0.4 * np.cos(t), 0.4 * np.sin(t), 1.0],
        ]
    )


def run(est: SwarmEstimator, ticks: int, rng: np.random.Generator, *, noise=0.0005, hook=None):
    err = []
    for k in range(1, ticks + 1):
        z = truth(k - 1) + rng.normal(0, noise, (3, 3))  # the frame is one period old
        seen = None
        if hook is not None:
            z, seen = hook(k, z)
        est.step(k * P, frame(k - 1, z, seen))
        err.append(est.pos_m - truth(k))
    return np.array(err)


def test_estimates_track_the_truth_to_a_millimetre_and_velocity_is_right():
    est = SwarmEstimator(3)
    err = run(est, 400, np.random.default_rng(0))
    assert np.sqrt(np.mean(err[100:] ** 2)) < 0.0015
    assert est.vel_m_s[1] == pytest.approx([0.3, -0.2, 0.0], abs=0.03)
    assert all(est.health == Health.FRESH)


def test_steady_state_mode_gives_the_same_estimates_as_full_filtering():
    a = SwarmEstimator(3, use_steady_state=True)
    b = SwarmEstimator(3, use_steady_state=False)
    ea = run(a, 300, np.random.default_rng(5))
    eb = run(b, 300, np.random.default_rng(5))
    assert any(a.steady) and not any(b.steady)
    assert np.max(np.abs(ea - eb)) < 2e-4


def test_an_outlier_is_rejected():
    est = SwarmEstimator(3)

    def hook(k, z):
        if k == 200:
            z = z.copy()
            z[1] += (0.2, 0.0, 0.0)
        return z, None

    err = run(est, 210, np.random.default_rng(1), hook=hook)
    assert est.outliers_rejected == 1
    assert np.max(np.abs(err[195:, 1])) < 0.005


def test_dropout_coasts_then_is_lost_and_uncertainty_grows_then_recovers():
    est = SwarmEstimator(3)
    sig = []

    def hook(k, z):
        seen = np.ones(3, dtype=bool)
        if 100 <= k < 150:
            seen[1] = False
        sig.append(est.position_sigma_m(1))
        return z, seen

    health = []
    rng = np.random.default_rng(2)
    for k in range(1, 201):
        z, seen = hook(k, truth(k - 1) + rng.normal(0, 0.0005, (3, 3)))
        est.step(k * P, frame(k - 1, z, seen))
        health.append(int(est.health[1]))
    assert health[105] == Health.FRESH  # 50 ms stale
    assert health[115] == Health.COASTING  # > 100 ms
    assert health[140] == Health.LOST  # > 300 ms
    assert health[160] == Health.FRESH
    assert sig[140] > 5 * sig[99]
    assert all(h == Health.FRESH for h in np.array(health)[[0, 50, 199]])
    # the other drones are unaffected
    assert est.health[0] == Health.FRESH and est.health[2] == Health.FRESH


def test_nan_pose_marked_seen_is_treated_as_missing():
    est = SwarmEstimator(1)
    for k in range(1, 50):
        est.step(k * P, frame(k - 1, np.array([[0.1, 0.2, 0.3]])))
    bad = MocapFrame(
        timestamp_ns=49 * P,
        seq=49,
        positions_m=np.array([[np.nan, 0.2, 0.3]]),
        quaternions_xyzw=np.zeros((1, 4)),
        seen=np.array([True]),
    )
    est.step(50 * P, bad)
    assert np.all(np.isfinite(est.pos_m))
    assert est.pos_m[0] == pytest.approx([0.1, 0.2, 0.3], abs=0.002)


def test_never_seen_is_lost():
    est = SwarmEstimator(2)
    est.step(P, None)
    assert all(est.health == Health.LOST)


def test_the_commanded_acceleration_removes_the_velocity_lag():
    """A drone accelerating at 2 m/s^2: with the command as input the velocity estimate keeps up."""

    def vel_error(with_input: bool) -> float:
        est = SwarmEstimator(1)
        rng = np.random.default_rng(3)
        acc = np.array([[2.0, 0.0, 0.0]])
        errs = []
        for k in range(1, 120):
            t_frame = (k - 1) * P * 1e-9
            z = np.array([[t_frame**2, 0.0, 1.0]]) + rng.normal(0, 0.0005, (1, 3))
            est.step(k * P, frame(k - 1, z), acc if with_input else None, acc if with_input else None)
            errs.append(abs(est.vel_m_s[0, 0] - 2.0 * k * P * 1e-9))
        return float(np.mean(errs[60:]))

    assert vel_error(True) < 0.5 * vel_error(False)


def test_capture_time_jitter_keeps_the_steady_state_and_the_accuracy():
    est = SwarmEstimator(3)
    rng = np.random.default_rng(8)
    errs = []
    for k in range(1, 300):
        jitter = int(rng.integers(-400_000, 400_000))  # capture times +-0.4 ms
        ts = (k - 1) * P + jitter
        t_s = ts * 1e-9
        z = np.array(
            [[0.0, 0.0, 0.5], [0.3 * t_s, -0.2 * t_s, 0.7], [0.4 * np.cos(t_s), 0.4 * np.sin(t_s), 1.0]]
        )
        f = MocapFrame(
            timestamp_ns=ts,
            seq=k,
            positions_m=z + rng.normal(0, 0.0005, (3, 3)),
            quaternions_xyzw=np.zeros((3, 4)),
            seen=np.ones(3, dtype=bool),
        )
        est.step(k * P, f)
        errs.append(est.pos_m - truth(k))
    assert all(est.steady)
    assert np.sqrt(np.mean(np.array(errs[100:]) ** 2)) < 0.002


@pytest.mark.parametrize("seed", range(6))
def test_the_batched_steady_state_step_is_filterpys_own_steady_state_step(seed):
    """The drones in steady state are filtered all at once (`_steady_step`); each must get what
    its own filterpy KalmanFilter's predict_steadystate + update_steadystate gives, on random
    states, commanded accelerations and measurements (drones not yet converged beside them)."""
    import copy

    rng = np.random.default_rng(seed)
    n = 5
    est = SwarmEstimator(n)
    pos = rng.uniform(-1.0, 1.0, (n, 3))
    for k in range(60):  # converge every filter
        est.step((k + 1) * P, frame(k, pos + rng.normal(0, 0.0005, (n, 3))))
    assert all(est.steady)
    late = int(rng.integers(n))
    est._leave_steady(late)  # one drone back on full filtering
    compared = 0
    for k in range(60, 120):
        acc = rng.normal(0.0, 2.0, (n, 3))
        pos = pos + rng.normal(0.0, 0.003, (n, 3))
        z = pos + rng.normal(0.0, 0.0005, (n, 3))
        mirrors = [copy.deepcopy(kf) for kf in est.filters]
        before = list(est.steady)
        est.step((k + 1) * P, frame(k, z), acc, acc)
        assert not est.steady[late] or k >= 60 + est.converge_updates - 1  # full filtering first
        for i, kf in enumerate(mirrors):
            if not (before[i] and est.steady[i]):  # in steady state through this step
                continue
            compared += 1
            kf.predict_steadystate(u=acc[i][:, None])
            kf.update_steadystate(z[i][:, None])
            np.testing.assert_allclose(est.filters[i].x[:, 0], kf.x[:, 0], rtol=0, atol=1e-12)
    assert compared > 100


def test_full_filtering_with_kept_covariances_is_filterpys_own_predict_and_update():
    """Drones leaving the steady state again and again (dropouts) walk the same covariances, which
    are handed back from `CovarianceSteps`; every full step must still give, bit for bit, what
    each drone's own filterpy KalmanFilter.predict + update gives (state and covariance), and the
    kept steps must really be used."""
    import copy

    rng = np.random.default_rng(5)
    n = 3
    est = SwarmEstimator(n)
    pos = rng.uniform(-1.0, 1.0, (n, 3))
    compared = 0
    for k in range(400):
        acc = rng.normal(0.0, 1.0, (n, 3))
        pos = pos + rng.normal(0.0, 0.002, (n, 3))
        seen = np.ones(n, dtype=bool)
        if k % 40 == 39:
            seen[k // 40 % n] = False  # a dropout: full filtering again from the next frame
        mirrors = [copy.deepcopy(kf) for kf in est.filters]
        before = list(est.steady)
        was_init = est.initialised.copy()
        z = pos + rng.normal(0.0, 0.0005, (n, 3))
        est.step((k + 1) * P, frame(k, z, seen), acc, acc)
        for i, kf in enumerate(mirrors):
            if before[i] or not was_init[i] or not seen[i] or est.rejects_in_row[i]:
                continue
            compared += 1
            kf.predict(u=acc[i][:, None])
            kf.update(z[i][:, None])
            assert est.filters[i].x.tobytes() == kf.x.tobytes()
            assert est.filters[i].P.tobytes() == kf.P.tobytes()
            assert est.filters[i].K.tobytes() == kf.K.tobytes()
    assert compared > 200
    assert est._covariances.hits > 100


@pytest.mark.parametrize("seed", range(3))
def test_the_steady_step_in_floats_gives_the_bits_of_the_matrix_form(seed, monkeypatch):
    """Drones with block-diagonal gains take the plain-float steady step (flight/steady_floats);
    with the floats refused every drone takes the matrix form instead, and every estimate,
    innovation and verdict must come out the same, bit for bit, through dropouts, outliers,
    commanded accelerations and capture-time jitter."""
    from swarmplay_rt.flight import estimation

    def play(floats: bool) -> list[bytes]:
        if not floats:
            monkeypatch.setattr(estimation, "diagonal_gains", lambda K, SI: None)
        rng = np.random.default_rng(seed)
        n = 4
        est = SwarmEstimator(n)
        pos = rng.uniform(-1.0, 1.0, (n, 3))
        out = []
        t_ns = 0
        steady_ticks = 0
        for k in range(300):
            acc = rng.normal(0.0, 2.0, (n, 3)) if k % 3 else None
            pos = pos + rng.normal(0.0, 0.002, (n, 3))
            z = pos + rng.normal(0.0, 0.0005, (n, 3))
            seen = rng.random(n) > 0.02
            if k % 50 == 49:
                z[k % n] += 0.2  # an outlier
            t_ns += P + int(rng.integers(-200_000, 200_000))
            f = frame(k, z, seen)
            f = MocapFrame(t_ns, k, f.positions_m, f.quaternions_xyzw, f.seen)
            est.step(t_ns + P, f, acc, acc)
            out.append(est.pos_m.tobytes() + est.vel_m_s.tobytes() + est.health.tobytes())
            out.append(repr((est._innov_sq, est.innov_ms, est.rejects_in_row.tolist())).encode())
            steady_ticks += sum(est.steady)
            if any(est.steady):
                assert (est._steady_rows() and est._steady_float_gains is not None) == floats
        assert steady_ticks > 300 and est.outliers_rejected >= 3
        return out

    assert play(True) == play(False)
