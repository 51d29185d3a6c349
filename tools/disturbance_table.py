"""Landing error and response time per disturbance of the simulated rig, as a Markdown table.

    .venv/bin/python tools/disturbance_table.py [--games 3] [--seed 4] [--write docs/FLIGHT.md]

Each row is one run of `swarmplay demo --games N --seed S --json --disturb ROW` (the first row
without --disturb), so any figure of the table can be remade alone with that command. Columns:
games finished, the largest landing error, the response time from the person's hand leaving the
board to the answering drone's touchdown (median and largest, where the demo reports them),
collisions, geofence exits, and whether the session went out of service. With --write the table
replaces the one between the markers in the given file.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN = "<!-- disturbance-table:begin -->"
END = "<!-- disturbance-table:end -->"

ROWS = (
    "",
    "trim_deg=2",
    "draft_m_s2=0.5",
    "draft_m_s2=1.0",
    "gust_m_s=1.0",
    "mocap_noise_mm=2",
    "mocap_noise_mm=5",
    "mocap_latency_ms=30",
    "radio_loss=0.1",
    "radio_latency_ms=30",
    "mass_g=34",
    "battery_v=3.7",
    "trim_deg=2,draft_m_s2=0.5,mocap_noise_mm=2,mocap_latency_ms=10,radio_loss=0.1,mass_g=34,battery_v=3.7",
)


def run_row(disturb: str, games: int, seed: int, timeout_s: float) -> dict:
    cmd = [sys.executable, "-m", "swarmplay_rt", "demo", "--games", str(games), "--seed", str(seed), "--json"]
    if disturb:
        cmd += ["--disturb", disturb]
    try:
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        return {"error": f"no result within {timeout_s:.0f} s"}
    lines = done.stdout.strip().splitlines()
    if not lines or not lines[-1].startswith("{"):
        tail = done.stderr.strip().splitlines()
        return {"error": tail[-1] if tail else f"exit {done.returncode}"}
    return json.loads(lines[-1])


def _mm(value: float | None) -> str:
    return "n/a" if value is None else f"{value * 1000:.0f} mm"


def _s(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f} s"


def table(results: list[tuple[str, dict]], games: int, seed: int) -> str:
    lines = [
        f"`swarmplay demo --games {games} --seed {seed} --json --disturb ROW`, one run per row:",
        "",
        "| --disturb | games | max landing error | response p50 | response max | collisions "
        "| geofence exits | out of service |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for disturb, r in results:
        name = f"`{disturb}`" if disturb else "(none)"
        if "error" in r:
            lines.append(f"| {name} | - | - | - | - | - | - | {r['error']} |")
            continue
        lines.append(
            f"| {name} | {r.get('games')} | {_mm(r.get('max_landing_error_m'))} "
            f"| {_s(r.get('response_s_p50'))} | {_s(r.get('response_s_max'))} | {r.get('collisions')} "
            f"| {r.get('geofence_violations')} | {'yes' if r.get('out_of_service') else 'no'} |"
        )
    return "\n".join(lines)


def write_into(path: Path, text: str) -> None:
    doc = path.read_text()
    if BEGIN not in doc or END not in doc:
        raise SystemExit(f"{path}: no {BEGIN} ... {END} markers to write the table between")
    head, rest = doc.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--games", type=int, default=3)
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument("--timeout", type=float, default=900.0, metavar="S", help="per row (default 900)")
    parser.add_argument("--only", metavar="ROW", action="append", help="run just these rows")
    parser.add_argument("--write", type=Path, metavar="FILE", help="put the table into FILE between markers")
    args = parser.parse_args()
    rows = args.only if args.only else list(ROWS)
    results = []
    for disturb in rows:
        start = time.monotonic()
        r = run_row(disturb, args.games, args.seed, args.timeout)
        print(f"{disturb or '(none)'}: {time.monotonic() - start:.0f} s", file=sys.stderr)
        results.append((disturb, r))
    text = table(results, args.games, args.seed)
    print(text)
    if args.write:
        write_into(args.write, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
