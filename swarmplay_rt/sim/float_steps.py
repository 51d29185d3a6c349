"""One drone's physics steps in plain floats: the recurrence of `QuadrotorPhysics._stepwise`
(sim.physics) for a handful of drones, where numpy's per-call cost on tiny arrays would dominate."""

from __future__ import annotations

import math
from collections.abc import Sequence

from swarmplay_rt.sim.crazyflie_model import GRAVITY_M_S2

# A motor commanded to zero thrust has stopped once it spins this slowly (fraction of full thrust).
MOTOR_STOP_FRAC = 1e-3
# A resting drone's roll and pitch this close to level are level (radians).
LEVEL_REST_RAD = 1e-6


# One drone's state in plain floats: position, velocity, attitude (3), attitude rates (2),
# thrust fraction, in contact.
FloatState = tuple[Sequence[float], Sequence[float], Sequence[float], Sequence[float], float, bool]
# What drives it over a period: attitude targets (3), torque on, thrust target, thrust to
# acceleration, external acceleration (3), drag (3), e-stopped, floor height, dt over the motor
# time constant.
FloatDrive = tuple[Sequence[float], bool, float, float, Sequence[float], Sequence[float], bool, float, float]


def steps_in_floats(
    state: FloatState, drive: FloatDrive, timing: tuple[float, float, float, int]
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...], float, bool]:
    """`steps` physics steps of one drone in plain floats (the recurrence of
    `QuadrotorPhysics._stepwise`); timing is (wn^2, 2 zeta wn, dt_s, steps). Returns the new
    state (as tuples)."""
    pos, vel, att, rate, thrust_frac, below = state
    cmd_att, torque, cmd_t, t2a, ext, drag, off, floor, km = drive
    a, b, dt_s, steps = timing
    px, py, pz = pos
    vx, vy, vz = vel
    roll, pitch, yaw = att
    wr, wp = rate
    cmd_roll, cmd_pitch, cmd_yaw = cmd_att
    if not torque:
        cmd_yaw = 0.0
    rotor = math.sqrt(thrust_frac)  # the lag acts on rotor speed
    tf = rotor * rotor
    cmd_rotor = math.sqrt(cmd_t)
    stopping = cmd_t == 0.0
    ex, ey, ez = ext
    dx, dy, dz_ = drag
    g = GRAVITY_M_S2
    cos, sin = math.cos, math.sin
    yaw_step = cmd_yaw * dt_s
    # Not turning (yaw_step +-0): the first step's sum is the yaw of every later one, bit for
    # bit (y + 0 == y, and the sign of a zero is settled by then), so its sine and cosine are
    # taken once.
    turning = yaw_step != 0.0
    if steps and not turning:
        yaw += yaw_step
        c2, s2 = cos(yaw), sin(yaw)
    for _ in range(steps):
        if torque:
            wr += (a * (cmd_roll - roll) - b * wr) * dt_s
            wp += (a * (cmd_pitch - pitch) - b * wp) * dt_s
        roll += wr * dt_s
        pitch += wp * dt_s
        if turning:
            yaw += yaw_step
            c2, s2 = cos(yaw), sin(yaw)
        rotor += (cmd_rotor - rotor) * km
        tf = rotor * rotor
        if off or (stopping and tf < MOTOR_STOP_FRAC):
            rotor = tf = 0.0
        c0, s0 = cos(roll), sin(roll)
        c1, s1 = cos(pitch), sin(pitch)
        bx = -s1 * c0
        by = -s0
        up = c1 * c0
        thrust_acc = tf * t2a
        vx += ((c2 * bx - s2 * by) * thrust_acc + ex - dx * vx) * dt_s
        vy += ((s2 * bx + c2 * by) * thrust_acc + ey - dy * vy) * dt_s
        vz += (up * thrust_acc + ez - g - dz_ * vz) * dt_s
        px += vx * dt_s
        py += vy * dt_s
        pz += vz * dt_s
        below = pz <= floor
        if below:
            pz = floor
            if vz < 0.0:
                vz = 0.0
            if thrust_acc * up <= g:  # resting: stops and settles level
                vx = vy = vz = 0.0
                wr = wp = 0.0
                roll *= 0.9
                pitch *= 0.9
                if abs(roll) < LEVEL_REST_RAD:
                    roll = 0.0
                if abs(pitch) < LEVEL_REST_RAD:
                    pitch = 0.0
    return (px, py, pz), (vx, vy, vz), (roll, pitch, yaw), (wr, wp), tf, below
