"""Board reading from the ceiling camera: calibration, the reader, the paper's baseline, debounce, rendering.

Everything here is pure: images and calibrations in, readings out. Camera devices live in
swarmplay_rt.adapters.
"""
