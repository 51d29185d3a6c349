"""Disturbances of the simulated rig, on demand: `--disturb NAME=VALUE[,NAME=VALUE...]`.

Names (a fixed contract), units and accepted ranges are in `KNOWN`. Without a name the simulated
rig keeps its default: the per-drone variation of sim.crazyflie_model, mocap noise 0.5 mm and one
frame (10 ms) of latency, a lossless radio without latency, a full battery.

- trim_deg: every drone flies tilted by this much when its IMU reads level (random direction per
  drone), instead of the default spread of up to 1 degree;
- draft_m_s2: a steady horizontal acceleration on airborne drones, in a random direction drawn
  for each game, with turbulence (a first-order random process, 30 % of the draft, 0.5 s);
- gust_m_s: gusts that change an airborne drone's velocity by up to this much within 0.1 s, in a
  random horizontal direction, on average one every 5 s of flight per drone;
- mocap_noise_mm: standard deviation per axis of the mocap positions;
- mocap_latency_ms: from capture to delivery; frames are still stamped as if one frame late
  (what the real adapter assumes), so any other latency is unknown to the loop;
- radio_loss: probability that a setpoint packet does not reach its drone;
- radio_latency_ms: from submit to the drone's firmware;
- mass_g: every drone this heavy;
- battery_v: every battery starts at this (open-circuit) voltage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from swarmplay_rt.errors import InputError

# name: (lowest, highest, unit)
KNOWN: dict[str, tuple[float, float, str]] = {
    "trim_deg": (0.0, 10.0, "degrees"),
    "draft_m_s2": (0.0, 3.0, "m/s^2"),
    "gust_m_s": (0.0, 3.0, "m/s"),
    "mocap_noise_mm": (0.0, 20.0, "mm"),
    "mocap_latency_ms": (0.0, 200.0, "ms"),
    "radio_loss": (0.0, 1.0, "probability"),
    "radio_latency_ms": (0.0, 500.0, "ms"),
    "mass_g": (20.0, 45.0, "g"),
    "battery_v": (3.0, 4.2, "V"),
}

DRAFT_TURBULENCE = 0.3  # of the draft, standard deviation
DRAFT_TURBULENCE_TAU_S = 0.5
GUST_MEAN_INTERVAL_S = 5.0
GUST_RISE_S = 0.1


@dataclass(frozen=True)
class Disturbances:
    """The disturbances asked for; None (or 0) = the simulated rig's default."""

    trim_deg: float | None = None
    draft_m_s2: float = 0.0
    gust_m_s: float = 0.0
    mocap_noise_mm: float | None = None
    mocap_latency_ms: float | None = None
    radio_loss: float = 0.0
    radio_latency_ms: float = 0.0
    mass_g: float | None = None
    battery_v: float | None = None

    def asked(self) -> dict[str, float]:
        """The names given and their values."""
        default = Disturbances()
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        }


def parse_disturbances(text: str, option: str = "--disturb") -> Disturbances:
    """`NAME=VALUE[,NAME=VALUE...]` -> Disturbances; an InputError naming what was wrong."""
    values: dict[str, float] = {}
    for raw_item in text.split(","):
        item = raw_item.strip()
        if not item:
            raise InputError(f"{option}: empty item in {text!r}; expected NAME=VALUE[,NAME=VALUE...]")
        name, sep, raw = item.partition("=")
        name = name.strip()
        if not sep:
            raise InputError(f"{option}: {item!r} is not NAME=VALUE")
        if name not in KNOWN:
            raise InputError(f"{option}: unknown disturbance {name!r}; known: {', '.join(KNOWN)}")
        if name in values:
            raise InputError(f"{option}: {name} given twice")
        try:
            value = float(raw)
        except ValueError:
            raise InputError(f"{option}: {name}={raw.strip()!r} is not a number") from None
        lo, hi, unit = KNOWN[name]
        if not (math.isfinite(value) and lo <= value <= hi):
            raise InputError(f"{option}: {name}={raw.strip()} out of range {lo:g}..{hi:g} {unit}")
        values[name] = value
    return Disturbances(**values)


class DisturbanceField:
    """The external accelerations of drafts and gusts over time (seeded), one period at a time."""

    def __init__(self, n_drones: int, disturbances: Disturbances, rng: np.random.Generator) -> None:
        self.n = n_drones
        self.d = disturbances
        self.rng = rng
        self.draft_dir = np.zeros(2)
        self.turbulence = np.zeros((n_drones, 2))
        self.gust_acc = np.zeros((n_drones, 2))
        self.gust_left_s = np.zeros(n_drones)
        self.gusts = 0
        self.new_game()

    @property
    def active(self) -> bool:
        return self.d.draft_m_s2 > 0.0 or self.d.gust_m_s > 0.0

    def new_game(self) -> None:
        """A new random direction of the draft (the room's air moves differently game to game)."""
        if self.d.draft_m_s2 > 0.0:
            a = self.rng.uniform(0.0, 2.0 * math.pi)
            self.draft_dir = np.array([math.cos(a), math.sin(a)])

    def acceleration(self, period_s: float, airborne: np.ndarray, out: np.ndarray) -> None:
        """Fill out (n, 3) with this period's external acceleration (zero on the ground)."""
        out[:] = 0.0
        d = self.d
        if d.draft_m_s2 > 0.0:
            keep = math.exp(-period_s / DRAFT_TURBULENCE_TAU_S)
            sigma = DRAFT_TURBULENCE * d.draft_m_s2
            self.turbulence *= keep
            self.turbulence += self.rng.normal(0.0, sigma * math.sqrt(1.0 - keep * keep), (self.n, 2))
            out[:, :2] += d.draft_m_s2 * self.draft_dir + self.turbulence
        if d.gust_m_s > 0.0:
            start = airborne & (self.gust_left_s <= 0.0)
            start &= self.rng.random(self.n) < period_s / GUST_MEAN_INTERVAL_S
            for i in np.flatnonzero(start).tolist():
                speed = self.rng.uniform(0.5, 1.0) * d.gust_m_s
                a = self.rng.uniform(0.0, 2.0 * math.pi)
                self.gust_acc[i] = speed / GUST_RISE_S * np.array([math.cos(a), math.sin(a)])
                self.gust_left_s[i] = GUST_RISE_S
                self.gusts += 1
            blowing = self.gust_left_s > 0.0
            if blowing.any():
                out[blowing, :2] += self.gust_acc[blowing]
                self.gust_left_s[blowing] -= period_s
        out[~airborne] = 0.0
