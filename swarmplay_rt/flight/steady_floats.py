"""The steady-state Kalman step of a few drones in plain floats (flight/estimation.py).

filterpy's predict_steadystate + update_steadystate are x = F x + B u; y = z - H x; x = x + K y.
With H = [I 0], B = [dt^2/2 I; dt I] and a gain K = [kp; kv] and innovation covariance S whose
3 x 3 blocks are diagonal (per-axis noise with no coupling between the axes: F, Q, R and the
first covariance are block-diagonal, so every later P, S and K is, with exact zeros off the
diagonals), every product of the matrix form has one non-zero term. Its result is then the one
product in plain floats, bit for bit, whatever order and fused multiply-adds the matrix product
takes (a sum with exact zeros is exact). Only F x, the position plus dt times the velocity, has
two terms, and stays one matrix product for all drones (BLAS may fuse it into one rounding).
(The one way the two could part is the sign of an exact zero, a state or input of exactly 0.0
against a sum of signed zeros: estimates of noisy measurements are never exactly zero.)
`diagonal_gains` tells whether a filter's gain has that structure; the estimator takes this path
only for drones whose gain has it.
"""

from __future__ import annotations

import numpy as np

# Per drone: the position and velocity gains and the inverse innovation variances, per axis.
FloatGains = tuple[float, float, float, float, float, float, float, float, float]


def diagonal_gains(K: np.ndarray, SI: np.ndarray) -> FloatGains | None:
    """The diagonals of K's two 3 x 3 blocks and of S^-1, if everything off them is zero."""
    kp, kv = K[:3], K[3:]
    diag_kp, diag_kv, diag_si = np.diag(kp), np.diag(kv), np.diag(SI)
    if (
        np.count_nonzero(kp - np.diag(diag_kp))
        or np.count_nonzero(kv - np.diag(diag_kv))
        or np.count_nonzero(SI - np.diag(diag_si))
    ):
        return None
    a, b, c = diag_kp.tolist()
    d, e, f = diag_kv.tolist()
    g, h, i = diag_si.tolist()
    return (a, b, c, d, e, f, g, h, i)


def steady_updates(
    predicted: list[list[float]],
    us: list[list[float]] | None,
    zs: list[list[float]],
    oks: list[bool],
    gains: list[FloatGains],
    *,
    half_dt2: float,
    dt: float,
    gate: float,
) -> tuple[list[list[float]], list[bool], list[float]]:
    """One steady-state step of k drones. predicted: F x as its six rows of k values; us: the
    drones' control inputs (k rows of three) or None; zs: their measured positions (k rows);
    oks: seen with a finite position; gains: their `diagonal_gains`. Returns the new states (six
    rows of k), whether each fix passed the chi-square gate on y' S^-1 y, and y' y (NaN unseen)."""
    p0s, p1s, p2s, v0s, v1s, v2s = predicted
    accept: list[bool] = []
    sqs: list[float] = []
    for k, (z0, z1, z2) in enumerate(zs):
        p0, p1, p2, v0, v1, v2 = p0s[k], p1s[k], p2s[k], v0s[k], v1s[k], v2s[k]
        if us is not None:
            u0, u1, u2 = us[k]
            p0 += half_dt2 * u0
            p1 += half_dt2 * u1
            p2 += half_dt2 * u2
            v0 += dt * u0
            v1 += dt * u1
            v2 += dt * u2
        kp0, kp1, kp2, kv0, kv1, kv2, si0, si1, si2 = gains[k]
        if oks[k]:
            y0, y1, y2 = z0 - p0, z1 - p1, z2 - p2
            ok = y0 * (si0 * y0) + y1 * (si1 * y1) + y2 * (si2 * y2) <= gate
            sqs.append(y0 * y0 + y1 * y1 + y2 * y2)
        else:
            ok = False
            sqs.append(float("nan"))
        accept.append(ok)
        if not ok:  # the prediction stands (the matrix form adds K times a zeroed innovation)
            y0 = y1 = y2 = 0.0
        p0s[k], p1s[k], p2s[k] = p0 + kp0 * y0, p1 + kp1 * y1, p2 + kp2 * y2
        v0s[k], v1s[k], v2s[k] = v0 + kv0 * y0, v1 + kv1 * y1, v2 + kv2 * y2
    return predicted, accept, sqs
