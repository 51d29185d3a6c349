"""The loop benchmark beside the real adapters' threads: listed, run in quick mode through the
command, every condition reported, the adapters really running (figures are not asserted)."""

from __future__ import annotations

import json

from swarmplay_rt.bench.loop_adapters import CONDITIONS, N_DRONES
from swarmplay_rt.cli import main


def test_the_section_is_listed(capsys) -> None:
    assert main(["bench", "--list"]) == 0
    assert "loop_adapters: Tick loop beside the real adapters' threads" in capsys.readouterr().out


def test_quick_run_reports_every_condition_with_the_adapters_running(capsys, tmp_path) -> None:
    out_md = tmp_path / "BENCH.md"
    assert main(["bench", "--quick", "--only", "loop_adapters", "--json", "--write", str(out_md)]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["loop_adapters"]
    rows = {row["condition"]: row for row in result["rows"]}
    assert tuple(rows) == CONDITIONS
    assert {"bare", "adapters", "adapters_board"} <= set(rows)
    for row in rows.values():
        assert row["ticks"] == result["rounds"] * result["block_ticks"]
        for key in ("lateness_p50_us", "lateness_p99_us", "lateness_max_us", "overruns", "skipped_ticks"):
            assert key in row
    assert rows["bare"]["setpoints_sent"] == 0 and rows["bare"]["mocap_frames"] == 0
    for name in CONDITIONS[1:]:
        # cflib carried setpoints for every drone and the mock delivered frames, in every block
        assert rows[name]["setpoints_sent"] >= N_DRONES
        assert rows[name]["mocap_frames"] > 0
    assert rows["adapters_board"]["board_reads"] > 0 and rows["adapters_board_in_tick"]["board_reads"] > 0
    text = out_md.read_text()
    assert "## Tick loop beside the real adapters' threads" in text
    assert text.count("| bare loop |") == 1 and "board read on a worker thread" in text
