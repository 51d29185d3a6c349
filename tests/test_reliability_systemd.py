"""The systemd unit: restarts rate-limited where systemd reads the limits ([Unit]), the display on
loopback as the README promises, an orderly stop, a command line the real CLI accepts, and a unit
`systemd-analyze verify` passes without a word (tested where systemd-analyze exists)."""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from swarmplay_rt import cli

UNIT = Path(__file__).resolve().parent.parent / "tools" / "swarmplay-kiosk.service"


def sections(text: str) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    current = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("["):
            current = out.setdefault(line.strip("[]"), {})
            continue
        key, _, value = line.partition("=")
        assert current is not None, line
        current[key.strip()] = value.strip()
    return out


def test_restarts_are_rate_limited_where_systemd_reads_the_limits():
    unit = sections(UNIT.read_text())
    assert unit["Service"]["Restart"] == "always"
    assert int(unit["Unit"]["StartLimitIntervalSec"]) >= 60
    assert int(unit["Unit"]["StartLimitBurst"]) >= 1
    assert not any(key.startswith("StartLimit") for key in unit["Service"])  # ignored there


def test_the_display_listens_on_loopback_and_the_stop_is_orderly():
    service = sections(UNIT.read_text())["Service"]
    argv = shlex.split(service["ExecStart"])
    assert argv[0].endswith("/swarmplay") and argv[1] == "kiosk"
    host = argv[argv.index("--display-host") + 1]
    assert host in ("127.0.0.1", "::1", "localhost"), host
    assert service["KillSignal"] == "SIGTERM"
    args = cli.build_parser().parse_args(argv[1:])  # every option is one the kiosk has
    assert args.display and args.records is not None


def test_systemd_analyze_verify_is_clean(tmp_path):
    analyze = shutil.which("systemd-analyze")
    if analyze is None:
        pytest.skip("systemd-analyze is not installed here (apt-get install systemd)")
    # verify also checks that ExecStart's program exists: point it at this checkout's command.
    here = Path(sys.executable).with_name("swarmplay")
    if not here.exists():
        pytest.skip(f"{here} is not installed (pip install -e .)")
    unit = tmp_path / UNIT.name
    unit.write_text(UNIT.read_text().replace("/opt/swarmplay-rt/.venv/bin/swarmplay", str(here)))
    done = subprocess.run(
        [analyze, "verify", str(unit)], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip() == "", done.stderr  # no "Unknown key ..., ignoring"
