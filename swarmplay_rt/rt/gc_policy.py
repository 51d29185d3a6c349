"""Garbage-collector policy for the loop.

A full collection with numpy, scipy, filterpy and ruckig loaded takes 13-20 ms, longer than a tick.
After start-up everything long-lived is frozen into the permanent generation and automatic
collection is switched off; the only collections happen at turn boundaries, where a late tick
costs nothing in flight, and they look at the young generations only.
"""

from __future__ import annotations

import gc


def freeze_after_startup() -> None:
    """Collect once, move every surviving object out of the collector's sight, disable auto-GC."""
    gc.collect()
    gc.freeze()
    gc.disable()


def collect_at_turn_boundary() -> int:
    """Collect the young generations (objects made since start-up). Returns objects collected."""
    return gc.collect(1)


def restore() -> None:
    """Undo `freeze_after_startup` (for tests and for shutting down)."""
    gc.unfreeze()
    gc.enable()
