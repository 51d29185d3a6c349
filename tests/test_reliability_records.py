"""Records survive crashes and full disks: half-written lines are kept and skipped, a full disk
never stops play and loses nothing."""

from __future__ import annotations

import errno
import json

import pytest

from swarmplay_rt.errors import InputError
from swarmplay_rt.match.records import JsonlRecords, MemoryRecords, load_records, read_records
from swarmplay_rt.match.recovery import OperatorLog, ResilientRecords


def test_a_half_written_last_record_is_flagged_skipped_and_kept(tmp_path):
    path = tmp_path / "games.jsonl"
    full = json.dumps({"game": 1, "outcome": "draw"})
    cut = json.dumps({"game": 2, "outcome": "drones", "moves": [1, 2, 3]})[:25]
    path.write_text(full + "\n" + cut)
    before = path.read_bytes()
    read = read_records(path)
    assert [r["game"] for r in read.records] == [1]
    assert read.truncated_lines == [2]
    assert path.read_bytes() == before  # reading never changes the file

    records = JsonlRecords(path)  # a restarted kiosk appends
    assert records.repaired_tail
    records.append({"game": 3, "outcome": "human"})
    records.close()
    text = path.read_text()
    assert text.startswith(full + "\n" + cut + "\n")  # the cut line is kept, untouched
    read = read_records(path)
    assert [r["game"] for r in read.records] == [1, 3]
    assert read.truncated_lines == [2]
    assert [r["game"] for r in load_records(path)] == [1, 3]


def test_a_bad_line_that_is_not_a_cut_record_is_still_an_error(tmp_path):
    path = tmp_path / "games.jsonl"
    path.write_text('{"game": 1}\n[1, 2]\n')
    with pytest.raises(InputError, match="line 2"):
        load_records(path)
    path.write_text('{"game": 1}\ngarbage\n{"game": 3}\n')
    with pytest.raises(InputError, match="line 2"):
        load_records(path)


def test_a_clean_file_gets_no_extra_newline(tmp_path):
    path = tmp_path / "games.jsonl"
    path.write_text('{"game": 1}\n')
    records = JsonlRecords(path)
    assert not records.repaired_tail
    records.append({"game": 2})
    records.close()
    assert path.read_text() == '{"game": 1}\n{"game":2}\n'


class FullDisk:
    """A records port whose writes raise ENOSPC while `full` is set."""

    def __init__(self) -> None:
        self.inner = MemoryRecords()
        self.full = False
        self.attempts = 0

    def append(self, record):
        self.attempts += 1
        if self.full:
            raise OSError(errno.ENOSPC, "No space left on device")
        self.inner.append(record)

    def close(self):
        pass


def test_a_full_disk_keeps_records_in_order_tells_the_operator_and_retries():
    disk = FullDisk()
    operator = OperatorLog()
    records = ResilientRecords(disk, operator=operator, capacity=10)
    records.append({"game": 1})
    disk.full = True
    records.append({"game": 2})  # never raises
    records.append({"game": 3})
    assert [r["game"] for r in records.pending] == [2, 3]
    assert records.outages == 1
    assert any("ENOSPC" in text for text in operator.texts())
    disk.full = False
    records.append({"game": 4})
    assert not records.pending
    assert [r["game"] for r in disk.inner.records] == [1, 2, 3, 4]
    assert records.dropped == 0
    assert "written again" in operator.texts()[-1]


def test_the_buffer_is_bounded_and_says_what_it_dropped():
    disk = FullDisk()
    disk.full = True
    operator = OperatorLog()
    records = ResilientRecords(disk, operator=operator, capacity=3)
    for game in range(1, 6):
        records.append({"game": game})
    assert [r["game"] for r in records.pending] == [3, 4, 5]
    assert records.dropped == 2
    assert any("dropped" in text for text in operator.texts())
    disk.full = False
    records.close()  # close retries
    assert [r["game"] for r in disk.inner.records] == [3, 4, 5]
