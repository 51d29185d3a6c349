"""Per-drone state estimation: one filterpy KalmanFilter per drone (position + velocity).

State x = [px, py, pz, vx, vy, vz] (metres, metres per second), constant-velocity model with the
commanded acceleration as control input (filterpy's B u) and white acceleration noise for what the
command does not explain, tuned for 100 Hz mocap. Each tick:
- all filters are predicted to the newest frame's capture time (F and Q are shared, preallocated
  arrays, rewritten only when the step length changes);
- a drone seen in a new frame with a finite pose is updated; an innovation y whose squared
  Mahalanobis distance y' S^-1 y on the innovation covariance S exceeds the chi-square gate (3
  degrees of freedom) is an outlier and the update is undone (the filter keeps its prior, and its
  covariance grows);
- the measurement noise R follows the mocap's own statistics: the innovations' mean square is
  compared with the filter's own S (innovation-based adaptive estimation, R. K. Mehra, "On the
  identification of variances and adaptive Kalman filtering", IEEE TAC 15(2), 1970) and R is
  doubled or halved when they disagree by more than a factor of two;
- NaN poses count as missing; through dropouts the filter only predicts and its covariance grows.
Health: FRESH while the last accepted fix is at most `coast_after_ns` old, then COASTING, and LOST
after `lost_after_ns` (or before the first fix). A drone rejecting `reset_after_rejects` fixes in a
row whose measurements agree with each other (a bump, not an outlier) is re-acquired on them:
position from the last, velocity from the run of rejected ones (not zero).
`pos_m` / `vel_m_s` are the estimates extrapolated to the tick time (compensating the mocap latency).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import cast

import numpy as np
from filterpy.kalman import KalmanFilter
from numpy import dot

from swarmplay_rt.flight.covariance import CovarianceSteps
from swarmplay_rt.flight.steady_floats import FloatGains, diagonal_gains, steady_updates
from swarmplay_rt.ports import MocapFrame

# Chi-square gate on the squared Mahalanobis distance of a 3-D innovation: its 1 - 1e-5 quantile
# for 3 degrees of freedom (a genuine fix is gated out once in 100 000).
GATE_CHI2_3DOF = 25.90
# Measurement-noise adaptation: running mean square over about 1 / alpha fixes; R doubles when it
# is above NOISE_RATIO_UP times the filter's innovation variance, halves below NOISE_RATIO_DOWN;
# R stays between 1 mm (below it the velocity estimate gets noisy under the constant-velocity
# model) and 3 cm standard deviation.
NOISE_EWMA_ALPHA = 0.02
NOISE_SAMPLE_CLIP = 25.0
NOISE_RATIO_UP = 2.0
NOISE_RATIO_DOWN = 0.4
MIN_MEAS_VAR_M2 = 0.001**2
MAX_MEAS_VAR_M2 = 0.03**2
# Up to this many drones in steady state, their step runs in plain floats (steady_floats); more, as
# matrices (where a loop over drones would cost more than the array calls it saves).
STEADY_IN_FLOATS_MAX_DRONES = 8


class Health(IntEnum):
    FRESH = 0
    COASTING = 1
    LOST = 2


class SwarmEstimator:
    def __init__(
        self,
        n_drones: int,
        *,
        period_ns: int = 10_000_000,
        accel_noise_m_s2: float = 4.0,
        meas_noise_m: float = 0.001,
        gate_chi2: float = GATE_CHI2_3DOF,
        adapt_noise: bool = True,
        coast_after_ns: int = 100_000_000,
        lost_after_ns: int = 300_000_000,
        reset_after_rejects: int = 5,
        max_extrapolation_ns: int = 30_000_000,
        use_steady_state: bool = True,
        converge_updates: int = 20,
        dt_tolerance_ns: int = 1_000_000,
    ) -> None:
        self.n = n = int(n_drones)
        self.period_ns = int(period_ns)
        self.dt_tolerance_ns = int(dt_tolerance_ns)
        self.accel_var = accel_noise_m_s2**2
        self.meas_var = meas_noise_m**2
        self.gate_chi2 = gate_chi2
        self.adapt_noise = adapt_noise
        # Per drone: the measurement variance in use (per axis, m^2), the innovations' running
        # mean square (per axis) and the filter's own innovation variance (per axis) to compare.
        self.meas_var_m2 = np.full(n_drones, self.meas_var)
        self._meas_var_list = self.meas_var_m2.tolist()
        self.innov_ms = [math.nan] * n
        self._s_axis = [math.nan] * n
        self._innov_sq = [math.nan] * n
        # The run of rejected fixes (for re-acquisition): the first one and its time.
        self._rej_first_z = np.zeros((n_drones, 3))
        self._rej_first_ns = np.zeros(n_drones, dtype=np.int64)
        self.coast_after_ns = coast_after_ns
        self.lost_after_ns = lost_after_ns
        self.reset_after_rejects = reset_after_rejects
        self.max_extrapolation_ns = max_extrapolation_ns
        self._F = np.eye(6)
        self._Q = np.zeros((6, 6))
        self._B = np.zeros((6, 3))
        self._u0 = np.zeros((3, 1))
        self._dt_s = -1.0
        self._half_dt2 = 0.0
        self._set_dt(period_ns * 1e-9)
        H = np.zeros((3, 6))
        H[:, :3] = np.eye(3)
        self.filters: list[KalmanFilter] = []
        for _ in range(n):
            kf = KalmanFilter(dim_x=6, dim_z=3)
            kf.F = self._F
            kf.Q = self._Q
            kf.B = self._B
            kf.H = H
            kf.R = np.eye(3) * self.meas_var
            self.filters.append(kf)
        self.initialised = np.zeros(n, dtype=bool)
        self._uninitialised = n  # how many have not had a first fix yet
        self.filter_t_ns = 0
        self._have_time = False
        self.ahead_s = 0.0
        self.last_fix_ns = np.zeros(n, dtype=np.int64)
        self.rejects_in_row = np.zeros(n, dtype=np.int64)
        self.outliers_rejected = 0
        self.health = np.full(n, Health.LOST, dtype=np.int8)
        self.pos_m = np.zeros((n, 3))
        self.vel_m_s = np.zeros((n, 3))
        self._last_seq = -1
        # Posterior states of all filters side by side (6, n): the store of the drones in steady
        # state (their kf.x is a view of a column), a copy of kf.x for the others.
        self._X = np.zeros((6, n))
        self._X_pos_rows, self._X_vel_rows = self._X[:3].T, self._X[3:].T  # (n, 3) views
        self._K = np.zeros((n, 6, 3))
        self._SI = np.zeros((n, 3, 3))
        self._steady_mask = np.zeros(n, dtype=bool)
        # Bumped at every change of `_steady_mask` or of a steady drone's gain: the gathered rows
        # and gains below are those of version `_steady_key`.
        self._steady_version = 0
        self._steady_key = -1
        self._steady_rows_list: list[int] = []
        self._steady_cache: tuple[np.ndarray, np.ndarray, np.ndarray] = (np.zeros(0, dtype=np.int64),) * 3
        # Per drone in steady state: its gains as floats when block-diagonal (steady_floats), and
        # those of the gathered rows (None: some gain is not, the matrix form serves them all).
        self._float_gains: list[FloatGains | None] = [None] * n
        self._steady_float_gains: list[FloatGains] | None = []
        # Steady state: after `converge_updates` regular full updates the gain has converged (20 at
        # 100 Hz: within 1e-7 of its limit from the initial covariance or after any dropout) and a
        # drone is filtered with the equations of filterpy's predict_steadystate / update_steadystate
        # and its filter's own gain (`_steady_step`, all such drones at once) until its next
        # dropout, outlier or change of step length.
        self.use_steady_state = use_steady_state
        self.converge_updates = converge_updates
        self.steady = [False] * n
        self.regular_updates = [0] * n
        self._steady_dt_s = self._dt_s
        self._fixed = np.zeros(n, dtype=bool)
        self._all_fixed = False  # the last batched step fixed every drone
        # The covariance recursion does not depend on the measurements: its steps are kept by
        # their inputs' bits and handed back (the same arrays the same products would give).
        self._covariances = CovarianceSteps(self._F, self._Q, self._dt_s)

    def _rejected(self, i: int, z: np.ndarray, t_ns: int) -> None:
        """A fix was gated out. A run of them that agree with each other is the drone itself,
        moved by something the model does not know (a bump): re-acquire it, with the run's
        velocity. A run that does not agree (outliers, a swapped marker) starts again."""
        self.outliers_rejected += 1
        k = int(self.rejects_in_row[i])
        self.rejects_in_row[i] = k + 1
        if k == 0:
            self._rej_first_z[i] = z
            self._rej_first_ns[i] = t_ns
            return
        if k + 1 < self.reset_after_rejects:
            return
        dt_s = (t_ns - int(self._rej_first_ns[i])) * 1e-9
        vel = (z - self._rej_first_z[i]) / dt_s if dt_s > 0.0 else None
        self.reset(i, z, t_ns, vel)

    def _adapt_noise(self) -> None:
        """Compare the innovations' mean square with the filter's own innovation variance and
        move R by factors of two towards the mocap's real noise. Plain floats: for a swarm of a
        few drones the same arithmetic costs a few microseconds here against tens as arrays (a
        float x is finite exactly when x - x == 0, which needs no call)."""
        innov_ms, s_axis, variances = self.innov_ms, self._s_axis, self._meas_var_list
        changes = []
        for i, sq in enumerate(self._innov_sq):
            s = s_axis[i]
            if sq - sq != 0.0 or s - s != 0.0:  # not both finite
                continue
            # A sample is clipped to a few times the expected size, so a single outlier moves little.
            clip = NOISE_SAMPLE_CLIP * s
            sample = sq / 3.0
            if clip < sample:
                sample = clip
            ms = innov_ms[i]
            ms = sample if math.isnan(ms) else ms + NOISE_EWMA_ALPHA * (sample - ms)
            innov_ms[i] = ms
            ratio = ms / s if s else (math.inf if ms > 0.0 else math.nan)
            if ratio > NOISE_RATIO_UP:
                var = variances[i] * 2.0
            elif ratio < NOISE_RATIO_DOWN:
                var = variances[i] * 0.5
            else:
                continue
            # min(max(var, MIN), MAX) without the calls; at a bound already, nothing changes
            var = MIN_MEAS_VAR_M2 if var < MIN_MEAS_VAR_M2 else var
            var = MAX_MEAS_VAR_M2 if var > MAX_MEAS_VAR_M2 else var
            if var != variances[i]:
                changes.append((i, var))
        for i, var in changes:
            variances[i] = var
            self.meas_var_m2[i] = var
            self.filters[i].R = np.eye(3) * var
            innov_ms[i] = math.nan
            s_axis[i] = math.nan
            if self.steady[i]:
                self._leave_steady(i)  # a new R: the gain converges again

    def _set_dt(self, dt_s: float) -> None:
        if dt_s == self._dt_s:
            return
        self._dt_s = dt_s
        F = self._F
        for k in range(3):
            F[k, k + 3] = dt_s
            self._B[k, k] = 0.5 * dt_s * dt_s
            self._B[k + 3, k] = dt_s
        self._half_dt2 = 0.5 * dt_s * dt_s  # B's position entries, as a float
        q = self.accel_var
        Q = self._Q
        for k in range(3):
            Q[k, k] = q * dt_s**4 / 4.0
            Q[k, k + 3] = Q[k + 3, k] = q * dt_s**3 / 2.0
            Q[k + 3, k + 3] = q * dt_s**2

    def reset(self, drone: int, pos_m: np.ndarray, t_ns: int, vel_m_s: np.ndarray | None = None) -> None:
        """Start the filter again on a measurement (and a velocity, if one is known)."""
        kf = self.filters[drone]
        kf.x = np.zeros((6, 1))
        kf.x[:3, 0] = pos_m
        if vel_m_s is not None:
            kf.x[3:, 0] = vel_m_s
        kf.P = np.diag([1e-4, 1e-4, 1e-4, 0.05, 0.05, 0.05])
        if not self.initialised[drone]:
            self.initialised[drone] = True
            self._uninitialised -= 1
        self.last_fix_ns[drone] = t_ns
        self.rejects_in_row[drone] = 0
        self.steady[drone] = False
        self._steady_mask[drone] = False
        self._steady_version += 1
        self.regular_updates[drone] = 0
        self._X[:, drone] = kf.x[:, 0]

    def _count_regular(self, i: int) -> None:
        """Count full updates at one step length; once the gain has converged, switch the drone to
        filterpy's steady-state predict/update (the same gain, a third of the cost)."""
        self.regular_updates[i] += 1
        if self.use_steady_state and self.regular_updates[i] >= self.converge_updates:
            self.steady[i] = True
            self._steady_mask[i] = True
            self._steady_version += 1  # new gains: gather again
            kf = self.filters[i]
            self._K[i] = kf.K
            self._SI[i] = kf.SI
            self._float_gains[i] = diagonal_gains(kf.K, kf.SI)
            self._s_axis[i] = float(np.trace(kf.S)) / 3.0
            self._X[:, i] = kf.x[:, 0]
            kf.x = self._X[:, i : i + 1]

    def _leave_steady(self, i: int, *, predict_p: bool = False) -> bool:
        """Back to full filtering; with predict_p, the covariance takes this step's prediction."""
        self.steady[i] = False
        self._steady_mask[i] = False
        self._steady_version += 1
        self.regular_updates[i] = 0
        kf = self.filters[i]
        kf.x = kf.x.copy()
        if predict_p:
            kf.P = self._covariances.predicted(kf.P)
        return False

    def _steady_step(
        self,
        target_ns: int,
        us: np.ndarray | None,
        zs: np.ndarray,
        *,
        zl: list[list[float]],
        seen: list[bool],
        fixed: np.ndarray,
    ) -> None:
        """filterpy's predict_steadystate + update_steadystate (x = F x + B u; y = z - H x;
        x = x + K y, with each filter's own converged gain K and innovation covariance S) for all
        drones in steady state at once, gated on the Mahalanobis distance sqrt(y' S^-1 y) like the
        per-drone path. Outliers and dropouts leave the steady state as there.
        us: (n, 3) control inputs or None; zs: (n, 3) measured positions; seen: per drone, seen with a
        finite position; zl: zs as lists. Drones whose gains are block-diagonal (all of them, as
        this filter is built) take flight/steady_floats.py's plain floats, the same bits."""
        rows, gains, s_inv = self._steady_rows()
        X = self._X
        every = rows.size == self.n
        rows_list = self._steady_rows_list
        xs = self._F @ (X if every else X[:, rows])
        oks = seen if every else [seen[i] for i in rows_list]  # seen, finite
        sq = self._innov_sq
        float_gains = self._steady_float_gains
        if float_gains is not None:
            # Every gain block-diagonal: the rest of the step in plain floats (the same bits).
            ul = None if us is None else us.tolist()
            new, accept, sqs = steady_updates(
                xs.tolist(),
                None if ul is None else (ul if every else [ul[i] for i in rows_list]),
                zl if every else [zl[i] for i in rows_list],
                oks,
                float_gains,
                half_dt2=self._half_dt2,
                dt=self._dt_s,
                gate=self.gate_chi2,
            )
            if every:
                X[:] = new
                self._innov_sq = sqs
            else:
                X[:, rows] = new
                for k, i in enumerate(rows_list):
                    sq[i] = sqs[k]
            every_accepted = all(accept)
        else:
            if us is not None:
                xs += self._B @ (us if every else us[rows]).T
            y = (zs if every else zs[rows]) - xs[:3].T  # (k, 3) innovations
            if not all(oks):
                y[~np.array(oks)] = 0.0
            yc = y[:, :, None]
            # The gate y' S^-1 y and the innovation's square in plain floats (the same products
            # summed in the same order as numpy's reduction over three elements).
            gate, nan = self.gate_chi2, math.nan
            accept = []
            for k, ((y0, y1, y2), ((w0,), (w1,), (w2,)), i) in enumerate(
                zip(y.tolist(), (s_inv @ yc).tolist(), rows_list, strict=True)
            ):
                if oks[k]:
                    accept.append(y0 * w0 + y1 * w1 + y2 * w2 <= gate)
                    sq[i] = y0 * y0 + y1 * y1 + y2 * y2
                else:
                    accept.append(False)
                    sq[i] = nan
            every_accepted = all(accept)
            if not every_accepted:
                yc = yc * np.array(accept)[:, None, None]
            if every:
                np.add(xs, (gains @ yc)[:, :, 0].T, out=X)
            else:
                xs += (gains @ yc)[:, :, 0].T
                X[:, rows] = xs
        self._all_fixed = every and every_accepted
        if every_accepted:
            if every:
                fixed.fill(True)
                self.rejects_in_row.fill(0)
            else:
                fixed[rows] = True
                self.rejects_in_row[rows] = 0
            return
        for k, i in enumerate(rows.tolist()):
            if accept[k]:
                fixed[i] = True
                self.rejects_in_row[i] = 0
            elif seen[i]:
                # An outlier: the state keeps its prediction, the covariance grows again.
                fixed[i] = False
                self._leave_steady(i, predict_p=True)
                self._rejected(i, zs[i], target_ns)
            else:
                fixed[i] = False
                self._leave_steady(i, predict_p=True)  # a dropout: the covariance must grow

    def _steady_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The drones in steady state with their gains and inverse innovation covariances,
        gathered again only when the set changes."""
        key = self._steady_version
        if key != self._steady_key:
            rows = self._steady_mask.nonzero()[0]
            self._steady_rows_list = rows.tolist()
            self._steady_key = key
            self._steady_cache = (rows, self._K[rows], self._SI[rows])
            floats = [self._float_gains[i] for i in self._steady_rows_list]
            in_floats = None not in floats and len(floats) <= STEADY_IN_FLOATS_MAX_DRONES
            self._steady_float_gains = cast(list[FloatGains], floats) if in_floats else None
        return self._steady_cache

    def position_sigma_m(self, drone: int) -> float:
        """Standard deviation of the position estimate (metres, all axes together); inf before a fix."""
        if not self.initialised[drone]:
            return float("inf")
        P = self.filters[drone].P
        return float(np.sqrt(P[0, 0] + P[1, 1] + P[2, 2]))

    def step(
        self,
        t_ns: int,
        frame: MocapFrame | None,
        accel_m_s2: np.ndarray | None = None,
        input_accel_m_s2: np.ndarray | None = None,
    ) -> None:
        """Fold in the newest frame (if it is new) and refresh the estimates and health at t_ns.

        accel_m_s2: (n, 3) the accelerations the drones were last commanded; when given, the
        extrapolation from the frame's capture time to t_ns uses them."""
        n = self.n
        fresh = frame if frame is not None and frame.seq != self._last_seq else None
        new = fresh is not None
        if fresh is not None:
            self._last_seq = fresh.seq
            target_ns = int(fresh.timestamp_ns)
        else:
            target_ns = self.filter_t_ns + self.period_ns
            if target_ns > t_ns:
                target_ns = t_ns
        if not self._have_time:
            self.filter_t_ns = target_ns
            self._have_time = new
        dt_ns = target_ns - self.filter_t_ns
        do_predict = dt_ns > 0
        if do_predict:
            # Capture-time jitter of a fraction of a millisecond is not worth a new gain (and the
            # loss of the steady state): within the tolerance the step counts as one period.
            if abs(dt_ns - self.period_ns) <= self.dt_tolerance_ns:
                dt_ns = self.period_ns
            dt_s = dt_ns * 1e-9
            if dt_s != self._dt_s:
                self._set_dt(dt_s)
                self._covariances.dt_s = dt_s
            self.filter_t_ns = target_ns
        if fresh is not None:
            zs2 = np.asarray(fresh.positions_m[:n], dtype=float)  # (n, 3)
            zl = zs2.tolist()
            # Seen with a finite position (a float x is finite exactly when x - x == 0).
            seen = [
                bool(s) and x - x == 0.0 and y - y == 0.0 and z - z == 0.0
                for s, (x, y, z) in zip(fresh.seen[:n].tolist(), zl, strict=True)
            ]
        fixed = self._fixed
        steady = self.steady
        if do_predict and self._dt_s != self._steady_dt_s:
            # A new step length: converged gains no longer apply.
            self._steady_dt_s = self._dt_s
            for j in range(n):
                if steady[j]:
                    self._leave_steady(j)
                self.regular_updates[j] = 0
        n_batched = 0
        if new and do_predict:
            n_batched = self._steady_rows()[0].size
        if n_batched == n:
            # Every drone in steady state: one batched step covers them all (and sets `fixed`
            # and the innovations of each).
            self._steady_step(target_ns, input_accel_m_s2, zs2, zl=zl, seen=seen, fixed=fixed)
        else:
            if new and self.adapt_noise:
                self._innov_sq = [math.nan] * n
            fixed.fill(False)
            batched = [False] * n
            if n_batched:
                batched = self._steady_mask.tolist()
                self._steady_step(target_ns, input_accel_m_s2, zs2, zl=zl, seen=seen, fixed=fixed)
            if new:
                zs = zs2[:, :, None]  # (n, 3, 1) for filterpy
            self._filter_each(
                target_ns=target_ns,
                new=new,
                do_predict=do_predict,
                us2=input_accel_m_s2,
                zs=zs if new else None,
                seen=seen if new else [],
                batched=batched,
            )
        if new and self.adapt_noise:
            self._adapt_noise()
        all_fixed = self._all_fixed if n_batched == n else np.count_nonzero(fixed) == n
        if all_fixed:
            self.last_fix_ns.fill(target_ns)
        else:
            self.last_fix_ns[fixed] = target_ns
        ahead_s = min(max(t_ns - self.filter_t_ns, 0), self.max_extrapolation_ns) * 1e-9
        self.ahead_s = ahead_s
        pos, vel = self.pos_m, self.vel_m_s
        fvel = self._X_vel_rows
        np.multiply(fvel, ahead_s, out=pos)
        pos += self._X_pos_rows
        np.copyto(vel, fvel)
        if accel_m_s2 is not None and ahead_s > 0.0 and np.count_nonzero(accel_m_s2):
            # Over the mocap latency the drone kept accelerating as it was told to.
            pos += (0.5 * ahead_s * ahead_s) * accel_m_s2
            vel += ahead_s * accel_m_s2
        # FRESH 0, COASTING 1, LOST 2: the number of limits the age of the last fix is past.
        h = self.health
        if all_fixed:  # every drone has the same age of fix
            age_ns = t_ns - target_ns
            h.fill((age_ns > self.coast_after_ns) + (age_ns > self.lost_after_ns))
            return
        age = t_ns - self.last_fix_ns
        np.greater(age, self.coast_after_ns, out=h, casting="unsafe")
        h += age > self.lost_after_ns
        if self._uninitialised:
            h[~self.initialised] = Health.LOST

    def _filter_each(
        self,
        *,
        target_ns: int,
        new: bool,
        do_predict: bool,
        us2: np.ndarray | None,
        zs: np.ndarray | None,
        seen: list[bool],
        batched: list[bool],
    ) -> None:
        """filterpy's own predict / update, drone by drone, for the drones not in the batched
        steady-state step."""
        us = None if us2 is None else us2[:, :, None]
        init = self.initialised.tolist()
        steady, X, fixed, gate = self.steady, self._X, self._fixed, self.gate_chi2
        for i, kf in enumerate(self.filters):
            if not init[i]:
                if new and seen[i]:
                    assert zs is not None
                    self.reset(i, zs[i, :, 0], target_ns)
                continue
            if batched[i]:
                continue
            st = steady[i]
            if do_predict:
                u = self._u0 if us is None else us[i]
                if st:
                    kf.predict_steadystate(u=u)
                else:
                    _predict(kf, u, self._covariances)
            if new and seen[i]:
                assert zs is not None
                if st:
                    kf.update_steadystate(zs[i])
                    mahalanobis = kf.mahalanobis
                else:
                    mahalanobis, self._s_axis[i] = _update(kf, zs[i], self._covariances)
                yi = kf.y[:, 0]
                self._innov_sq[i] = float(yi @ yi)
                if mahalanobis * mahalanobis > gate:
                    kf.x = kf.x_prior
                    if st:
                        st = self._leave_steady(i, predict_p=do_predict)
                    else:
                        kf.P = kf.P_prior
                    self.regular_updates[i] = 0
                    self._rejected(i, zs[i, :, 0], target_ns)
                else:
                    self.rejects_in_row[i] = 0
                    fixed[i] = True
                    if not st and do_predict:
                        self._count_regular(i)
            elif st and do_predict:
                # A dropout: the covariance must grow from here on.
                self._leave_steady(i, predict_p=True)
            elif do_predict:
                self.regular_updates[i] = 0
            if not self._steady_mask[i]:
                X[:, i] = kf.x[:, 0]


def _predict(kf: KalmanFilter, u: np.ndarray, covariances: CovarianceSteps) -> None:
    """filterpy's `KalmanFilter.predict(u)` (no fading memory: its alpha is 1), the same
    products in the same order, so the same bits; without its bookkeeping. The covariance comes
    from `covariances` (read-only, so the prior needs no copy)."""
    F = kf.F
    kf.x = dot(F, kf.x) + dot(kf.B, u)
    kf.P = covariances.predicted(kf.P)
    kf.x_prior = kf.x.copy()
    kf.P_prior = kf.P


def _update(kf: KalmanFilter, z: np.ndarray, covariances: CovarianceSteps) -> tuple[float, float]:
    """filterpy's `KalmanFilter.update(z)` for a (3, 1) measurement, the same products in the
    same order, so the same bits; returns its Mahalanobis distance as `kf.mahalanobis` does, and
    the innovation variance per axis, trace(S) / 3. What this filter never reads is left out (the
    copies of z and the posterior, the likelihoods: `kf.z`, `kf.x_post`, `kf.P_post`,
    `kf.mahalanobis` are stale after it). S, SI, K and the new P come from `covariances`."""
    S, SI, K, P, s_axis = covariances.updated(kf)
    y = z - dot(kf.H, kf.x)
    kf.x = kf.x + dot(K, y)
    kf.P = P
    kf.y, kf.S, kf.SI, kf.K = y, S, SI, K
    return math.sqrt(dot(dot(y.T, SI), y).item()), s_axis
