"""The arena: board, cells, pads, altitudes, geofence, motion limits and separation (calib/arena.toml).

World frame = mocap frame, metres, z up (docs/ARCHITECTURE.md, conventions). `load_arena(path)`
reads and checks the TOML file; `arena_from_mapping(data)` checks an already-parsed mapping (tests
and benchmarks build arenas that way). Every problem raises `InputError` naming the key and what was wrong.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from swarmplay_rt import bounded
from swarmplay_rt.errors import InputError

DEFAULT_ARENA_PATH = Path(__file__).resolve().parent.parent / "calib" / "arena.toml"

N_CELLS = 9

# Ranges outside which a value is surely a typo (a Crazyflie cannot do it, or the room is not that big).
_LIMIT_RANGES = {
    "max_velocity_m_s": (0.05, 3.0),
    "max_acceleration_m_s2": (0.1, 10.0),
    "max_jerk_m_s3": (0.5, 100.0),
}


@dataclass(frozen=True)
class Arena:
    """A checked arena. Arrays are read-only float64.

    cells_m: (9, 3) cell centres on the board surface, row k = cell k+1.
    pads_m: (P, 3) pad centres on the pad surface, row k = pad of drone k (0-based).
    """

    board_center_m: np.ndarray
    board_size_m: np.ndarray
    board_surface_z_m: float
    cells_m: np.ndarray
    pads_m: np.ndarray
    pad_radius_m: float
    cruise_altitude_m: float
    rest_offset_m: float
    touchdown_height_m: float
    touchdown_velocity_m_s: float
    geofence_min_m: np.ndarray
    geofence_max_m: np.ndarray
    max_velocity_m_s: np.ndarray
    max_acceleration_m_s2: np.ndarray
    max_jerk_m_s3: np.ndarray
    separation_horizontal_m: float
    separation_vertical_m: float
    collision_radius_m: float
    source: str = "<arena>"
    # A lower transit altitude for flights that pass no resting drone (None: none; metres).
    low_transit_altitude_m: float | None = None

    @property
    def n_pads(self) -> int:
        return int(self.pads_m.shape[0])

    def cell_center(self, cell: int) -> np.ndarray:
        """Centre of cell 1..9 on the board surface (metres)."""
        if not 1 <= cell <= N_CELLS:
            raise InputError(f"cell must be 1..9, got {cell}", source=self.source)
        centre: np.ndarray = self.cells_m[cell - 1]
        return centre

    def cruise_layers_m(self) -> np.ndarray:
        """Transit altitudes (metres): the cruise altitude, then one more every vertical separation
        plus 0.1 m (room for tracking error), up to 0.2 m below the geofence ceiling."""
        ceiling = float(self.geofence_max_m[2]) - 0.2
        layers = []
        z = self.cruise_altitude_m
        while z <= ceiling + 1e-9:
            layers.append(z)
            z += self.separation_vertical_m + 0.1
        return np.array(layers)

    def surface_z(self, xy: np.ndarray) -> np.ndarray:
        """Height of whatever a drone at (x, y) would rest on: a pad, the board, else the floor (0).

        xy: (..., 2) metres. Returns (...,) metres.
        """
        xy = np.asarray(xy, dtype=float)
        z = np.zeros(xy.shape[:-1])
        half = self.board_size_m / 2.0
        on_board = np.all(np.abs(xy - self.board_center_m) <= half, axis=-1)
        z = np.where(on_board, self.board_surface_z_m, z)
        d2 = np.sum((xy[..., None, :] - self.pads_m[:, :2]) ** 2, axis=-1)
        nearest = np.argmin(d2, axis=-1)
        on_pad = np.min(d2, axis=-1) <= self.pad_radius_m**2
        return np.where(on_pad, self.pads_m[nearest, 2], z)

    def surface_z_at(self, x: float, y: float) -> float:
        """`surface_z` of one point, in plain floats (a few hundred nanoseconds, against tens of
        microseconds for the array version on a handful of points)."""
        board, pads, r2 = self._surfaces
        bx, by, hx, hy, bz = board
        z = bz if abs(x - bx) <= hx and abs(y - by) <= hy else 0.0
        best = math.inf
        for px, py, pz in pads:
            d2 = (x - px) ** 2 + (y - py) ** 2
            if d2 < best:
                best, best_z = d2, pz
        return best_z if best <= r2 else z

    @functools.cached_property
    def _surfaces(self) -> tuple[tuple[float, ...], list[tuple[float, float, float]], float]:
        cx, cy = (float(v) for v in self.board_center_m)
        hx, hy = (float(v) / 2.0 for v in self.board_size_m)
        pads = [(float(p[0]), float(p[1]), float(p[2])) for p in self.pads_m]
        return (cx, cy, hx, hy, float(self.board_surface_z_m)), pads, float(self.pad_radius_m) ** 2

    def inside_geofence_at(self, x: float, y: float, z: float) -> bool:
        """`inside_geofence` of one point (no margin), in plain floats."""
        (x0, y0, z0), (x1, y1, z1) = self._fence
        return x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1

    @functools.cached_property
    def _fence(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return tuple(map(float, self.geofence_min_m)), tuple(map(float, self.geofence_max_m))

    def inside_geofence(self, p: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """True where the point(s) p (..., 3) lie inside the geofence shrunk by margin_m."""
        p = np.asarray(p, dtype=float)
        inside: np.ndarray = np.all(
            (p >= self.geofence_min_m + margin_m) & (p <= self.geofence_max_m - margin_m), axis=-1
        )
        return inside


def load_arena(path: str | Path = DEFAULT_ARENA_PATH) -> Arena:
    """Read and check an arena TOML file. Raises InputError on any problem."""
    path = Path(path)
    if not path.exists():
        raise InputError("arena file not found", source=str(path))
    # Bounded: a regular file of at most 256 KiB, UTF-8, nested at most 32 deep (bounded.py).
    data = bounded.load_toml(path, "arena file")
    return arena_from_mapping(data, source=str(path))


def arena_from_mapping(data: Mapping[str, Any], *, source: str = "<arena>") -> Arena:
    """Check a parsed arena mapping (the TOML layout) and build the Arena."""
    r = _Reader(data, source)
    board = r.table("board")
    center = r.vector(board, "board", "center_m", 2)
    size = r.vector(board, "board", "size_m", 2, positive=True)
    surface_z = r.number(board, "board", "surface_z_m", lo=-0.5, hi=2.0)

    cells_t = r.table("cells")
    expected = {str(k) for k in range(1, N_CELLS + 1)}
    extra = sorted(set(cells_t) - expected)
    if extra:
        raise InputError(f"[cells] has unknown keys {extra}; cells are numbered 1..9", source=source)
    cells = np.zeros((N_CELLS, 3))
    for k in range(1, N_CELLS + 1):
        xy = r.vector(cells_t, "cells", str(k), 2)
        cells[k - 1] = (xy[0], xy[1], surface_z)
        if np.any(np.abs(xy - center) > size / 2.0):
            raise InputError(f"[cells] cell {k} at {xy.tolist()} lies outside the board", source=source)

    pads_t = r.table("pads")
    pads_raw = r.get(pads_t, "pads", "positions_m")
    if not isinstance(pads_raw, list) or not pads_raw:
        raise InputError("[pads] positions_m must be a non-empty list of [x, y, z]", source=source)
    pads = np.array([r.list3(p, f"[pads] positions_m[{i}]") for i, p in enumerate(pads_raw)])
    pad_radius = r.number(pads_t, "pads", "radius_m", lo=0.01, hi=0.5)

    flight = r.table("flight")
    cruise = r.number(flight, "flight", "cruise_altitude_m", lo=0.1, hi=5.0)
    rest_offset = r.number(flight, "flight", "rest_offset_m", lo=0.0, hi=0.1)
    td_height = r.number(flight, "flight", "touchdown_height_m", lo=0.01, hi=0.5)
    td_velocity = r.number(flight, "flight", "touchdown_velocity_m_s", lo=0.05, hi=1.0)
    low_transit = None
    if "low_transit_altitude_m" in flight:
        low_transit = r.number(flight, "flight", "low_transit_altitude_m", lo=0.1, hi=5.0)

    fence = r.table("geofence")
    gmin = r.vector(fence, "geofence", "min_m", 3)
    gmax = r.vector(fence, "geofence", "max_m", 3)
    if np.any(gmax <= gmin):
        raise InputError("[geofence] max_m must exceed min_m on every axis", source=source)

    limits = r.table("limits")
    lim = {}
    for key, (lo, hi) in _LIMIT_RANGES.items():
        v = r.vector(limits, "limits", key, 3, positive=True)
        if np.any(v < lo) or np.any(v > hi):
            raise InputError(f"[limits] {key} = {v.tolist()} is out of range [{lo}, {hi}]", source=source)
        lim[key] = v
    if td_velocity > float(lim["max_velocity_m_s"][2]):
        raise InputError(
            "[flight] touchdown_velocity_m_s exceeds the vertical max_velocity_m_s", source=source
        )

    sep = r.table("separation")
    sep_h = r.number(sep, "separation", "horizontal_m", lo=0.05, hi=2.0)
    sep_v = r.number(sep, "separation", "vertical_m", lo=0.05, hi=2.0)
    coll = r.number(sep, "separation", "collision_radius_m", lo=0.02, hi=1.0)
    if coll > sep_h:
        raise InputError("[separation] collision_radius_m must not exceed horizontal_m", source=source)

    # Geometry that must hold for the planner to be safe.
    for k in range(N_CELLS):
        p = cells[k] + (0.0, 0.0, rest_offset)
        if not _inside(p, gmin, gmax) or not _inside((*p[:2], cruise), gmin, gmax):
            raise InputError(
                f"cell {k + 1} (or the cruise altitude above it) lies outside the geofence", source=source
            )
    for i, p in enumerate(pads):
        if not _inside((p[0], p[1], p[2] + rest_offset), gmin, gmax) or not _inside(
            (*p[:2], cruise), gmin, gmax
        ):
            raise InputError(
                f"pad {i + 1} (or the cruise altitude above it) lies outside the geofence", source=source
            )
        if np.all(np.abs(p[:2] - center) <= size / 2.0 + pad_radius):
            raise InputError(f"pad {i + 1} at {p[:2].tolist()} overlaps the board", source=source)
    for i in range(len(pads)):
        for j in range(i + 1, len(pads)):
            d = float(np.hypot(*(pads[i, :2] - pads[j, :2])))
            if d < sep_h:
                raise InputError(
                    f"pads {i + 1} and {j + 1} are {d:.3f} m apart, closer than [separation] horizontal_m",
                    source=source,
                )
    cell_gap = min(float(np.hypot(*(cells[i, :2] - cells[j, :2]))) for i in range(9) for j in range(i + 1, 9))
    if cell_gap < sep_h:
        raise InputError(
            f"cell centres are {cell_gap:.3f} m apart, closer than separation.horizontal_m", source=source
        )
    top = max(surface_z, float(pads[:, 2].max())) + rest_offset
    if cruise - top < sep_v:
        raise InputError(
            "[flight] cruise_altitude_m leaves less than separation.vertical_m above landed drones",
            source=source,
        )

    if low_transit is not None and not top + td_height + 0.05 <= low_transit < cruise:
        raise InputError(
            "[flight] low_transit_altitude_m must lie below cruise_altitude_m and at least "
            "touchdown_height_m + 0.05 m above the surfaces drones rest on",
            source=source,
        )

    def ro(a: np.ndarray) -> np.ndarray:
        a = np.array(a, dtype=float)
        a.setflags(write=False)
        return a

    return Arena(
        board_center_m=ro(center),
        board_size_m=ro(size),
        board_surface_z_m=surface_z,
        cells_m=ro(cells),
        pads_m=ro(pads),
        pad_radius_m=pad_radius,
        cruise_altitude_m=cruise,
        rest_offset_m=rest_offset,
        touchdown_height_m=td_height,
        touchdown_velocity_m_s=td_velocity,
        geofence_min_m=ro(gmin),
        geofence_max_m=ro(gmax),
        max_velocity_m_s=ro(lim["max_velocity_m_s"]),
        max_acceleration_m_s2=ro(lim["max_acceleration_m_s2"]),
        max_jerk_m_s3=ro(lim["max_jerk_m_s3"]),
        separation_horizontal_m=sep_h,
        separation_vertical_m=sep_v,
        collision_radius_m=coll,
        source=source,
        low_transit_altitude_m=low_transit,
    )


def _inside(p: Any, gmin: np.ndarray, gmax: np.ndarray) -> bool:
    p = np.asarray(p, dtype=float)
    return bool(np.all(p >= gmin) and np.all(p <= gmax))


class _Reader:
    """Typed access to the parsed TOML with operator-readable errors."""

    def __init__(self, data: Mapping[str, Any], source: str) -> None:
        if not isinstance(data, Mapping):
            raise InputError("arena must be a table of tables", source=source)
        self.data = data
        self.source = source

    def fail(self, message: str) -> NoReturn:
        raise InputError(message, source=self.source)

    def table(self, name: str) -> Mapping[str, Any]:
        t = self.data.get(name)
        if t is None:
            self.fail(f"missing table [{name}]")
        if not isinstance(t, Mapping):
            self.fail(f"[{name}] must be a table")
        return t

    def get(self, table: Mapping[str, Any], tname: str, key: str) -> Any:
        if key not in table:
            self.fail(f"[{tname}] is missing {key}")
        return table[key]

    def number(self, table: Mapping[str, Any], tname: str, key: str, *, lo: float, hi: float) -> float:
        v = self.get(table, tname, key)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            self.fail(f"[{tname}] {key} must be a finite number, got {v!r}")
        if not lo <= v <= hi:
            self.fail(f"[{tname}] {key} = {v} is out of range [{lo}, {hi}]")
        return float(v)

    def vector(
        self, table: Mapping[str, Any], tname: str, key: str, n: int, *, positive: bool = False
    ) -> np.ndarray:
        v = self.get(table, tname, key)
        where = f"[{tname}] {key}"
        if not isinstance(v, list) or len(v) != n:
            self.fail(f"{where} must be a list of {n} numbers, got {v!r}")
        out = np.array([self._finite(x, where) for x in v])
        if positive and np.any(out <= 0):
            self.fail(f"{where} must be positive, got {v!r}")
        return out

    def list3(self, v: Any, where: str) -> list[float]:
        if not isinstance(v, list) or len(v) != 3:
            self.fail(f"{where} must be a list of 3 numbers [x, y, z], got {v!r}")
        return [self._finite(x, where) for x in v]

    def _finite(self, x: Any, where: str) -> float:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            self.fail(f"{where} must hold finite numbers, got {x!r}")
        return float(x)
