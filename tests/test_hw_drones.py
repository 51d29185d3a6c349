"""calib/drones.toml: the shipped roster loads, and each kind of mistake is named in operator words."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from swarmplay_rt.drones import load_drones, parse_drones
from swarmplay_rt.errors import InputError

CALIB = Path(__file__).resolve().parent.parent / "calib" / "drones.toml"


def shipped() -> dict:
    return tomllib.loads(CALIB.read_text(encoding="utf-8"))


def test_the_shipped_roster_loads() -> None:
    config = load_drones(CALIB)
    assert [d.number for d in config.drones] == list(range(1, len(config) + 1))
    assert len(set(config.uris)) == len(config)
    assert config.mocap.type == "vicon" and config.mocap.host
    assert config.drones[0].index == 0
    assert config.radio.send_rate_hz == 100.0


def test_missing_file_and_broken_toml_are_input_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="file not found"):
        load_drones(tmp_path / "drones.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("format_version = = 1\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_drones(bad)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(format_version=2), "format_version must be 1"),
        (lambda d: d.update(drone=[]), "at least one"),
        (lambda d: d["drone"][1].update(number=1), "numbers must be 1.."),
        (lambda d: d["drone"][1].update(uri=d["drone"][0]["uri"]), "share the uri"),
        (lambda d: d["drone"][1].update(rigid_body="cf1"), "share the rigid_body"),
        (lambda d: d["drone"][0].update(uri="radio://0/200/2M/E7E7E7E701"), "channel 200"),
        (lambda d: d["drone"][0].update(uri="radio:/0/80"), "uri must look like"),
        (lambda d: d["drone"][0].update(uri="radio://0/80/3M"), "is not radio://"),
        (lambda d: d["drone"][0].update(rigid_body=""), "rigid_body must be"),
        (lambda d: d["drone"][0].update(colour="red"), "unknown setting colour"),
        (lambda d: d["mocap"].update(type="kinect"), "type must be one of"),
        (lambda d: d["mocap"].update(host=""), "host is needed"),
        (lambda d: d["radio"].update(send_rate_hz=5000), "send_rate_hz must be a number from 10 to 500"),
        (lambda d: d["battery"].update(ready_v="full"), "ready_v must be a number"),
    ],
)
def test_each_mistake_is_named(change, message: str) -> None:
    data = shipped()
    change(data)
    with pytest.raises(InputError, match=message) as info:
        parse_drones(data, source="calib/drones.toml")
    assert str(info.value).startswith("calib/drones.toml: ")


def test_mock_mocap_needs_no_host() -> None:
    data = shipped()
    data["mocap"] = {"type": "mock", "options": {"frequency": 200}}
    config = parse_drones(data)
    assert config.mocap.host == ""
    assert config.mocap.options == {"frequency": "200"}
