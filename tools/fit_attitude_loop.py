"""Fit the simulator's second-order attitude response to the Crazyflie firmware's attitude loop.

    .venv/bin/python tools/fit_attitude_loop.py

Runs the port of the firmware's roll loop (swarmplay_rt/sim/attitude_loop.py) for steps of 5, 10
and 20 degrees and motor time constants of 30, 40 and 50 ms, fits theta'' = wn^2 (cmd - theta) -
2 zeta wn theta' to each, and prints the fits, the time to 63 % and the loop's limits (rate PID
output against the int16 saturation, motor commands against 0 and 65535). The constants in
swarmplay_rt/sim/crazyflie_model.py are the fit at 10 degrees and 40 ms.
"""

from __future__ import annotations

import numpy as np

from swarmplay_rt.sim.attitude_loop import firmware_step_response, fit_second_order


def main() -> int:
    print("step_deg motor_tau_ms t63_ms overshoot_% wn_rad_s zeta rms_deg peak_rate_out min_motor max_motor")
    for step in (5.0, 10.0, 20.0):
        for tau in (0.03, 0.04, 0.05):
            r = firmware_step_response(step, motor_tau_s=tau)
            t63 = float(r.t_s[np.argmax(r.roll_deg >= 0.632 * step)])
            over = 100.0 * (float(r.roll_deg.max()) / step - 1.0)
            wn, zeta, rms = fit_second_order(r, step)
            print(
                f"{step:8.0f} {tau * 1e3:12.0f} {t63 * 1e3:6.0f} {over:11.1f} {wn:8.1f} {zeta:4.2f} "
                f"{rms:7.3f} {r.peak_rate_output:13.0f} {r.min_motor_command:9.0f} {r.max_motor_command:9.0f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
