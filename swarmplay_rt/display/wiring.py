"""The display for a command: its options, and one call to start it and hook it to a session.

add_display_arguments(parser)                 # --display, --display-host, --display-port
...
display = start_display(args)                 # None without --display; InputError if the port is taken
world = build_sim_world(options, extra_cues=display.cues(), extra_stages=display.stages())
display.show(world.session, world.flight, link=lambda: world.context.link,
             loop_stats=lambda: world.loop.stats)
print(display.describe(), file=sys.stderr)
try:
    world.run()
finally:
    display.close()
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from swarmplay_rt.display.feed import DEFAULT_TELEMETRY_PERIOD_NS, DisplayFeed
from swarmplay_rt.display.server import DEFAULT_HOST, DEFAULT_PORT, DisplayServer
from swarmplay_rt.display.session_view import SessionView
from swarmplay_rt.errors import InputError


def add_display_arguments(parser: argparse.ArgumentParser) -> None:
    """The display options shared by `demo` and `kiosk`."""
    parser.add_argument(
        "--display",
        action="store_true",
        help="serve the visitor page (/) and the operator page (/operator) while playing",
    )
    parser.add_argument(
        "--display-host",
        default=DEFAULT_HOST,
        metavar="ADDR",
        help=f"address the display listens on (default {DEFAULT_HOST}: this machine only)",
    )
    parser.add_argument(
        "--display-port",
        type=int,
        default=DEFAULT_PORT,
        metavar="PORT",
        help=f"port of the display (default {DEFAULT_PORT}; 0 picks a free one)",
    )


class RunningDisplay:
    """A started DisplayServer and the DisplayFeed that publishes to it from the loop."""

    def __init__(self, server: DisplayServer, feed: DisplayFeed) -> None:
        self.server = server
        self.feed = feed

    def cues(self) -> list[Any]:
        """The cue sinks to add to the session's cues."""
        return [self.feed]

    def stages(self) -> list[tuple[str, Callable[[Any], None]]]:
        """The loop stages to add after the others."""
        return [("display", self.feed.stage)]

    def show(
        self,
        session: Any,
        flight: Any,
        *,
        link: Callable[[], Any] | None = None,
        loop_stats: Callable[[], Any] | None = None,
    ) -> SessionView:
        """Point the feed at the session (once it is built)."""
        view = SessionView(session, flight, link=link, loop_stats=loop_stats)
        self.feed.bind(view.fields, view.change_key)
        return view

    def describe(self) -> str:
        return f"display: visitor page {self.server.url()}  operator page {self.server.url('operator')}"

    def close(self) -> None:
        self.server.stop()


def start_display(
    args: argparse.Namespace, *, telemetry_period_ns: int = DEFAULT_TELEMETRY_PERIOD_NS
) -> RunningDisplay | None:
    """Start the display if `--display` was given; None otherwise."""
    if not getattr(args, "display", False):
        return None
    host = str(args.display_host)
    port = int(args.display_port)
    if not 0 <= port <= 65535:
        raise InputError(f"--display-port must be 0..65535, got {port}")
    server = DisplayServer(host, port)
    try:
        server.start()
    except OSError as exc:
        raise InputError(
            f"the display cannot listen on {host}:{port} ({exc.strerror or exc}); "
            "choose another --display-port (0 picks a free one)"
        ) from None
    return RunningDisplay(server, DisplayFeed(server, telemetry_period_ns=telemetry_period_ns))
