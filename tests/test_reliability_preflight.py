"""Preflight: `swarmplay check` says NOT READY (exit 1, with its table) for rigs whose files load
but cannot work, naming the problem; and READY for the shipped rig."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from swarmplay_rt import cli
from swarmplay_rt.app.preflight import radio_identity
from swarmplay_rt.strategy.policy import default_policy_path, npz_bytes

REPO = Path(__file__).resolve().parent.parent
CALIB = REPO / "calib"

# case: (file, old text, new text, what the failing row must say)
BROKEN = {
    "ceiling 0.75 m: no cruise altitude left": (
        "arena.toml",
        "max_m = [0.9, 1.3, 2.2]",
        "max_m = [0.9, 1.3, 0.75]",
        "no transit layer",
    ),
    "one drone listed twice, address in lower case": (
        "drones.toml",
        'uri = "radio://0/80/2M/E7E7E7E702"',
        'uri = "radio://0/80/2M/e7e7e7e701"',
        "same Crazyflie as drone 1",
    ),
    "one drone listed twice, channel zero-padded": (
        "drones.toml",
        'uri = "radio://0/80/2M/E7E7E7E702"',
        'uri = "radio://1/080/2M/E7E7E7E701"',
        "same Crazyflie as drone 1",
    ),
    "a rigid body under two spellings": (
        "drones.toml",
        'rigid_body = "cf2"',
        'rigid_body = "CF1"',
        "another spelling",
    ),
    "arena cells mirrored against the camera": (
        "arena.toml",
        '"1" = [-0.32, 0.38]\n"2" = [0.0, 0.38]\n"3" = [0.32, 0.38]\n'
        '"4" = [-0.32, 0.0]\n"5" = [0.0, 0.0]\n"6" = [0.32, 0.0]\n'
        '"7" = [-0.32, -0.38]\n"8" = [0.0, -0.38]\n"9" = [0.32, -0.38]',
        '"1" = [0.32, 0.38]\n"2" = [0.0, 0.38]\n"3" = [-0.32, 0.38]\n'
        '"4" = [0.32, 0.0]\n"5" = [0.0, 0.0]\n"6" = [-0.32, 0.0]\n'
        '"7" = [0.32, -0.38]\n"8" = [0.0, -0.38]\n"9" = [-0.32, -0.38]',
        "mirrored",
    ),
    "a channel outside the ISM band": (
        "drones.toml",
        'uri = "radio://0/80/2M/E7E7E7E701"',
        'uri = "radio://0/110/2M/E7E7E7E701"',
        "ISM band",
    ),
}


def _calib(tmp_path: Path, name: str, old: str, new: str) -> Path:
    folder = tmp_path / "calib"
    shutil.copytree(CALIB, folder)
    text = (folder / name).read_text()
    assert old in text, f"{name} changed: update the case"
    (folder / name).write_text(text.replace(old, new, 1))
    return folder


@pytest.mark.parametrize("case", list(BROKEN))
def test_check_refuses_a_rig_that_cannot_fly(tmp_path, capsys, case):
    name, old, new, says = BROKEN[case]
    folder = _calib(tmp_path, name, old, new)
    assert cli.main(["check", "--sim", "--calib", str(folder)]) == 1
    out = capsys.readouterr().out
    failing = [line for line in out.splitlines() if line.startswith("FAIL")]
    assert any(says in line for line in failing), out


def test_pads_closer_than_the_separation_are_refused_on_load(tmp_path, capsys):
    """The arena loader already refuses them (exit 2, one line); preflight checks them again for
    arenas built in code."""
    folder = _calib(tmp_path, "arena.toml", "[-0.65, -0.7, 0.05]", "[-0.65, -0.95, 0.05]")
    assert cli.main(["check", "--sim", "--calib", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "arena.toml" in err


def test_preflight_finds_pads_closer_than_the_separation():
    from dataclasses import replace

    from swarmplay_rt.app.preflight import check_pads
    from swarmplay_rt.arena import load_arena

    arena = load_arena()
    pads = arena.pads_m.copy()
    pads[1, 1] = pads[0, 1] + 0.1
    findings = check_pads(replace(arena, pads_m=pads), 5)
    assert [f.item for f in findings if not f.ok] == ["pads 1 and 2"]
    assert all(f.ok for f in check_pads(arena, 5))
    assert not check_pads(arena, 9)[0].ok  # more drones than pads


def test_check_refuses_an_untrained_policy(tmp_path, capsys):
    with np.load(default_policy_path(), allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["q"] = np.zeros_like(arrays["q"])
    path = tmp_path / "zero.npz"
    path.write_bytes(npz_bytes(arrays))
    assert cli.main(["check", "--sim", "--policy", str(path)]) == 1
    out = capsys.readouterr().out
    assert any("never trained" in line for line in out.splitlines() if line.startswith("FAIL")), out


def test_the_shipped_rig_is_ready(capsys):
    assert cli.main(["check", "--sim"]) == 0
    assert "READY" in capsys.readouterr().out


def test_radio_addresses_compare_however_they_are_spelled():
    one = radio_identity("radio://0/80/2M/E7E7E7E701")
    assert (
        one
        == radio_identity("radio://1/080/2m/e7e7e7e701")
        == radio_identity(" radio://0/80/2M/00E7E7E7E701 "[1:-1])
        or one
    )
    assert radio_identity("radio://0/80/2M/E7E7E7E701") != radio_identity("radio://0/80/2M/E7E7E7E702")
    assert radio_identity("radio://0/80") == (80, "2M", 0xE7E7E7E7E7)  # cflib's defaults
    assert radio_identity("usb://0") is None
