"""Soak: a long simulated kiosk session with faults sprinkled in (the full one behind RELIABILITY.md).

    python tools/soak.py --games 500 --seed 1 --out docs/figures/soak.json

Prints progress every 10 games and a summary; --out keeps the figures for tools/reliability_table.py.
Exit 0 when every game was recorded, nothing unsafe happened and every fired fault was survived.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from swarmplay_rt.faults.soak import run_soak, soak_lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--games", type=int, default=500, help="games to play (default 500)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--records", type=Path, help="write the game records (JSONL) here")
    parser.add_argument("--out", type=Path, help="write the soak figures (JSON) here")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = parser.parse_args(argv)
    if args.games < 1:
        parser.error("--games must be at least 1")
    result = run_soak(
        args.games, args.seed, records_path=args.records, progress=lambda s: print(s, flush=True)
    )
    result["command"] = f"python tools/soak.py --games {args.games} --seed {args.seed}" + (
        f" --out {args.out}" if args.out is not None else ""
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(json.dumps(result, sort_keys=True) if args.json else "\n".join(soak_lines(result)))
    ok = (
        result["records_lost"] == 0
        and result["records_dropped"] == 0
        and result["collisions"] == 0
        and result["geofence_violations"] == 0
        and result["stage_faults"] == 0
        and not result["faults_failed"]
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
