"""Safety conditions over the whole swarm, written once: which conditions are raised
for each drone this tick (bit flags), and which drones must stop to keep their separation. Pure
functions of arrays; the supervisor decides what to do.

Behaviour the pipeline attaches (DESIGN.md section 7): tumble -> motors off; outside the geofence ->
land in place, far outside -> motors off; link lost or battery critical -> land in place (the
setpoint stream goes on); pose stale -> hold, lost -> land blind; separation -> the later-scheduled
drone holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmplay_rt.arena import Arena


@dataclass(frozen=True)
class SafetyLimits:
    # Battery, as the firmware's `pm.vbat` log variable reports it: the cell voltage the nRF51
    # measures, passed on as it comes (crazyflie-firmware pm_stm32f4.c:273-285 pmSyslinkUpdate,
    # pmSetBatteryVoltage), so on the pad it is the resting voltage and in the air the voltage
    # under load, 0.2-0.5 V lower on a Crazyflie 2.x drawing 2-3 A. The two are judged apart:
    # - on the pad (motors off, resting): below min_battery_v a drone is not chosen for a flight.
    #   The firmware's own charge table (pm_stm32f4.c LiPoTypicalChargeCurve) puts 10 % at
    #   3.78 V and 0 % at 3.00 V; 3.65 V leaves about 8 % of 250 mAh, some 20 mAh, against the
    #   6-13 mAh of one flight out and back (10-15 s at 2-3 A), so a 3.7 V battery flies a
    #   game and one reading 3.6 V does not take off.
    min_battery_v: float = 3.65
    # - in the air (loaded): below critical_battery_v for `critical_battery_hold_s` a flying drone
    #   lands where it is. The firmware's CF2 thresholds are on the same loaded voltage: low
    #   3.2 V, critical 3.0 V, each only after 5 s below (platform_defaults_cf2.h:37-39
    #   DEFAULT_BAT_LOW_VOLTAGE, DEFAULT_BAT_CRITICAL_LOW_VOLTAGE,
    #   DEFAULT_BAT_LOW_DURATION_TO_TRIGGER_SEC; pm_stm32f4.c:306-330 lowPower after 5 s under the
    #   low voltage, 483-491 shutdown after 5 s more under the critical one): at the firmware's
    #   critical voltage the drone lands, long before the firmware's own shut-down could come.
    critical_battery_v: float = 3.0
    critical_battery_hold_s: float = 0.5
    max_tilt_fault_deg: float = 60.0  # more tilt than this is a tumble
    geofence_hard_margin_m: float = 0.3  # this far outside the geofence the motors stop
    lookahead_s: float = 0.3  # the separation guard looks this far ahead along the references


# Safety conditions (bit flags), in order of severity.
TUMBLE = 1  # tilted past max_tilt_fault_deg: motors off
FENCE_BREACH = 2  # beyond the geofence by geofence_hard_margin_m: motors off
OUTSIDE_FENCE = 4  # outside the geofence: land in place
LINK_LOST = 8  # the radio reports the link down: land in place (the firmware would too)
BATTERY_CRITICAL = 16  # below critical_battery_v: land in place
POSE_LOST = 32  # no mocap fix for long: land blind
POSE_STALE = 64  # no fresh mocap fix: hold on the prediction
# Any of these takes over the drone's flight.
TAKE_OVER = TUMBLE | FENCE_BREACH | OUTSIDE_FENCE | LINK_LOST | BATTERY_CRITICAL


def condition_flags(
    arena: Arena,
    limits: SafetyLimits,
    *,
    pos_m: np.ndarray,
    tilt_rad: np.ndarray,
    link_ok: np.ndarray,
    battery_v: np.ndarray,
    health: np.ndarray,
) -> np.ndarray:
    """(n,) int64: the safety conditions raised per drone, as the flags above (NaN battery =
    unknown, not critical; health as `estimation.Health`: 1 coasting, 2 lost)."""
    flags = condition_flag_list(
        arena,
        limits,
        pos_m=pos_m.tolist(),
        tilt_rad=tilt_rad.tolist(),
        link_ok=link_ok.tolist(),
        battery_v=battery_v.tolist(),
        health=health.tolist(),
    )
    return np.array(flags, dtype=np.int64)


def condition_flag_list(
    arena: Arena,
    limits: SafetyLimits,
    *,
    pos_m: list[list[float]],
    tilt_rad: list[float],
    link_ok: list[bool],
    battery_v: list[float],
    health: list[int],
) -> list[int]:
    """`condition_flags` on plain Python lists (the flight step's form: for a swarm of a few
    drones, a loop over floats costs a few microseconds where the array expressions cost tens).
    A NaN coordinate is outside every fence, as in the array comparison."""
    (x0, y0, z0), (x1, y1, z1) = arena.geofence_min_m.tolist(), arena.geofence_max_m.tolist()
    m = -limits.geofence_hard_margin_m  # the hard fence: the geofence grown by the margin
    hx0, hy0, hz0, hx1, hy1, hz1 = x0 + m, y0 + m, z0 + m, x1 - m, y1 - m, z1 - m
    max_tilt = math.radians(limits.max_tilt_fault_deg)
    critical = limits.critical_battery_v
    flags = []
    for (x, y, z), tilt, link, batt, h in zip(pos_m, tilt_rad, link_ok, battery_v, health, strict=True):
        f = TUMBLE if tilt > max_tilt else 0
        if not (hx0 <= x <= hx1 and hy0 <= y <= hy1 and hz0 <= z <= hz1):
            f |= FENCE_BREACH
        if not (x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1):
            f |= OUTSIDE_FENCE
        if not link:
            f |= LINK_LOST
        if batt < critical:
            f |= BATTERY_CRITICAL
        if h == 2:
            f |= POSE_LOST
        elif h == 1:
            f |= POSE_STALE
        flags.append(f)
    return flags


# The estimates are compared only once one of them is this far from its reference (metres).
ESTIMATE_CHECK_FROM_M = 0.02


def separation_yield(
    ref_pos_m: np.ndarray,
    ref_vel_m_s: np.ndarray,
    priority: np.ndarray,
    *,
    h_sep_m: float,
    v_sep_m: float,
    lookahead_s: float,
    est_pos_m: np.ndarray | None = None,
    est_vel_m_s: np.ndarray | None = None,
) -> np.ndarray:
    """For k airborne drones (rows): True where a drone's reference, looked `lookahead_s` ahead,
    comes inside both separations of another's and that other has precedence (lower priority value,
    ties by row).

    With the estimates: also True for both drones of a pair whose estimates, looked as far ahead,
    come inside both separations while they close in. The plans keep the references apart with a
    few centimetres of margin; a gust moves a drone 15-25 cm off its reference before the tilt
    limit stops it, across another's path. Both stop: the one on its plan does not fly into the
    pushed one, and the pushed one goes back to its own (stopped) reference, clear of the other's.
    Once they no longer close in, the later-scheduled one stays stopped while they are near."""
    k = len(ref_pos_m)
    if k < 2:
        return np.zeros(k, dtype=bool)
    ahead = ref_pos_m + lookahead_s * ref_vel_m_s
    d = ahead[:, None, :] - ahead[None, :, :]
    close = (np.hypot(d[..., 0], d[..., 1]) < h_sep_m) & (np.abs(d[..., 2]) < v_sep_m)
    rows = np.arange(k)
    later = (priority[:, None] > priority[None, :]) | (
        (priority[:, None] == priority[None, :]) & (rows[:, None] > rows[None, :])
    )
    conflicts: np.ndarray = (close & later).any(axis=1)
    if est_pos_m is not None and est_vel_m_s is not None:
        e = est_pos_m + lookahead_s * est_vel_m_s
        off = e - ahead
        if float(np.max(np.einsum("ij,ij->i", off, off))) < ESTIMATE_CHECK_FROM_M**2:
            # Every drone within 2 cm of its reference, looked ahead: two of them are together
            # within the plans' 4 cm margin, and the references above stand for the estimates.
            return conflicts
        near = _near_pairs(e, h_sep_m, v_sep_m)
        if not near.any():
            return conflicts  # no pair near: whether they close in does not matter (the usual case)
        closing = _closing_pairs(est_pos_m, est_vel_m_s)
        # Closing in: both stop; still near but no longer closing: the later one stays stopped.
        conflicts |= (near & (closing | later)).any(axis=1)
    return conflicts


def closing_in_on_a_neighbour(
    k: int,
    est_pos_m: np.ndarray,
    est_vel_m_s: np.ndarray,
    *,
    h_sep_m: float,
    v_sep_m: float,
    lookahead_s: float,
) -> bool:
    """Whether drone row k's estimate, looked `lookahead_s` ahead, comes inside both separations
    of another row's while the two close in (the estimates' part of `separation_yield`, for one)."""
    near = _near_pairs(est_pos_m + lookahead_s * est_vel_m_s, h_sep_m, v_sep_m)[k]
    return bool((near & _closing_pairs(est_pos_m, est_vel_m_s)[k]).any())


def _near_pairs(pos_m: np.ndarray, h_sep_m: float, v_sep_m: float) -> np.ndarray:
    """(k, k): rows i, j (i != j) inside both separations of each other."""
    d = pos_m[:, None, :] - pos_m[None, :, :]
    near: np.ndarray = (np.hypot(d[..., 0], d[..., 1]) < h_sep_m) & (np.abs(d[..., 2]) < v_sep_m)
    np.fill_diagonal(near, False)
    return near


def _closing_pairs(pos_m: np.ndarray, vel_m_s: np.ndarray) -> np.ndarray:
    """(k, k): rows i, j closing in on each other (their distance shrinking)."""
    dp = pos_m[:, None, :] - pos_m[None, :, :]
    dv = vel_m_s[:, None, :] - vel_m_s[None, :, :]
    closing: np.ndarray = (dp * dv).sum(axis=2) < 0.0
    return closing


# Verdicts in plain floats that lie within this relative distance of their threshold are left to
# the array form (its rounding may differ from the floats' by a few ulps there).
_VERDICT_MARGIN = 1e-9


def _below(sq: float, limit_sq: float) -> bool | None:
    """sq < limit_sq where a few ulps of rounding cannot change it, else None."""
    if sq < limit_sq * (1.0 - _VERDICT_MARGIN):
        return True
    if sq > limit_sq * (1.0 + _VERDICT_MARGIN):
        return False
    return None  # near the limit, or a NaN


def separation_yield_floats(
    ref_pos_m: list[list[float]],
    ref_vel_m_s: list[list[float]],
    priority: list[int],
    *,
    h_sep_m: float,
    v_sep_m: float,
    lookahead_s: float,
    est_pos_m: list[list[float]] | None = None,
    est_vel_m_s: list[list[float]] | None = None,
) -> list[bool] | None:
    """`separation_yield` on lists for a few drones, the same verdicts: None where one of them
    lies too near its threshold for plain floats to decide it as the arrays do (a norm or dot
    product within a relative 1e-9 of its limit; then call `separation_yield`)."""
    k = len(ref_pos_m)
    if k < 2:
        return [False] * k
    ahead = [
        (px + lookahead_s * vx, py + lookahead_s * vy, pz + lookahead_s * vz)
        for (px, py, pz), (vx, vy, vz) in zip(ref_pos_m, ref_vel_m_s, strict=True)
    ]
    h_sq = h_sep_m * h_sep_m
    later = [
        [priority[i] > priority[j] or (priority[i] == priority[j] and i > j) for j in range(k)]
        for i in range(k)
    ]
    conflicts = [False] * k
    for i in range(k):
        ax, ay, az = ahead[i]
        for j in range(k):
            if not later[i][j]:
                continue  # only a conflict with precedence counts here (the diagonal never)
            bx, by, bz = ahead[j]
            dx, dy = ax - bx, ay - by
            close = _below(dx * dx + dy * dy, h_sq)
            if close is None:
                return None
            if close and abs(az - bz) < v_sep_m:
                conflicts[i] = True
    if est_pos_m is None or est_vel_m_s is None:
        return conflicts
    e = [
        (px + lookahead_s * vx, py + lookahead_s * vy, pz + lookahead_s * vz)
        for (px, py, pz), (vx, vy, vz) in zip(est_pos_m, est_vel_m_s, strict=True)
    ]
    check_sq = ESTIMATE_CHECK_FROM_M**2
    all_on_reference = True
    for (ex, ey, ez), (ax, ay, az) in zip(e, ahead, strict=True):
        ox, oy, oz = ex - ax, ey - ay, ez - az
        on = _below(ox * ox + oy * oy + oz * oz, check_sq)
        if on is None:
            return None
        all_on_reference = all_on_reference and on
    if all_on_reference:
        return conflicts
    near_pairs = []
    for i in range(k):
        for j in range(k):
            if i == j:
                continue
            dx, dy = e[i][0] - e[j][0], e[i][1] - e[j][1]
            near = _below(dx * dx + dy * dy, h_sq)
            if near is None:
                return None
            if near and abs(e[i][2] - e[j][2]) < v_sep_m:
                near_pairs.append((i, j))
    for i, j in near_pairs:
        (pix, piy, piz), (pjx, pjy, pjz) = est_pos_m[i], est_pos_m[j]
        (vix, viy, viz), (vjx, vjy, vjz) = est_vel_m_s[i], est_vel_m_s[j]
        terms = ((pix - pjx) * (vix - vjx), (piy - pjy) * (viy - vjy), (piz - pjz) * (viz - vjz))
        dot = terms[0] + terms[1] + terms[2]
        # The sign of a sum of three products is certain beyond its rounding bound.
        if not abs(dot) > _VERDICT_MARGIN * (abs(terms[0]) + abs(terms[1]) + abs(terms[2])):
            return None
        if dot < 0.0 or later[i][j]:
            conflicts[i] = True
    return conflicts
