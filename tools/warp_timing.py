#!/usr/bin/env python3
"""CPU time of the reader's warp (one `cv2.remap` through its fixed-point tables) on hard
synthetic frames at 720p and 1080p: one frame read again and again (its pixels in the cache)
against six frames in turn (most of them fetched from memory, as a new camera frame is).

    python tools/warp_timing.py [--reads 600]

OpenCV is held to one thread, so the thread's CPU time is the whole cost.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import cv2
import numpy as np

from swarmplay_rt.vision.camera_model import overhead_camera
from swarmplay_rt.vision.dataset import random_scene
from swarmplay_rt.vision.reader import BoardReader
from swarmplay_rt.vision.render import render_board


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reads", type=int, default=600)
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    for size in ((1280, 720), (1920, 1080)):
        rng = np.random.default_rng([20240, size[0]])
        cam = overhead_camera(size, tilt_x_rad=0.08, yaw_rad=0.05, dist=(-0.08, 0.0, 0.0, 0.0, 0.0))
        frames = [render_board(random_scene(rng, "hard"), cam, rng, "hard") for _ in range(6)]
        m1, m2, _ = BoardReader(cam)._maps_for(size)
        for name, count in (("one frame again and again", 1), ("six frames in turn", 6)):
            cpu = []
            for i in range(args.reads):
                frame = frames[i % count]
                c0 = time.thread_time_ns()
                cv2.remap(frame, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                cpu.append(time.thread_time_ns() - c0)
            print(f"{size[0]}x{size[1]} {name}: {statistics.median(cpu) / 1e3:.0f} us (median CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
