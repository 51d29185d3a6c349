"""Writes RELIABILITY.md: faults tried and survived, bad inputs tried and rejected, games soaked and
records lost.

    python tools/reliability_table.py                     # faults, bad inputs, kills, full disk, soak
    python tools/reliability_table.py --soak-games 500    # also run the full soak now (about 15 min)

The fault matrix is `swarmplay demo --faults all` (run here); the bad inputs are the cases of
tests/test_reliability_bad_inputs.py and tests/test_reliability_fuzz.py (run here with pytest, each
case counted); the soak figures come
from `tools/soak.py --out docs/figures/soak.json` (or are made now with --soak-games).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from swarmplay_rt import cli
from swarmplay_rt.faults import FAULTS

REPO = Path(__file__).resolve().parent.parent
SOAK_FILE = REPO / "docs" / "figures" / "soak.json"
MATRIX_ARGS = ["demo", "--games", "12", "--seed", "1", "--faults", "all", "--json"]


def fault_matrix() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            code = cli.main([*MATRIX_ARGS, "--records", str(Path(tmp) / "games.jsonl")])
    summary = json.loads(out.getvalue().strip().splitlines()[-1])
    summary["exit_code"] = code
    return summary


BAD_INPUT_TESTS = ("test_reliability_bad_inputs.py", "test_reliability_fuzz.py")
KILL_TESTS = ("test_reliability_records_faults.py",)


def bad_inputs() -> list[tuple[str, str]]:
    """(case, outcome) for every case of the bad-input suites, run now."""
    return pytest_cases(BAD_INPUT_TESTS, passed="rejected")


def kills() -> list[tuple[str, str]]:
    """(case, outcome) of the SIGKILL and real-full-disk tests of the records, run now."""
    return pytest_cases(KILL_TESTS, passed="survived")


def pytest_cases(files: tuple[str, ...], *, passed: str) -> list[tuple[str, str]]:
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "inputs.xml"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pytest",
                "-q",
                "-p",
                "no:cacheprovider",
                f"--junitxml={report}",
                *(str(REPO / "tests" / name) for name in files),
            ],
            cwd=REPO,
            capture_output=True,
            check=False,
        )
        cases = []
        for case in ET.parse(report).getroot().iter("testcase"):
            failed = case.find("failure") is not None or case.find("error") is not None
            skipped = case.find("skipped")
            name = case.get("name", "?")
            if "[" in name:  # a parametrised case: its id says what the bad input is
                name = name[name.index("[") + 1 : -1]
            else:
                name = name.removeprefix("test_").replace("_", " ")
            if skipped is not None:
                outcome = "skipped: " + skipped.get("message", "")
            else:
                outcome = "failed" if failed else passed
            cases.append((name, outcome))
    return cases


FULL_DISK_GAMES = 8


def full_disk() -> dict:
    """The kiosk on a real 64 KiB tmpfs, full when it starts and freed after three games: games
    lost and duplicated in the records (needs root to mount; else not run)."""
    import errno
    import os
    import re

    from swarmplay_rt.match.records import read_records

    if os.geteuid() != 0:
        return {"run": False, "why": "mounting a tmpfs needs root"}
    with tempfile.TemporaryDirectory() as tmp:
        mount = Path(tmp) / "small"
        mount.mkdir()
        subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)], check=True)
        try:
            filler = mount / "filler"
            with open(filler, "wb", buffering=0) as f:
                for size in (4096, 512, 64, 1):
                    while True:
                        try:
                            if f.write(b"x" * size) < size:
                                break
                        except OSError as exc:
                            assert exc.errno == errno.ENOSPC
                            break
            records = mount / "r.jsonl"
            argv = [sys.executable, "-u", "-m", "swarmplay_rt", "kiosk", "--sim", "--fast", "--max-games"]
            argv += [str(FULL_DISK_GAMES), "--records", str(records), "--seed", "2", "--think", "1"]
            proc = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True, cwd=REPO)
            assert proc.stdout is not None
            over = 0
            out = []
            for line in proc.stdout:
                out.append(line)
                if re.search(r"game over\s+game \d+", line):
                    over += 1
                    if over == 3:
                        filler.unlink()
            code = proc.wait(timeout=600)
            games = [r["game"] for r in read_records(records).records]
            text = "".join(out)
            return {
                "run": True,
                "command": " ".join(["swarmplay", *argv[4:]]).replace(str(records), "T/r.jsonl"),
                "exit_code": code,
                "games_asked": FULL_DISK_GAMES,
                "games_recorded": len(set(games)),
                "lost": len(set(range(1, FULL_DISK_GAMES + 1)) - set(games)),
                "duplicated": len(games) - len(set(games)),
                "operator_told": "records cannot be written (ENOSPC" in text,
                "written_again": "records are written again" in text,
            }
        finally:
            subprocess.run(["umount", "-l", str(mount)], check=False)


def _cell(text: object) -> str:
    return str(text).replace("|", "/").replace("\n", " ")


def render(
    matrix: dict,
    inputs: list[tuple[str, str]],
    soak: dict | None,
    command: str,
    *,
    killed: list[tuple[str, str]] | None = None,
    disk: dict | None = None,
) -> str:
    verdicts = {v["name"]: v for v in matrix["faults"]}
    survived = sum(v["survived"] for v in verdicts.values())
    rejected = sum(outcome == "rejected" for _, outcome in inputs)
    killed = killed or []
    kills_ok = sum(outcome == "survived" for _, outcome in killed)
    lines = [
        "# Reliability",
        "",
        f"Made by `{command}` (the soak figures by `{soak['command'] if soak else 'python tools/soak.py'}`).",
        "",
        "| | tried | passed | lost |",
        "|---|---|---|---|",
        f"| faults (survived) | {len(verdicts)} | {survived} | |",
        f"| bad inputs (rejected with exit 2 / a safe state) | {len(inputs)} | {rejected} | |",
        f"| records under SIGKILL and a real full disk (survived) | {len(killed)} | {kills_ok} | |",
    ]
    if disk and disk.get("run"):
        lines.append(
            f"| games on a real full disk (64 KiB tmpfs), recorded once | {disk['games_asked']} "
            f"| {disk['games_recorded']} | {disk['lost']} lost, {disk['duplicated']} duplicated |"
        )
    if soak:
        lost = soak["records_lost"]
        lines.append(f"| soak games (recorded) | {soak['games']} | {soak['records']} | {lost} records |")
        lines.append(
            f"| soak faults (survived, run-wide criterion) | {soak['faults_fired']} "
            f"| {soak['faults_survived']} | |"
        )
    lines += [
        f"| fault-matrix games (recorded) | {matrix['games']} | "
        f"{matrix['games'] - matrix['records_unwritten']} "
        f"| {matrix['records_dropped'] + matrix['records_unwritten']} records |",
        "",
        "A fault is **survived** when (1) it fired, (2) its defined safe behaviour was observed, and over",
        "the whole run (3) no exception escaped a loop stage or the flight stack, (4) there were zero",
        "collisions and zero geofence violations, (5) the session kept playing after the fault or ended",
        "cleanly (stopped with nothing flying), and (6) every finished game is in the records, which",
        "parse, with nothing dropped.",
        "",
        f"## Faults (`swarmplay {' '.join(MATRIX_ARGS)}`)",
        "",
        f"One session, faults one after the other at seeded times: {matrix['games']} games, "
        f"{matrix['sim_time_s']} s simulated in {matrix['wall_time_s']} s; "
        f"collisions {matrix['collisions']}, "
        f"geofence violations {matrix['geofence_violations']}, stage faults {matrix['stage_faults']}, "
        f"closest approach {matrix['min_separation_m']} m.",
        "",
        "| fault | what goes wrong | defined behaviour | fired at | observed | survived |",
        "|---|---|---|---|---|---|",
    ]
    for name, spec in FAULTS.items():
        v = verdicts.get(name)
        if v is None:
            lines.append(f"| `{name}` | {_cell(spec.summary)} | {_cell(spec.behaviour)} | not run | | no |")
            continue
        when = f"{v['fired_s']} s" if v["fired"] else "never"
        ok = "yes" if v["survived"] else "**no**: " + _cell("; ".join(v["why_not"]))
        lines.append(
            f"| `{name}` | {_cell(spec.summary)} | {_cell(spec.behaviour)} | {when} "
            f"| {_cell(v['detail'])} | {ok} |"
        )
    lines += [
        "",
        f"## Bad inputs (`pytest {' '.join('tests/' + n for n in BAD_INPUT_TESTS)}`)",
        "",
        "Each case through the real CLI: one line on standard error naming what was wrong and where,",
        "exit code 2 (`check`: exit 1 with its table for a rig that loads but cannot fly), no",
        "traceback, bounded memory; the fuzz cases mutate the real files and command-line numbers.",
        "",
        "| case | outcome |",
        "|---|---|",
    ]
    lines += [f"| {_cell(case)} | {outcome} |" for case, outcome in inputs]
    lines += [
        "",
        "## Records under kills and a real full disk "
        f"(`pytest {' '.join('tests/' + n for n in KILL_TESTS)}`)",
        "",
        "A real SIGKILL at every step of writing a record (a crash point between the system calls,",
        "`SWARMPLAY_CRASH_AT=NAME:N`), then a restart: every finished game is in the records exactly",
        "once, the game cut off once, numbering unbroken, nothing torn dropped silently. The tmpfs",
        "cases mount a real 64 KiB tmpfs (root) and fill it during a real kiosk run.",
        "",
        "| case | outcome |",
        "|---|---|",
    ]
    lines += [f"| {_cell(case)} | {outcome} |" for case, outcome in killed]
    if disk and disk.get("run"):
        lines += [
            "",
            f"Full disk, measured by this tool: `{disk['command']}` on a 64 KiB tmpfs filled before the",
            f"start and freed after game 3: exit {disk['exit_code']}, {disk['games_recorded']} of "
            f"{disk['games_asked']} games recorded, {disk['lost']} lost, {disk['duplicated']} duplicated; "
            f"the operator was told: {disk['operator_told']}; written again: {disk['written_again']}.",
        ]
    elif disk:
        lines += ["", f"Full disk: not run here ({disk['why']})."]
    if soak:
        m, loop = soak["memory"], soak["loop"]
        lines += [
            "",
            f"## Soak (`{soak['command']}`)",
            "",
            f"A simulated kiosk session of {soak['games']} games (7 drones, a learning visitor who",
            "misplaces a card 5 % of the time), the faults of the catalogue except the stop cycling one",
            "every 20-60 s of simulated time; a game that goes out of service is followed by a fresh one,",
            "as in the kiosk.",
            "",
            "| figure | value |",
            "|---|---|",
            f"| games / recorded / lost | {soak['games']} / {soak['records']} / {soak['records_lost']} |",
            f"| faults fired / survived | {soak['faults_fired']} / {soak['faults_survived']} |",
            f"| collisions / geofence violations / stage faults | {soak['collisions']} / "
            f"{soak['geofence_violations']} / {soak['stage_faults']} |",
            f"| tracked objects after warm-up ({m['warm_up_games']} games) / at the end / max | "
            f"{m['objects_after_warm_up']} / {m['objects_last']} / {m['objects_max']} |",
            f"| resident memory after warm-up / growth | {m['rss_kb_after_warm_up']} kB / "
            f"{m['rss_growth_kb']} kB |",
            f"| ticks / deadline misses (simulated clock) | {loop['ticks']} / {loop['deadline_misses']} |",
            f"| p50 / p99 tick compute at the quartiles of the run, ms (wall clock) | "
            f"{loop['p50_tick_ms_at_quartiles']} / {loop['p99_tick_ms_at_quartiles']} |",
            f"| simulated / wall time | {soak['sim_time_s']} s / {soak['wall_time_s']} s |",
            f"| games out of service, then recovered / drones put back by the attendant | "
            f"{soak.get('out_of_service_games', 'n/a')} / {soak.get('attendant_moves', 'n/a')} |",
        ]
        if soak["collisions"] or soak["geofence_violations"]:
            lines += [
                "",
                f"**Not yet clean:** the soak saw {soak['collisions']} collision(s) and "
                f"{soak['geofence_violations']} geofence violation(s). The survived criterion is run-wide,",
                "so no fault of the soak counts as survived until they are found and fixed (suspected: a",
                "drone landing in place, after a lost pose or link, next to a drone resting on a cell).",
            ]
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--soak-games", type=int, help="run the soak now with this many games")
    parser.add_argument("--out", type=Path, default=REPO / "RELIABILITY.md")
    args = parser.parse_args(argv)
    command = "python tools/reliability_table.py" + (
        f" --soak-games {args.soak_games}" if args.soak_games else ""
    )
    soak = None
    if args.soak_games:
        from swarmplay_rt.faults.soak import run_soak

        soak = run_soak(args.soak_games, 1, progress=lambda s: print(s, flush=True))
        soak["command"] = f"python tools/soak.py --games {args.soak_games} --seed 1"
        SOAK_FILE.write_text(json.dumps(soak, indent=1, sort_keys=True) + "\n")
    elif SOAK_FILE.is_file():
        soak = json.loads(SOAK_FILE.read_text())
    matrix = fault_matrix()
    inputs = bad_inputs()
    killed = kills()
    disk = full_disk()
    args.out.write_text(render(matrix, inputs, soak, command, killed=killed, disk=disk))
    print(f"wrote {args.out}")
    all_good = (
        matrix["faults_survived"] == len(FAULTS)
        and all(o == "rejected" for _, o in inputs)
        and all(o == "survived" for _, o in killed)
        and (not disk.get("run") or (disk["lost"] == 0 and disk["duplicated"] == 0))
    )
    return 0 if all_good else 1


if __name__ == "__main__":
    raise SystemExit(main())
