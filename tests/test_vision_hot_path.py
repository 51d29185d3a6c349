"""The reader's hot path computes exactly what the plain numpy expressions it replaces compute
(bit for bit, so no reading can change): the 90th percentile, means, the hand test's colour
profiles along the grid's edges, grey and colour, along and across."""

from __future__ import annotations

import numpy as np
import pytest

from swarmplay_rt.vision import hands
from swarmplay_rt.vision.arrays import mean, percentile


def _reference_profile(top, white, valid, where):
    """The hand test's band profile as first written: plain numpy on the (rows, columns, channels)
    region, reduced over its short side."""
    if top.ndim == 2:
        top = top[..., None]
    region = top[where].astype(np.float32) * (255.0 / white[where])[..., None]
    axis = 1 if where[1].stop - where[1].start < where[0].stop - where[0].start else 0
    prof = region.mean(axis=axis)
    good = valid[where].all(axis=axis)
    n = len(prof) // hands.BIN_PX
    prof = prof[: n * hands.BIN_PX].reshape(n, hands.BIN_PX, -1).mean(axis=1)
    good = good[: n * hands.BIN_PX].reshape(n, hands.BIN_PX).all(axis=1)
    return prof, good


@pytest.mark.parametrize("channels", [1, 3])
def test_edge_profiles_are_the_plain_numpy_ones_bit_for_bit(channels: int) -> None:
    rng = np.random.default_rng(7)
    for _ in range(60):
        h, w = (int(v) for v in rng.integers(60, 300, 2))
        shape = (h, w) if channels == 1 else (h, w, channels)
        top = rng.integers(0, 256, shape, dtype=np.uint8)
        white = rng.uniform(8, 255, (h, w)).astype(np.float32)
        valid = rng.random((h, w)) > 0.05
        thick, length = int(rng.integers(2, 14)), int(rng.integers(20, min(h, w)))
        y0, x0 = int(rng.integers(0, h - thick)), int(rng.integers(0, w - length))
        along = (slice(y0, y0 + thick), slice(x0, x0 + length))  # a top or bottom edge's band
        x1, y1 = int(rng.integers(0, w - thick)), int(rng.integers(0, h - length))
        across = (slice(y1, y1 + length), slice(x1, x1 + thick))  # a left or right edge's band
        for where, is_across in ((along, False), (across, True)):
            prof, good = hands._profile(top, white, valid, where, is_across)
            want_prof, want_good = _reference_profile(top, white, valid, where)
            assert prof.dtype == want_prof.dtype and prof.shape == want_prof.shape
            assert np.array_equal(prof, want_prof)  # exact: not a single last bit differs
            assert np.array_equal(good, want_good)


def test_percentile_is_numpys_linear_percentile() -> None:
    rng = np.random.default_rng(3)
    for k in range(2000):
        n = int(rng.integers(1, 3000))
        values = rng.integers(0, 256, n, dtype=np.uint8)
        if k % 2:  # bunched up, as a board's greys are: many ties between the two order statistics
            values = np.clip(rng.normal(200, 30, n), 0, 255).astype(np.uint8)
        q = float(rng.choice([90.0, 50.0, 10.0, 99.5, float(rng.uniform(0, 100))]))
        assert percentile(values.reshape(1, -1), q) == float(np.percentile(values, q))


def test_mean_is_numpys_mean() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        shape = tuple(int(v) for v in rng.integers(1, 40, 3))
        values = (rng.random(shape) * 300).astype(np.float32)
        for axis in range(3):
            got, want = mean(values, axis), values.mean(axis=axis)
            assert got.dtype == want.dtype and np.array_equal(got, want)


def _reference_deviates(prof, good, window, threshold):
    """Bins off their running median along the edge, with numpy's median, in each channel and,
    of a colour profile (BGR), in hue: red less blue."""
    if prof.shape[1] == 3:
        prof = np.column_stack((prof, prof[:, 2] - prof[:, 0]))
    n = len(prof)
    window = max(3, min(window, n))
    full = np.median(np.lib.stride_tricks.sliding_window_view(prof, window, axis=0), axis=-1)
    index = np.clip(np.arange(n) - window // 2, 0, n - window)
    return (np.abs(prof - full[index]).max(axis=1) > threshold) & good


def test_deviations_from_the_running_median_are_numpys() -> None:
    rng = np.random.default_rng(11)
    for k in range(300):
        n, channels, window = int(rng.integers(3, 70)), int(rng.choice([1, 3])), int(rng.integers(2, 40))
        prof = (rng.random((n, channels)) * 255).astype(np.float32)
        if k % 3 == 0:  # a board's profile: mostly one level, ties in the windows
            prof = np.round(prof / 64) * 64
        good = rng.random(n) > 0.1
        threshold = float(rng.uniform(5, 60))
        along, w = np.ascontiguousarray(prof.T), max(3, min(window, n))
        median = np.median(np.lib.stride_tricks.sliding_window_view(along, w, axis=1), axis=-1)
        assert np.array_equal(hands._running_median(along, w), median)
        want = _reference_deviates(prof, good, window, threshold)
        assert np.array_equal(hands._deviates(prof, good, window, threshold), want)


def test_colourful_pixels_are_the_plain_hsv_test() -> None:
    import cv2

    from swarmplay_rt.vision.colour import COLOUR_SATURATION, colourful

    rng = np.random.default_rng(13)
    for _ in range(20):
        h, w = (int(v) for v in rng.integers(1, 120, 2))
        image = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
        want = (hsv[..., 1] > COLOUR_SATURATION) & (hsv[..., 2] > 60)
        got = colourful(image[:, : max(1, w - 3)])  # a view, as the reader's crops are
        assert got.dtype == bool and np.array_equal(got, want[:, : max(1, w - 3)])
        assert np.array_equal(got.astype(np.uint8), want[:, : max(1, w - 3)].astype(np.uint8))  # 0/1
