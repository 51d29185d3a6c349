"""Records under real faults: a real small tmpfs that fills up during play, and a real SIGKILL at
every step of writing a record. Afterwards every finished game is in the records exactly once, a
game cut off by the kill once, and nothing torn is dropped silently.

The tmpfs tests mount a 64 KiB tmpfs (root only, as in CI); elsewhere they are skipped, saying why.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from swarmplay_rt.crashpoints import ENV, POINTS
from swarmplay_rt.match.records import JsonlRecords, read_records

pytestmark = pytest.mark.slow

WAIT_S = 300.0  # a liveness bound on a shared machine, never a timing claim
GAME_OVER = re.compile(r"game over\s+game (\d+): (\w+)")


@pytest.fixture
def tmpfs(tmp_path):
    """A real 64 KiB tmpfs, mounted for the test."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root (CI runs these tests as root)")
    mount = tmp_path / "small"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def fill(directory: Path, name: str = "filler") -> Path:
    """Fill the file system of `directory` to the last byte (a real ENOSPC follows)."""
    path = directory / name
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    try:
        for size in (4096, 512, 64, 1):
            while True:
                try:
                    if os.write(fd, b"x" * size) < size:
                        break
                except OSError as exc:
                    assert exc.errno == errno.ENOSPC
                    break
    finally:
        os.close(fd)
    return path


def kiosk(records: Path, games: int, seed: int = 2) -> list[str]:
    return [
        sys.executable, "-u", "-m", "swarmplay_rt", "kiosk", "--sim", "--fast",
        "--max-games", str(games), "--records", str(records), "--seed", str(seed), "--think", "1",
    ]  # fmt: skip


def games_in(records: Path) -> list[int]:
    return [r["game"] for r in read_records(records).records]


def test_a_failed_write_on_a_real_full_disk_leaves_no_bytes_and_a_retry_writes_one_line(tmpfs):
    path = tmpfs / "r.jsonl"
    records = JsonlRecords(path)
    records.append({"game": 1, "outcome": "draw"})
    good = path.read_bytes()
    filler = fill(tmpfs)
    big = {"game": 2, "outcome": "drones", "pad": "y" * 6000}  # more than a page: a short write
    for _ in range(3):
        with pytest.raises(OSError) as failed:
            records.append(big)
        assert failed.value.errno == errno.ENOSPC
        assert path.read_bytes() == good  # truncated back: no partial bytes
    filler.unlink()
    records.append(big)
    records.close()
    assert games_in(path) == [1, 2]
    assert read_records(path).truncated_lines == []


def test_kiosk_on_a_real_full_tmpfs_records_every_game_once_when_space_comes_back(tmpfs):
    """The disk is full when the kiosk starts (as found at an exhibition) and is freed after three
    games: all 8 games end up in the records, each once, in order."""
    records = tmpfs / "r.jsonl"
    filler: Path | None = fill(tmpfs)
    proc = subprocess.Popen(kiosk(records, 8), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out: list[str] = []
    assert proc.stdout is not None
    deadline = time.monotonic() + WAIT_S
    reader = threading.Thread(target=lambda: out.extend(proc.stdout), daemon=True)  # type: ignore[arg-type]
    reader.start()
    try:
        while len([line for line in out if GAME_OVER.search(line)]) < 3:
            assert proc.poll() is None and time.monotonic() < deadline, "".join(out[-20:])
            time.sleep(0.01)
        assert filler is not None
        assert not records.exists() or games_in(records) == []  # nothing could be written so far
        filler.unlink()
        filler = None
        proc.wait(timeout=WAIT_S)
        reader.join(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if filler is not None:
            filler.unlink()
    text = "".join(out)
    assert proc.returncode == 0, text[-3000:] + proc.stderr.read()[-2000:]  # type: ignore[union-attr]
    assert "records cannot be written (ENOSPC" in text
    assert "records are written again; nothing was lost" in text
    assert games_in(records) == list(range(1, 9))
    assert read_records(records).truncated_lines == []
    assert not list(tmpfs.glob("r.jsonl.game.*"))  # every journal gone once its record was durable


def test_kiosk_ending_on_a_full_disk_loses_nothing_silently_and_a_restart_records_no_game_twice(tmpfs):
    """The disk fills after game 1 and stays full (the records file's last page still takes a few
    games): what could not be written is on standard error and in the parked journals; a restart
    with space records the journals' games once, and numbering carries on."""
    records = tmpfs / "r.jsonl"
    proc = subprocess.Popen(kiosk(records, 8), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out: list[str] = []
    assert proc.stdout is not None
    reader = threading.Thread(target=lambda: out.extend(proc.stdout), daemon=True)  # type: ignore[arg-type]
    reader.start()
    deadline = time.monotonic() + WAIT_S
    try:
        while not [line for line in out if GAME_OVER.search(line)]:
            assert proc.poll() is None and time.monotonic() < deadline, "".join(out[-20:])
            time.sleep(0.01)
        filler = fill(tmpfs)
        proc.wait(timeout=WAIT_S)
        reader.join(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    stderr = proc.stderr.read()  # type: ignore[union-attr]
    assert proc.returncode == 0, "".join(out)[-3000:] + stderr[-2000:]
    finished = {int(m.group(1)) for line in out if (m := GAME_OVER.search(line))}
    assert finished == set(range(1, 9))
    spilled = {int(m.group(1)) for m in re.finditer(r'unwritten record: \{.*?"game":(\d+)', stderr)}
    assert spilled, "the disk never refused a record: the test proved nothing"
    written = games_in(records)
    assert len(written) == len(set(written))
    assert set(written) | spilled == finished  # every game written, or printed for the log: none lost
    assert "could not be written before closing" in "".join(out)
    parked = sorted(
        int(p.name.rsplit(".", 1)[1]) for p in tmpfs.glob("r.jsonl.game.*") if p.suffix[1:].isdigit()
    )

    filler.unlink()
    again = subprocess.run(
        kiosk(records, 1, seed=3), capture_output=True, text=True, timeout=WAIT_S, check=False
    )
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-2000:]
    after = games_in(records)
    assert len(after) == len(set(after)), after  # no game twice
    assert set(parked) <= set(after)  # the parked journals' games are recorded now
    assert after[-1] == max(finished) + 1  # numbering goes on: no id of a spilled game is reused
    assert not list(tmpfs.glob("r.jsonl.game.*"))


# Each crash point, and which occurrence of it to kill at (the second game where it can be).
KILLS = [
    ("journal.tmp_written", 3),
    ("journal.renamed", 5),
    ("record.before_write", 2),
    ("record.written", 2),
    ("record.synced", 2),
    ("journal.removed", 2),
]


@pytest.mark.parametrize(("point", "nth"), KILLS, ids=[p for p, _ in KILLS])
def test_sigkill_at_every_step_of_writing_a_record(tmp_path, point, nth):
    assert point in POINTS
    records = tmp_path / "r.jsonl"
    env = dict(os.environ, **{ENV: f"{point}:{nth}"})
    first = subprocess.run(
        kiosk(records, 3), capture_output=True, text=True, timeout=WAIT_S, env=env, check=False
    )
    assert first.returncode == -9, f"the crash point {point} was not reached:\n{first.stdout[-2000:]}"
    finished = {int(m.group(1)): m.group(2) for m in GAME_OVER.finditer(first.stdout)}
    again = subprocess.run(
        kiosk(records, 1, seed=5), capture_output=True, text=True, timeout=WAIT_S, check=False
    )
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-2000:]
    read = read_records(records)
    ids = [r["game"] for r in read.records]
    assert ids == list(range(1, len(ids) + 1)), ids  # every game once, numbering unbroken
    by_id = {r["game"]: r for r in read.records}
    for game, outcome in finished.items():  # a game that finished is there with its outcome
        assert by_id[game]["outcome"] == outcome
    cut = max(finished, default=0) + 1  # the game the kill cut off: there once, whatever its fate
    assert cut in by_id
    assert by_id[cut]["outcome"] in ("interrupted", "drones", "human", "draw")
    assert read.truncated_lines == []
    assert not list(tmp_path.glob("r.jsonl.game.*")) and not (tmp_path / "r.jsonl.game").exists()


def test_sigkill_between_a_short_write_and_its_undo_keeps_the_torn_line_flagged(tmpfs):
    """The one window where torn bytes can stay: they are kept and flagged, never read as a record,
    and the next record starts on its own line."""
    path = tmpfs / "r.jsonl"
    filler = tmpfs / "filler"
    script = "\n".join(
        [
            "import os",
            "from swarmplay_rt.match.records import JsonlRecords",
            f"r = JsonlRecords({str(path)!r})",
            "r.append({'game': 1, 'outcome': 'draw'})",
            "from tests.test_reliability_records_faults import fill; fill(r.path.parent)",
            f"os.truncate({str(filler)!r}, os.path.getsize({str(filler)!r}) - 4096)",  # one page free
            "r.append({'game': 2, 'outcome': 'human', 'pad': 'y' * 9000})",
        ]
    )
    env = dict(os.environ, **{ENV: "record.short_write:1"})
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=WAIT_S, check=False
    )
    assert done.returncode == -9, done.stderr
    assert path.stat().st_size > len(b'{"game":1,"outcome":"draw"}\n')  # torn bytes stayed
    with contextlib.suppress(FileNotFoundError):
        (tmpfs / "filler").unlink()
    read = read_records(path)
    assert [r["game"] for r in read.records] == [1]
    assert read.truncated_lines == [2]
    again = JsonlRecords(path)
    assert again.repaired_tail
    again.append({"game": 3, "outcome": "drones"})
    again.close()
    read = read_records(path)
    assert [r["game"] for r in read.records] == [1, 3] and read.truncated_lines == [2]
