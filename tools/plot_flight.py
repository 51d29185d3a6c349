"""Plot one simulated flight: reference, estimate and truth per axis, to a PNG.

    .venv/bin/python tools/plot_flight.py --cell 9 --drone 0 --seed 1 --out docs/figures/flight_cell9.png

A drone takes off from its pad, flies to the cell, lands, and flies home; the figure shows x, y, z
over time (reference from Ruckig, the Kalman estimate, the simulated truth), the tracking error
and the flight phases.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def fly(cell: int, drone: int, seed: int, n_drones: int):
    from swarmplay_rt.arena import load_arena
    from swarmplay_rt.flight import DronePhase
    from swarmplay_rt.sim.runner import FlightRun

    arena = load_arena()
    run = FlightRun(arena, n_drones, seed=seed, trace_drone=drone)
    run.run_s(0.3)
    s = run.stack
    if not s.fly_to_cell(drone, cell):
        raise SystemExit(f"drone {drone} cannot fly to cell {cell}")
    run.until(lambda: s.phase(drone) is DronePhase.LANDED, timeout_s=30)
    run.run_s(0.5)
    s.return_to_pad(drone)
    run.until(s.all_on_pads, timeout_s=30)
    run.run_s(0.3)
    return arena, run


def plot(arena, run, cell: int, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([r[0] for r in run.trace]) * 1e-9
    ref = np.array([r[1] for r in run.trace])
    est = np.array([r[2] for r in run.trace])
    tru = np.array([r[3] for r in run.trace])
    phases = [r[4] for r in run.trace]
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for k, name in enumerate("xyz"):
        ax = axes[k]
        ax.plot(t, ref[:, k], "k--", lw=1.2, label="reference (Ruckig)")
        ax.plot(t, est[:, k], color="tab:blue", lw=1.0, label="estimate (Kalman)")
        ax.plot(t, tru[:, k], color="tab:orange", lw=1.0, alpha=0.8, label="truth (simulation)")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    flying = np.array([p not in ("on_pad", "landed", "waiting", "down", "fault") for p in phases])
    err = np.linalg.norm(ref - tru, axis=1)
    err[~flying] = np.nan
    axes[3].plot(t, err * 100.0, color="tab:red", lw=1.0)
    axes[3].set_ylabel("|ref - truth| [cm]")
    axes[3].set_xlabel("time [s]")
    axes[3].grid(alpha=0.3)
    # phase bands
    start = 0
    for i in range(1, len(phases) + 1):
        if i == len(phases) or phases[i] != phases[start]:
            if phases[start] not in ("on_pad", "landed"):
                axes[3].axvspan(t[start], t[i - 1], alpha=0.08, color="gray")
                axes[3].text(
                    (t[start] + t[i - 1]) / 2,
                    axes[3].get_ylim()[1] * 0.85,
                    phases[start],
                    ha="center",
                    fontsize=7,
                    rotation=90,
                )
            start = i
    c = arena.cell_center(cell)
    fig.suptitle(
        f"Drone flight to cell {cell} and back (tracking RMS {run.rms_tracking_error_m() * 100:.1f} cm, "
        f"cell centre {c[0]:.2f}, {c[1]:.2f})"
    )
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cell", type=int, default=9)
    ap.add_argument("--drone", type=int, default=0, help="0-based drone index")
    ap.add_argument("--drones", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("docs/figures/flight_cell9.png"))
    args = ap.parse_args()
    arena, run = fly(args.cell, args.drone, args.seed, args.drones)
    plot(arena, run, args.cell, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
