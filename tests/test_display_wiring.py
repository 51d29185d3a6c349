"""The display options of the commands and starting the display from them."""

from __future__ import annotations

import argparse
import json
import socket
import urllib.request

import pytest

from swarmplay_rt.display.wiring import add_display_arguments, start_display
from swarmplay_rt.errors import InputError


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_display_arguments(parser)
    return parser.parse_args(argv)


def test_without_the_flag_there_is_no_display() -> None:
    args = _args()
    assert start_display(args) is None
    assert (args.display_host, args.display_port) == ("127.0.0.1", 8321)


def test_the_flag_starts_a_server_on_loopback_and_reports_its_port() -> None:
    display = start_display(_args("--display", "--display-port", "0"))
    assert display is not None
    try:
        port = display.server.bound_port
        assert port and port != 0
        assert display.describe() == (
            f"display: visitor page http://127.0.0.1:{port}/  operator page http://127.0.0.1:{port}/operator"
        )
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/snapshot", timeout=5) as response:
            assert json.loads(response.read())["phase"] == "starting"
        assert [name for name, _ in display.stages()] == ["display"]
        assert display.cues() == [display.feed]
    finally:
        display.close()


def test_a_taken_port_is_an_operator_error() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(InputError, match=f"cannot listen on 127.0.0.1:{port}"):
            start_display(_args("--display", "--display-port", str(port)))


def test_a_port_out_of_range_is_an_operator_error() -> None:
    with pytest.raises(InputError, match="--display-port"):
        start_display(_args("--display", "--display-port", "70000"))
