"""The flight package stays in small modules with one job each."""

from __future__ import annotations

from pathlib import Path

import swarmplay_rt.flight

FLIGHT_DIR = Path(swarmplay_rt.flight.__file__).parent


def test_no_flight_module_over_600_lines():
    sizes = {p.name: len(p.read_text().splitlines()) for p in FLIGHT_DIR.glob("*.py")}
    assert {"swarm.py", "missions.py", "scheduling.py", "supervisor.py"} <= sizes.keys()
    assert {name: n for name, n in sizes.items() if n > 600} == {}


def test_one_control_law():
    text = (FLIGHT_DIR / "control.py").read_text()
    assert text.count("def compute") == 1
