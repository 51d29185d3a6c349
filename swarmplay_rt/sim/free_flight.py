"""Closed-form integration of drones clear of every surface over one latch period (many drones).

Commands are constant over a latch period, so the attitude (second order), motor and drag
recurrences of `QuadrotorPhysics._stepwise` are linear and have closed forms: powers of their step
matrices, one batched product for velocity and one cumulative sum for position, for all drones and
steps at once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from swarmplay_rt.sim.crazyflie_model import GRAVITY_M_S2
from swarmplay_rt.sim.float_steps import MOTOR_STOP_FRAC

if TYPE_CHECKING:
    from swarmplay_rt.sim.physics import QuadrotorPhysics


def powers(phys: QuadrotorPhysics, dt_s: float, steps: int) -> tuple[np.ndarray, ...]:
    """The step matrices' powers over a period of `steps` steps of dt_s (cached per physics)."""
    key = (dt_s, steps)
    got = phys._power_cache.get(key)
    if got is None:
        k = np.arange(1, steps + 1, dtype=float)
        a, b = phys.wn * phys.wn, 2.0 * phys.zeta * phys.wn
        step_matrix = np.array(
            [[1.0 - a * dt_s * dt_s, dt_s * (1.0 - b * dt_s)], [-a * dt_s, 1.0 - b * dt_s]]
        )
        att_pow = np.empty((steps, 2, 2))
        m = np.eye(2)
        for j in range(steps):
            m = step_matrix @ m
            att_pow[j] = m
        rm = (1.0 - dt_s / phys.motor_tau_s[:, None]) ** k[None, :]  # (n, steps)
        q = 1.0 - phys.drag_per_s * dt_s  # (n, 3)
        expo = np.subtract.outer(k, k)  # (steps, steps): k - j
        lower = expo >= 0.0
        weights = np.where(lower, q[:, :, None, None] ** np.maximum(expo, 0.0), 0.0) * dt_s
        qk = q[:, :, None] ** k[None, None, :]  # (n, 3, steps)
        got = (att_pow, rm, weights, qk, k * dt_s)
        phys._power_cache[key] = got
    return got


def free_flight(phys: QuadrotorPhysics, rows: np.ndarray, dt_s: float, steps: int) -> np.ndarray | None:
    """Closed-form integration of the rows that stay clear of the surface below for the whole
    period; returns the mask (over rows) of those integrated, None if there were none."""
    floor = phys._floor_z[rows]
    z0 = phys.pos_m[rows, 2]
    if not (z0 > floor).any():
        return None
    att_pow, rm_all, weights_all, qk_all, times = powers(phys, dt_s, steps)
    n = rows.size
    cmd = phys._cmd_att[rows]
    torque = phys._torque[rows]
    th0 = phys.att_rad[rows, :2]
    om0 = phys.att_rate_rad_s[rows]
    dev = th0 - cmd[:, :2]
    # (n, steps, 2): with torque the fitted loop, without it the rates carry on.
    th_on = cmd[:, None, :2] + att_pow[None, :, 0, 0, None] * dev[:, None, :]
    th_on += att_pow[None, :, 0, 1, None] * om0[:, None, :]
    om_on = att_pow[None, :, 1, 0, None] * dev[:, None, :] + att_pow[None, :, 1, 1, None] * om0[:, None, :]
    th_off = th0[:, None, :] + times[None, :, None] * om0[:, None, :]
    om_off = np.broadcast_to(om0[:, None, :], th_off.shape)
    on = torque[:, None, None]
    th = np.where(on, th_on, th_off)
    om = np.where(on, om_on, om_off)
    yaw = phys.att_rad[rows, 2][:, None] + times[None, :] * (cmd[:, 2] * torque)[:, None]
    cmd_t = phys._cmd_thrust[rows]
    rm = rm_all[rows]
    # The motor lag acts on rotor speed (thrust goes as its square): s = sqrt(thrust).
    tf = np.sqrt(phys.thrust_frac[rows])[:, None] * rm
    tf += np.sqrt(cmd_t)[:, None] * (1.0 - rm)
    tf *= tf
    off = phys.estopped[rows]
    if np.count_nonzero(off):
        tf[off] = 0.0
    stopped = (cmd_t == 0.0)[:, None] & (tf < MOTOR_STOP_FRAC)
    if np.count_nonzero(stopped):
        tf[stopped] = 0.0
    c0, s0 = np.cos(th[:, :, 0]), np.sin(th[:, :, 0])
    c1, s1 = np.cos(th[:, :, 1]), np.sin(th[:, :, 1])
    c2, s2 = np.cos(yaw), np.sin(yaw)
    bx = -s1 * c0
    by = -s0
    force = np.empty((n, steps, 3))
    force[:, :, 0] = c2 * bx - s2 * by
    force[:, :, 1] = s2 * bx + c2 * by
    force[:, :, 2] = c1 * c0
    force *= (tf * phys._thrust_to_acc[rows, None])[:, :, None]
    force += phys.ext_acc_m_s2[rows, None, :]
    force[:, :, 2] -= GRAVITY_M_S2
    # v_k = q^k v_0 + sum_j q^(k-j) F_j dt, per drone and axis.
    vel = np.einsum("nakj,nja->nka", weights_all[rows], force)
    vel += qk_all[rows].transpose(0, 2, 1) * phys.vel_m_s[rows, None, :]
    pos = np.cumsum(vel, axis=1)
    pos *= dt_s
    pos += phys.pos_m[rows, None, :]
    clear = (pos[:, :, 2] > floor[:, None]).all(axis=1) & (z0 > floor)
    if clear.all():
        done, last = rows, slice(None)
    elif np.count_nonzero(clear):
        done, last = rows[clear], clear
    else:
        return None
    phys.pos_m[done] = pos[last, -1]
    phys.vel_m_s[done] = vel[last, -1]
    phys.att_rad[done, :2] = th[last, -1]
    phys.att_rad[done, 2] = yaw[last, -1]
    phys.att_rate_rad_s[done] = om[last, -1]
    phys.thrust_frac[done] = tf[last, -1]
    phys.in_contact[done] = False
    flown: np.ndarray = clear
    return flown
