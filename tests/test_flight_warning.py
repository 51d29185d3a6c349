"""A drone is announced before it moves, and the demo reports how quickly the drones answer."""

from __future__ import annotations

import contextlib
import io
import json

from swarmplay_rt import cli


def test_drone_coming_cue_leads_every_take_off_by_0_8_s_and_response_is_reported():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(["demo", "--games", "1", "--seed", "3", "--json"]) == 0
    summary = json.loads(out.getvalue().strip().splitlines()[-1])
    assert summary["warning_lead_s_min"] >= 0.8
    # Hand off the board -> touchdown: at least the warning and a flight, and not forever.
    assert 0.8 + 1.5 < summary["response_s_p50"] <= summary["response_s_max"] < 15.0
