"""The position PID in plain floats against the same law written as array expressions.

The controller computes each drone in Python floats (cheaper than numpy's call overhead on a few
drones); the seeded demo's records and telemetry are byte for byte those of the array form, so
the two must agree bit for bit on any input, for any subset of rows.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmplay_rt.flight.control import (
    GRAVITY_M_S2,
    THRUST_FULL,
    PidGains,
    SwarmPositionController,
    attitude_response_step,
)


def _array_law(ctrl: SwarmPositionController, dt_s: float, **kw: np.ndarray) -> dict[str, np.ndarray]:
    """The law over every row at once, numpy expression by expression (the reference)."""
    g = ctrl.g
    ep = kw["ref_p"] - kw["est_p"]
    a = ctrl._kp * ep + (kw["ref_v"] - kw["est_v"]) * ctrl._kd
    a += ctrl._lag * kw["ref_j"]
    a += kw["ref_a"]
    a += g.drag_ff_per_s * kw["ref_v"]
    att = ctrl.att_model
    a[:, :2] += g.ka_xy * (kw["ref_a"][:, :2] - att[:, :2]) + g.kj_xy * (kw["ref_j"][:, :2] - att[:, 2:])
    m = kw["integrate"] * dt_s
    hover = np.minimum(
        np.maximum(ctrl.hover + (g.ki_hover_per_m_s * m) * ep[:, 2], g.min_hover_thrust_frac),
        g.max_hover_thrust_frac,
    )
    calm = np.hypot(kw["ref_a"][:, 0], kw["ref_a"][:, 1]) < g.integrate_xy_below_acc_m_s2
    calm &= kw["ref_v"][:, 0] ** 2 + kw["ref_v"][:, 1] ** 2 < g.integrate_xy_below_speed_m_s**2
    lim = g.integral_limit_xy_m_s2
    learn_xy = calm & ~ctrl.tilt_limited
    int_xy = np.minimum(np.maximum(ctrl.int_xy + ((g.ki_xy * m) * learn_xy)[:, None] * ep[:, :2], -lim), lim)
    a[:, :2] += int_xy
    fz = np.minimum(np.maximum(GRAVITY_M_S2 + a[:, 2], 0.3 * GRAVITY_M_S2), 1.8 * GRAVITY_M_S2)
    ax, ay = a[:, 0], a[:, 1]
    scale = np.minimum(fz * ctrl.tan_max_tilt / np.maximum(np.hypot(ax, ay), 1e-9), 1.0)
    ax *= scale
    ay *= scale
    a00, a01, a10, a11, b0, b1 = attitude_response_step(g.attitude_wn_rad_s, g.attitude_zeta, dt_s)
    ux, uy = ax - int_xy[:, 0], ay - int_xy[:, 1]
    model = np.column_stack(
        [
            a00 * att[:, 0] + a01 * att[:, 2] + b0 * ux,
            a00 * att[:, 1] + a01 * att[:, 3] + b0 * uy,
            a10 * att[:, 0] + a11 * att[:, 2] + b1 * ux,
            a10 * att[:, 1] + a11 * att[:, 3] + b1 * uy,
        ]
    )
    yaw = kw["yaw_rad"]
    cy, sy = np.cos(yaw), np.sin(yaw)
    abx = cy * ax + sy * ay
    aby = cy * ay - sy * ax
    f = np.sqrt(abx * abx + aby * aby + fz * fz)
    frac = np.minimum(np.maximum(hover * f / GRAVITY_M_S2, g.min_thrust_frac), g.max_thrust_frac)
    return {
        "hover": hover,
        "int_xy": int_xy,
        "att_model": model,
        "tilt_limited": scale < 1.0,
        "expected": np.column_stack([model[:, 0], model[:, 1], fz - GRAVITY_M_S2]),
        "acc": np.column_stack([ax, ay, fz - GRAVITY_M_S2]),
        "pitch": np.degrees(np.arctan2(abx, fz)),
        "roll": np.degrees(np.arcsin(np.minimum(np.maximum(-aby / f, -1.0), 1.0))),
        "thrust": (frac * THRUST_FULL).astype(np.uint16),
        "yaw_rate": np.minimum(
            np.maximum(g.yaw_gain_per_s * np.degrees(yaw), -g.max_yaw_rate_dps), g.max_yaw_rate_dps
        ),
    }


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12), scale=st.sampled_from([0.01, 0.3, 3.0]))
def test_the_float_law_is_the_array_law_bit_for_bit(seed: int, n: int, scale: float) -> None:
    rng = np.random.default_rng(seed)
    ctrl = SwarmPositionController(n, PidGains())
    ctrl.hover[:] = rng.uniform(0.3, 0.8, n)
    ctrl.int_xy[:] = rng.uniform(-1.5, 1.5, (n, 2))
    ctrl.att_model[:] = rng.normal(0.0, scale, (n, 4))
    ctrl.tilt_limited[:] = rng.random(n) < 0.3
    kw = {
        "ref_p": rng.normal(0.0, 1.0, (n, 3)),
        "est_p": rng.normal(0.0, 1.0, (n, 3)) * scale,
        "ref_v": rng.normal(0.0, scale, (n, 3)),
        "est_v": rng.normal(0.0, scale, (n, 3)),
        "ref_a": rng.normal(0.0, scale, (n, 3)),
        "ref_j": rng.normal(0.0, 10 * scale, (n, 3)),
        "yaw_rad": rng.normal(0.0, 0.5, n),
        "integrate": rng.random(n) < 0.6,
    }
    want = _array_law(ctrl, 0.01, **kw)
    rows = sorted(rng.choice(n, size=int(rng.integers(1, n + 1)), replace=False).tolist())
    out = {
        "roll_deg": np.full(n, 7.0),
        "pitch_deg": np.full(n, 7.0),
        "yaw_rate_dps": np.full(n, 7.0),
        "thrust": np.full(n, 7, dtype=np.uint16),
    }
    hover0, int0, acc0 = ctrl.hover.copy(), ctrl.int_xy.copy(), ctrl.acc_cmd.copy()
    att0 = ctrl.att_model.copy()
    ctrl.compute(dt_s=0.01, rows=rows, **kw, **out)
    other = np.setdiff1d(np.arange(n), rows)
    for got, key in [
        (ctrl.hover, "hover"),
        (ctrl.int_xy, "int_xy"),
        (ctrl.acc_cmd, "acc"),
        (ctrl.att_model, "att_model"),
        (ctrl.tilt_limited, "tilt_limited"),
        (ctrl.acc_expected, "expected"),
        (out["pitch_deg"], "pitch"),
        (out["roll_deg"], "roll"),
        (out["thrust"], "thrust"),
        (out["yaw_rate_dps"], "yaw_rate"),
    ]:
        assert got[rows].tobytes() == want[key][rows].tobytes(), key
    # Rows not asked for are left alone.
    assert ctrl.hover[other].tobytes() == hover0[other].tobytes()
    assert ctrl.int_xy[other].tobytes() == int0[other].tobytes()
    assert ctrl.acc_cmd[other].tobytes() == acc0[other].tobytes()
    assert ctrl.att_model[other].tobytes() == att0[other].tobytes()
    assert (out["thrust"][other] == 7).all() and (out["roll_deg"][other] == 7.0).all()


@settings(max_examples=300, deadline=None)
@given(
    st.floats(-3.0, 3.0),
    st.floats(0.0, 2.0 * np.pi),
    st.integers(-4, 4),
    st.sampled_from([0.5, 0.25, 1.0, 0.0]),
)
def test_the_calm_test_in_floats_is_numpys_hypot_verdict(x, angle, ulps, limit):
    """`_norm_below` decides on the square away from the limit and falls back on np.hypot near it:
    its verdict must be np.hypot's everywhere, on the limit's circle to a few ulps included."""
    from swarmplay_rt.flight.control import _norm_below

    r = limit
    for _ in range(abs(ulps)):
        r = np.nextafter(r, np.inf if ulps > 0 else -np.inf)
    points = [(x, x * 0.5), (float(r * np.cos(angle)), float(r * np.sin(angle))), (float(r), 0.0)]
    for px, py in points:
        assert _norm_below(px, py, limit) == bool(np.hypot(px, py) < limit)
    assert _norm_below(float("nan"), 0.0, limit) is False
