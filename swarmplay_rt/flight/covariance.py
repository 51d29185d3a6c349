"""The covariance half of the Kalman filter's steps, kept by the bits of their inputs
(flight/estimation.py).

P, S and K follow from the last P, F, Q, H and R alone, never from a measurement, so a drone that
re-converges after a dropout (or starts again from a reset) walks covariances it has walked
before: each step is computed once with filterpy's own products, in its order, and handed back
after, bit for bit what computing it again would give.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import KalmanFilter
from numpy import dot
from numpy.linalg import inv


class CovarianceSteps:
    """The covariance half of filterpy's predict and update, kept by the bits of its inputs.

    P, S, K follow from the last P, F, Q, H and R alone, never from a measurement, so a drone
    that re-converges after a dropout (or starts again from a reset) walks the same sequence of
    covariances it walked before: each step's result is computed once with filterpy's own
    products and handed back after (read-only arrays, shared by the filters). Bounded: the store
    starts empty again past `capacity` entries.
    """

    def __init__(self, F: np.ndarray, Q: np.ndarray, dt_s: float, capacity: int = 4096) -> None:
        self._F, self._Q = F, Q
        self.dt_s = dt_s  # the step length F and Q are set for now (part of every key)
        self.capacity = capacity
        self._predicted: dict[tuple[float, bytes], np.ndarray] = {}
        self._updated: dict[tuple[bytes, bytes], tuple[np.ndarray, ...]] = {}
        self._s_axis: dict[int, tuple[np.ndarray, float]] = {}  # by id of S (S kept alive with it)
        self.hits = 0
        self.misses = 0

    def predicted(self, P: np.ndarray, dt_s: float | None = None) -> np.ndarray:
        """F P F' + Q (filterpy's predict: dot(dot(F, P), F.T) + Q)."""
        key = (self.dt_s if dt_s is None else dt_s, P.tobytes())
        got = self._predicted.get(key)
        if got is not None:
            self.hits += 1
            return got
        self.misses += 1
        F = self._F
        new: np.ndarray = dot(dot(F, P), F.T) + self._Q
        new.flags.writeable = False
        if len(self._predicted) >= self.capacity:
            self._predicted.clear()
        self._predicted[key] = new
        return new

    def s_axis(self, S: np.ndarray) -> float:
        """The innovation variance per axis, trace(S) / 3, of an S this store handed out."""
        key = id(S)
        got = self._s_axis.get(key)
        if got is None or got[0] is not S:
            got = self._s_axis[key] = (S, float(np.trace(S)) / 3.0)
            if len(self._s_axis) > self.capacity:
                self._s_axis.clear()
                self._s_axis[key] = got
        return got[1]

    def updated(self, kf: KalmanFilter) -> tuple[np.ndarray, ...]:
        """(S, SI, K, P) after filterpy's update of kf's P on its H and R."""
        P, R = kf.P, kf.R
        key = (P.tobytes(), R.tobytes())
        got = self._updated.get(key)
        if got is not None:
            self.hits += 1
            return got
        self.misses += 1
        H = kf.H
        PHT = dot(P, H.T)
        S = dot(H, PHT) + R
        SI = inv(S)
        K = dot(PHT, SI)
        I_KH = kf._I - dot(K, H)
        P_post = dot(dot(I_KH, P), I_KH.T) + dot(dot(K, R), K.T)
        got = (S, SI, K, P_post)
        for a in got:
            a.flags.writeable = False
        if len(self._updated) >= self.capacity:
            self._updated.clear()
        self._updated[key] = got
        return got
