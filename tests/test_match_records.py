"""Game records (deterministic JSONL), the Table II report and the cue sinks."""

from __future__ import annotations

import io
import json

import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.match.cues import CueFanOut, RadioCues, TerminalCues, result_outcome, result_text
from swarmplay_rt.match.records import JsonlRecords, MemoryRecords, format_record, load_records
from swarmplay_rt.match.report import format_table_ii, table_ii
from swarmplay_rt.ports import Cue


def test_format_record_is_sorted_compact_and_rounds_floats():
    line = format_record({"b": 1.23456789, "a": [0.1 + 0.2, (1, 2)], "c": -0.0001})
    assert line == '{"a":[0.3,[1,2]],"b":1.235,"c":0.0}'
    assert format_record({"x": float("nan")}) == '{"x":null}'


def test_jsonl_records_append_and_flush_each_line(tmp_path):
    path = tmp_path / "games.jsonl"
    records = JsonlRecords(path, truncate=True)
    records.append({"game": 1, "outcome": "draw"})
    # flushed at once: a crash now would keep the line
    assert path.read_text() == '{"game":1,"outcome":"draw"}\n'
    records.append({"game": 2, "outcome": "human"})
    records.close()
    assert [r["game"] for r in load_records(path)] == [1, 2]


def test_load_records_names_the_bad_line(tmp_path):
    path = tmp_path / "bad.jsonl"
    path.write_text('{"game": 1}\nnot json\n')
    with pytest.raises(InputError, match="line 2"):
        load_records(path)


def _game(first, strategy, outcome, t):
    return {"first_mover": first, "strategy": strategy, "outcome": outcome, "durations": {"game_s": t}}


def test_table_ii_counts_and_average_times():
    records = [
        _game("drones", "rl", "drones", 60.0),
        _game("drones", "rl", "draw", 80.0),
        _game("human", "rl", "draw", 70.0),
        _game("human", "ib", "human", 30.0),
        _game("drones", "ib", "draw", 70.0),
        {"first_mover": "human", "strategy": "ib", "outcome": "interrupted", "durations": {}},
    ]
    table = table_ii(records)
    assert table["games"] == 5 and table["skipped"] == 1
    assert table["strategies"] == ["rl", "ib"]
    assert table["counts"]["drones"]["rl"] == {"drones": 1, "draw": 1, "human": 0}
    assert table["counts"]["human"]["ib"]["human"] == 1
    assert table["avg_time_s"]["by_outcome"]["rl"]["draw"] == 75.0
    assert table["avg_time_s"]["by_outcome"]["ib"]["drones"] is None
    assert table["avg_time_s"]["by_start"]["drones"]["rl"] == 70.0
    assert table["avg_time_s"]["by_strategy"]["ib"] == 50.0
    text = format_table_ii(table)
    lines = text.splitlines()
    assert "Drones first" in lines[0] and "Human first" in lines[0] and "Average time" in lines[0]
    won = next(line for line in lines if line.startswith("SwarmPlay won"))
    assert won.split("|")[1].split() == ["1", "0"]  # drones first: RL 1, IB 0
    assert "75.0" in next(line for line in lines if line.startswith("Draw"))
    assert lines[-1].startswith("5 finished games, 1 skipped")
    json.dumps(table)


def test_empty_table():
    assert "No finished games" in format_table_ii(table_ii([]))


class _Radio:
    def __init__(self):
        self.calls = []

    def set_params(self, drone, params):
        self.calls.append((drone, dict(params)))


def test_radio_cues_set_led_ring_and_buzzer_params():
    radio = _Radio()
    cues = RadioCues(radio, n_drones=3)
    cues.cue(Cue(0, "drone_coming", "Drone 2 is coming to cell 5", drone=2, cell=5))
    assert radio.calls == [
        (
            1,
            {
                "ring.effect": 7,
                "ring.solidRed": 0,
                "ring.solidGreen": 0,
                "ring.solidBlue": 200,
                "sound.effect": 12,
                "sound.freq": 880,
            },
        )
    ]
    radio.calls.clear()
    cues.cue(Cue(0, "result", result_text("human")))
    assert [d for d, _ in radio.calls] == [0, 1, 2]
    assert radio.calls[0][1]["ring.solidRed"] == 160
    assert result_outcome(result_text("drones")) == "drones"


def test_fan_out_survives_a_failing_sink():
    out = io.StringIO()

    class Broken:
        def cue(self, cue):
            raise RuntimeError("display gone")

    fan = CueFanOut([Broken(), TerminalCues(out)])
    fan.cue(Cue(1_500_000_000, "your_turn", "Your turn"))
    assert "your_turn" in out.getvalue() and "1.50 s" in out.getvalue()


def test_memory_records_text():
    mem = MemoryRecords()
    mem.append({"a": 1})
    assert mem.text() == '{"a":1}\n' and mem.records == [{"a": 1}]
