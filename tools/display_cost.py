"""What the display costs the tick loop: one simulated game with the feed and a live server.

Plays one simulated game (seed 6 unless told) with the display feed publishing to a running
DisplayServer that an event-stream client reads all along, and prints, as one JSON object, the
display stage's compute time per tick (p50 / p99 / max, microseconds) next to the flight stage's,
how many snapshots were published at which rates, and the size and serialisation time of one
snapshot's JSON on the server's side:

    python tools/display_cost.py --seed 6
"""

from __future__ import annotations

import argparse
import json
import socket
import threading
import time
from collections.abc import Sequence

from swarmplay_rt.app import SimOptions, build_sim_world
from swarmplay_rt.display.feed import DisplayFeed
from swarmplay_rt.display.server import DisplayServer
from swarmplay_rt.sim.human import HumanConfig


def _reader(port: int, stop: threading.Event, counts: list[int]) -> None:
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall(b"GET /api/events HTTP/1.0\r\n\r\n")
        sock.settimeout(0.5)
        while not stop.is_set():
            try:
                chunk = sock.recv(1 << 16)
            except TimeoutError:
                continue
            if not chunk:
                return
            counts[0] += chunk.count(b"event: snapshot")


def _us(summary) -> dict[str, float]:
    return {"p50": summary.p50_ns / 1e3, "p99": summary.p99_ns / 1e3, "max": summary.max_ns / 1e3}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=6)
    args = parser.parse_args(argv)
    published: list = []

    class Counting(DisplayServer):
        def publish(self, snapshot) -> None:
            published.append(snapshot)
            super().publish(snapshot)

    with Counting(port=0) as display:
        stop, counts = threading.Event(), [0]
        reader = threading.Thread(target=_reader, args=(display.bound_port, stop, counts), daemon=True)
        reader.start()
        feed = DisplayFeed(display, None)
        world = build_sim_world(
            SimOptions(seed=args.seed, games=1, human=HumanConfig(think_s=(0.2, 0.5), react_s=(0.1, 0.3))),
            extra_cues=[feed],
            on_event=feed.on_event,
            extra_stages=[("display", feed.stage)],
        )
        feed.attach(world)
        wall = time.perf_counter()
        world.run()
        wall = time.perf_counter() - wall
        last = published[-1]
        t0 = time.perf_counter()
        body = display.snapshot_json(last)
        serialise_us = (time.perf_counter() - t0) * 1e6
        stop.set()
        reader.join(2)
    stats = world.loop.stats
    display_stage, flight_stage = stats.stage("display"), stats.stage("flight")
    sim_s = world.clock.now_ns() / 1e9
    print(
        json.dumps(
            {
                "seed": args.seed,
                "sim_time_s": round(sim_s, 2),
                "wall_time_s": round(wall, 2),
                "snapshots": len(published),
                "snapshots_per_sim_s": round(len(published) / sim_s, 2),
                "snapshots_streamed": counts[0],
                "display_stage_us": _us(display_stage),
                "flight_stage_us": _us(flight_stage),
                "snapshot_json_bytes": len(body),
                "snapshot_json_us": round(serialise_us, 1),
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
