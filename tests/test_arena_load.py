"""calib/arena.toml loads, and broken arenas are refused with messages that name the problem."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from swarmplay_rt.arena import DEFAULT_ARENA_PATH, arena_from_mapping, load_arena
from swarmplay_rt.errors import InputError


def _data() -> dict:
    with DEFAULT_ARENA_PATH.open("rb") as f:
        return tomllib.load(f)


def test_default_arena_loads_with_nine_cells_and_enough_pads():
    a = load_arena()
    assert a.cells_m.shape == (9, 3)
    assert a.n_pads >= 7
    # cells are row by row: cell 1 and cell 3 share a row, cell 1 and cell 7 a column
    assert a.cell_center(1)[1] == pytest.approx(a.cell_center(3)[1])
    assert a.cell_center(1)[0] == pytest.approx(a.cell_center(7)[0])
    assert np.all(a.inside_geofence(a.cells_m))
    assert a.cruise_layers_m()[0] == pytest.approx(a.cruise_altitude_m)
    assert np.all(np.diff(a.cruise_layers_m()) > a.separation_vertical_m)


def test_surface_height_is_pad_board_or_floor():
    a = load_arena()
    z = a.surface_z(np.array([a.cells_m[4, :2], a.pads_m[0, :2], [a.pads_m[0, 0] + 0.2, 5.0]]))
    assert z.tolist() == pytest.approx([a.board_surface_z_m, a.pads_m[0, 2], 0.0])


def _broken(mutate) -> str:
    data = copy.deepcopy(_data())
    mutate(data)
    with pytest.raises(InputError) as err:
        arena_from_mapping(data, source="arena.toml")
    return str(err.value)


def test_missing_table_is_named():
    assert "[limits]" in _broken(lambda d: d.pop("limits"))


def test_missing_key_is_named():
    assert "cruise_altitude_m" in _broken(lambda d: d["flight"].pop("cruise_altitude_m"))


def test_wrong_type_is_named():
    msg = _broken(lambda d: d["separation"].__setitem__("horizontal_m", "wide"))
    assert "horizontal_m" in msg and "number" in msg


def test_out_of_range_limit_is_refused():
    msg = _broken(lambda d: d["limits"].__setitem__("max_velocity_m_s", [1.0, 1.0, 50.0]))
    assert "max_velocity_m_s" in msg and "range" in msg


def test_cell_outside_the_geofence_is_refused():
    def shrink(d):
        d["geofence"]["max_m"] = [0.2, 1.3, 2.2]

    assert "geofence" in _broken(shrink)


def test_cell_outside_the_board_is_refused():
    assert "cell 5" in _broken(lambda d: d["cells"].__setitem__("5", [2.0, 0.0]))


def test_pads_too_close_are_refused():
    def squeeze(d):
        d["pads"]["positions_m"][1] = [-0.65, -0.95, 0.05]  # 0.1 m from pad 1

    assert "pads 1 and 2" in _broken(squeeze)


def test_nan_is_refused():
    assert "finite" in _broken(lambda d: d["board"].__setitem__("center_m", [0.0, float("nan")]))


def test_unreadable_file(tmp_path: Path):
    p = tmp_path / "arena.toml"
    p.write_text("[board\n")
    with pytest.raises(InputError, match="TOML"):
        load_arena(p)
    with pytest.raises(InputError, match="not found"):
        load_arena(tmp_path / "nope.toml")
