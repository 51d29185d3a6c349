"""The covariance half of the Kalman filter's steps, kept by the bits of their inputs
(flight/estimation.py).

P, S and K follow from the last P, F, Q, H and R alone, never from a measurement, so a drone that
re-converges after a dropout (or starts again from a reset) walks covariances it has walked
before: each step is computed once with filterpy's own products, in its order, and handed back
after, bit for bit what computing it again would give.
"""

from __future__ import annotations

import math
import struct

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
    starts empty again past `capacity` entries. Keys are bytes and values arrays or floats, none
    of which the garbage collector tracks, so a long session's store adds nothing for it to walk.
    """

    def __init__(self, F: np.ndarray, Q: np.ndarray, dt_s: float, capacity: int = 4096) -> None:
        self._F, self._Q = F, Q
        self.capacity = capacity
        self._dt_s = math.nan
        self._dt_key = b""
        self.dt_s = dt_s
        self._predicted: dict[bytes, np.ndarray] = {}  # P's bytes + dt's -> F P F' + Q
        # P's bytes + R's -> S, its inverse, K, the new P and trace(S) / 3 (one store each)
        self._S: dict[bytes, np.ndarray] = {}
        self._SI: dict[bytes, np.ndarray] = {}
        self._K: dict[bytes, np.ndarray] = {}
        self._P: dict[bytes, np.ndarray] = {}
        self._s_axis: dict[bytes, float] = {}
        self.hits = 0
        self.misses = 0

    @property
    def dt_s(self) -> float:
        """The step length F and Q are set for now (part of every prediction's key)."""
        return self._dt_s

    @dt_s.setter
    def dt_s(self, dt_s: float) -> None:
        if dt_s != self._dt_s:
            self._dt_s = dt_s
            self._dt_key = struct.pack("<d", dt_s)

    def predicted(self, P: np.ndarray) -> np.ndarray:
        """F P F' + Q (filterpy's predict: dot(dot(F, P), F.T) + Q) for the step `dt_s`."""
        key = P.tobytes() + self._dt_key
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

    def updated(self, kf: KalmanFilter) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """(S, SI, K, P, trace(S) / 3) after filterpy's update of kf's P on its H and R."""
        P, R = kf.P, kf.R
        key = P.tobytes() + R.tobytes()
        S = self._S.get(key)
        if S is not None:
            self.hits += 1
            return S, self._SI[key], self._K[key], self._P[key], self._s_axis[key]
        self.misses += 1
        H = kf.H
        PHT = dot(P, H.T)
        S = dot(H, PHT) + R
        SI = inv(S)
        K = dot(PHT, SI)
        I_KH = kf._I - dot(K, H)
        P_post = dot(dot(I_KH, P), I_KH.T) + dot(dot(K, R), K.T)
        s_axis = float(np.trace(S)) / 3.0
        for a in (S, SI, K, P_post):
            a.flags.writeable = False
        if len(self._S) >= self.capacity:
            for store in (self._S, self._SI, self._K, self._P, self._s_axis):
                store.clear()
        self._S[key], self._SI[key], self._K[key], self._P[key] = S, SI, K, P_post
        self._s_axis[key] = s_axis
        return S, SI, K, P_post, s_axis
