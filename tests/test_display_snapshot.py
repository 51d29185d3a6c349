"""The display snapshot: plain fields, validated shape, strict JSON."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from swarmplay_rt.display.snapshot import CameraStatus, DisplaySnapshot, DroneStatus, LoopStatus


def _snapshot(**changes: object) -> DisplaySnapshot:
    base = DisplaySnapshot(
        seq=3,
        t_ns=1_500_000_000,
        board=(1, 0, -1, 0, 0, 0, 0, 0, 0),
        heading_cell=5,
        heading_drone=2,
        turn="drones",
        phase="drone_turn",
        cue_kind="drone_coming",
        cue_text="Drone 2 is coming to cell 5",
        cue_seq=4,
        tally={"drones": 1, "human": 0, "draw": 2, "games": 3},
        first_mover="human",
        strategy="q_table",
        drones=(
            DroneStatus(0, "on_cell", 3.9, 0.97, True, 4.0, (0.1, 0.2, 0.0)),
            DroneStatus(1, "on_pad", math.nan, 0.0, False, math.inf, None),
        ),
        loop=LoopStatus(0.8, 2.5, 7.25, 1, 1234),
        camera=CameraStatus(("drone", "empty", "human", *("empty",) * 6), True, 33.0),
        faults=("drone 2: link lost",),
        last_records=({"game": 3, "winner": "draw", "score": math.nan},),
    )
    return dataclasses.replace(base, **changes)


def test_json_dict_is_strict_json_with_unknowns_as_null() -> None:
    text = json.dumps(_snapshot().to_json_dict(), allow_nan=False)
    data = json.loads(text)
    assert data["board"] == [1, 0, -1, 0, 0, 0, 0, 0, 0]
    assert data["heading_cell"] == 5
    assert data["cue_text"] == "Drone 2 is coming to cell 5"
    assert data["tally"] == {"drones": 1, "human": 0, "draw": 2, "games": 3}
    assert data["drones"][0]["number"] == 1
    assert data["drones"][0]["position_m"] == [0.1, 0.2, 0.0]
    assert data["drones"][1]["battery_v"] is None
    assert data["drones"][1]["mocap_age_ms"] is None
    assert data["loop"] == {"p50_ms": 0.8, "p99_ms": 2.5, "max_ms": 7.25, "overruns": 1, "ticks": 1234}
    assert data["camera"]["hand_over_board"] is True
    assert data["last_records"] == [{"game": 3, "winner": "draw", "score": None}]


def test_snapshot_is_immutable() -> None:
    snap = _snapshot()
    with pytest.raises(dataclasses.FrozenInstanceError):
        snap.seq = 9  # type: ignore[misc]


def test_defaults_make_an_empty_attract_snapshot() -> None:
    data = DisplaySnapshot(seq=0, t_ns=0).to_json_dict()
    assert data["board"] == [0] * 9
    assert data["turn"] == "none"
    assert data["cue_text"] is None
    assert data["tally"]["games"] == 0


@pytest.mark.parametrize(
    "changes",
    [
        {"board": (0,) * 8},
        {"board": (2,) + (0,) * 8},
        {"turn": "robots"},
        {"heading_cell": 0},
        {"heading_cell": 10},
    ],
)
def test_bad_shapes_are_refused_where_built(changes: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        _snapshot(**changes)


def test_live_objects_passed_in_are_copied_and_frozen() -> None:
    tally = {"drones": 1, "human": 0, "draw": 0, "games": 1}
    faults = ["drone 1: battery low"]
    record = {"game": 1}
    snap = DisplaySnapshot(seq=1, t_ns=0, tally=tally, faults=faults, last_records=(record,))  # type: ignore[arg-type]
    tally["games"] = 2
    faults.append("later")
    record["game"] = 99
    assert snap.tally["games"] == 1
    assert snap.faults == ("drone 1: battery low",)
    assert snap.last_records[0]["game"] == 1
    with pytest.raises(TypeError):
        snap.tally["games"] = 5  # type: ignore[index]
    assert dataclasses.replace(snap, seq=2).tally == {"drones": 1, "human": 0, "draw": 0, "games": 1}


def test_numpy_board_values_become_plain_ints() -> None:
    np = pytest.importorskip("numpy")
    snap = DisplaySnapshot(seq=1, t_ns=0, board=tuple(np.array([1, 0, -1, 0, 0, 0, 0, 0, 0], dtype=np.int8)))
    assert all(type(v) is int for v in snap.board)
    assert json.loads(json.dumps(snap.to_json_dict()))["board"][2] == -1
