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


def test_cell_looks_side_by_side_are_each_cells_own() -> None:
    import cv2

    from swarmplay_rt.vision.cell_looks import cell_looks

    rng = np.random.default_rng(17)
    kernel = np.ones((3, 3), np.uint8)
    for k in range(40):
        thumb = int(rng.choice([6, 12]))
        w = thumb * int(rng.integers(2, 6)) + (0 if k % 4 else int(rng.integers(1, thumb)))  # some uneven
        h = int(rng.integers(thumb, 80))
        norm = (rng.random((3 * h + 20, 3 * w + 20)) * 1.4).astype(np.float32)
        boxes = [
            (5 + c * (w + 2), 4 + r * (h + 2), 5 + c * (w + 2) + w, 4 + r * (h + 2) + h)
            for r in range(3)
            for c in range(3)
        ]
        if k % 5 == 0:  # boxes of two sizes
            boxes[4] = (boxes[4][0], boxes[4][1], boxes[4][2] - 1, boxes[4][3])
        for (x0, y0, x1, y1), look in zip(boxes, cell_looks(norm, boxes, thumb, kernel), strict=True):
            crop = norm[y0:y1, x0:x1]
            want = np.stack(
                [
                    cv2.resize(crop, (thumb, thumb), interpolation=cv2.INTER_AREA),
                    cv2.resize(cv2.erode(crop, kernel), (thumb, thumb), interpolation=cv2.INTER_AREA),
                ]
            )
            assert look.dtype == want.dtype and np.array_equal(look, want)


def test_inner_bands_side_by_side_are_each_edges_own() -> None:
    import dataclasses

    from swarmplay_rt.vision.camera_model import overhead_camera
    from swarmplay_rt.vision.canonical import canonical_geometry

    rng = np.random.default_rng(19)
    compared = 0
    for k in range(16):
        cam = overhead_camera((1280, 720))
        grid = (float(rng.uniform(0.6, 1.2)), float(rng.uniform(0.6, 1.2))) if k % 2 else cam.grid_size_m
        geo = canonical_geometry(dataclasses.replace(cam, grid_size_m=grid))
        top = rng.integers(0, 256, (geo.height, geo.width, 3), dtype=np.uint8)
        if k % 3 == 0:  # a board's edges: nearly one colour, an arm across one of them
            top = np.clip(200 + rng.normal(0, 3, top.shape), 0, 255).astype(np.uint8)
            top[:, 100:115] = (60, 90, 160)
        white = rng.uniform(8, 255, (geo.height, geo.width)).astype(np.float32)
        valid = rng.random((geo.height, geo.width)) > 0.02
        goods = hands._goods(valid, geo)
        inner = hands._inner_bands(top, white, geo, goods)
        compared += len(inner) - (4 if hands._edge_bands(geo) else 0)
        for edge, _, regions in hands._edge_bands(geo):
            if edge not in inner:
                continue
            across = edge >= 2
            along_cell = geo.cell_h if across else geo.cell_w
            prof = hands._band_means(top, white, regions[0], across)
            window = round(hands.WINDOW_CELLS * along_cell / hands.BIN_PX)
            dev = hands._deviates(prof, goods[edge][0], window, hands.DEVIATION * 255.0)
            assert np.array_equal(inner[edge][0], prof) and inner[edge][0].dtype == prof.dtype
            assert np.array_equal(inner[edge][1], dev)
            # the outer bands of one edge, side by side, as each on its own
            profs, devs = hands._side_by_side(
                top, white, regions[1:], across, window=window, threshold=hands.OUTER_DEVIATION * 255.0
            )
            for index, where in enumerate(regions[1:], start=1):
                prof = hands._band_means(top, white, where, across)
                dev = hands._deviates(prof, goods[edge][index], window, hands.OUTER_DEVIATION * 255.0)
                assert np.array_equal(profs[index - 1], prof) and profs.dtype == prof.dtype
                assert np.array_equal(devs[index - 1] & goods[edge][index], dev)
    assert compared == 0  # every edge, opposite ones side by side


def test_cell_tints_gathered_are_each_cells_every_third_pixel() -> None:
    from swarmplay_rt.vision.camera_model import overhead_camera
    from swarmplay_rt.vision.canonical import canonical_geometry
    from swarmplay_rt.vision.cell_tints import CellTints
    from swarmplay_rt.vision.colour import colourful

    rng = np.random.default_rng(23)
    geo = canonical_geometry(overhead_camera((1280, 720)))
    for inset in (0.15, 0.1, 0.0):
        boxes = [geo.cell_box(cell, inset) for cell in range(9)]
        tints = CellTints(boxes)
        for _ in range(5):
            top = rng.integers(0, 256, (geo.height, geo.width, 3), dtype=np.uint8)
            top[rng.random((geo.height, geo.width)) < 0.5] = (200, 200, 200)  # grey board among colours
            together = tints.counts(top, colourful)
            for cell, (x0, y0, x1, y1) in enumerate(boxes):
                sample = top[y0:y1:3, x0:x1:3]
                want = (int(np.count_nonzero(colourful(sample))), sample.shape[0] * sample.shape[1])
                assert together[cell] == want and tints.one(top, cell, colourful) == want


def test_a_cell_without_a_faint_core_has_no_faint_object() -> None:
    """The reader skips its faint-object test where `faint_cores` finds no core: on boards of every
    level, and on their cells with faint specks added, the test never says yes there."""
    from swarmplay_rt.vision.dataset import make_sample
    from swarmplay_rt.vision.faint_cores import faint_cores
    from swarmplay_rt.vision.faint_drones import FAINT_CORE, FAINT_INSET, FrameView, faint_object
    from swarmplay_rt.vision.reader import BoardReader

    rng = np.random.default_rng(29)
    seen = {True: 0, False: 0}
    for k in range(9):
        sample = make_sample(rng, ("clean", "moderate", "hard")[k % 3], (640, 480))
        reader = BoardReader(sample.camera)
        reader.read(sample.image)
        boxes = [reader.geometry.cell_box(cell, FAINT_INSET) for cell in range(9)]
        for speckled in (False, True):
            norm = reader._norm.copy()
            if speckled:  # faint specks and smudges of every darkness, some by the lines
                for _ in range(40):
                    x, y = int(rng.integers(2, norm.shape[1] - 4)), int(rng.integers(2, norm.shape[0] - 4))
                    norm[y : y + int(rng.integers(1, 4)), x : x + int(rng.integers(1, 4))] = rng.uniform(
                        0.3, 0.75
                    )
            view = FrameView(norm, reader._lines, reader._top, reader.geometry, reader._cell_px)
            cores = faint_cores(norm, reader._lines, boxes, FAINT_CORE)
            for cell in range(9):
                found = faint_object(view, cell)
                seen[found] += 1
                assert cores[cell] or not found
    assert seen[True] and seen[False]  # both answers came up


def _reference_far(xs, ys):
    """The farthest ink per direction and the covariance's aspect as first written: whitened
    through the covariance's axes (an aspect up to O_MAX_ASPECT), one sector per point."""
    import math

    from swarmplay_rt.vision import marks

    n = len(xs)
    dx = xs.astype(np.float64)
    dy = ys.astype(np.float64)
    dx -= np.add.reduce(dx) / n
    dy -= np.add.reduce(dy) / n
    a, b, c = float(dx @ dx) / n, float(dx @ dy) / n, float(dy @ dy) / n
    mid, half = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
    major, minor = max(mid + half, 1e-6), max(mid - half, 1e-6)
    if math.sqrt(major / minor) <= marks.O_MAX_ASPECT:
        phi = 0.5 * math.atan2(2.0 * b, a - c)
        cos, sin = math.cos(phi), math.sin(phi)
        scale = math.sqrt(math.sqrt(major * minor))
        ku, kv = scale / math.sqrt(major), scale / math.sqrt(minor)
        dx, dy = (dx * cos + dy * sin) * ku, (dy * cos - dx * sin) * kv
    r2 = dx * dx + dy * dy
    far = np.zeros(marks.SECTORS)
    np.maximum.at(far, marks._sectors(dx, dy), r2)
    far = np.sqrt(far)
    radius = float(np.percentile(far, 75))
    return far, radius, float(far.max()), float(np.count_nonzero(r2 <= (0.4 * far.max()) ** 2) / n)


def test_mark_measures_are_the_plain_numpy_ones_bit_for_bit() -> None:
    """`marks.measure` on rings, discs, crosses, ellipses and scattered ink (exactly pi from the
    centre included): the farthest ink per direction and every measure made from it exactly as
    the plain numpy expressions make them."""
    from swarmplay_rt.vision import marks

    rng = np.random.default_rng(41)
    yy, xx = np.mgrid[0:64, 0:64].astype(float)
    for k in range(300):
        cx, cy = rng.uniform(28, 36, 2)
        stretch, turn = rng.uniform(0.7, 1.6), rng.uniform(0, np.pi)
        u = (xx - cx) * np.cos(turn) + (yy - cy) * np.sin(turn)
        v = ((yy - cy) * np.cos(turn) - (xx - cx) * np.sin(turn)) * stretch
        r = np.hypot(u, v)
        outer = rng.uniform(6, 28)
        kind = k % 4
        if kind == 0:
            ink = (r < outer) & (r > outer * rng.uniform(0.5, 0.9))
        elif kind == 1:
            ink = r < outer
        elif kind == 2:  # an X of arms
            ink = (r < outer) & ((np.abs(u - v) < 3) | (np.abs(u + v) < 3) | (r < outer / 4))
        else:
            ink = rng.random(r.shape) < 0.05
        ys, xs = np.nonzero(ink)
        if len(xs) < 3:
            continue
        if k % 7 == 0:  # a bar three rows high (too long to whiten): angles of exactly pi
            ys, xs = np.nonzero((np.abs(yy - 32) <= 1) & (np.abs(xx - 32) < 4 + k % 20))
            assert np.count_nonzero(np.arctan2(ys - ys.mean(), xs - xs.mean()) == np.pi)
        shape = marks.measure(xs, ys, 60.0)
        far, radius, top, core = _reference_far(xs, ys)
        assert shape.radius == radius / 60.0 and shape.reach == top / 60.0
        assert shape.core == core
        assert shape.round_directions == int(np.count_nonzero(np.abs(far - radius) <= 0.15 * radius))
        assert shape.arm_gaps == int(np.count_nonzero(far < 0.55 * top))
        assert shape.spread == float(np.std(far)) / max(float(np.mean(far)), 1e-9)
        assert shape.fill == float(len(xs) / (np.pi * radius * radius))
        assert shape.asymmetry == float(np.mean(np.abs(far - np.roll(far, 12)))) / max(top, 1e-9)


def test_runs_of_flags_are_the_convolutions_ones() -> None:
    """`hands._has_run` answers as the windowed sum it replaces (a window of `length` all set),
    for flags shorter than the run too."""
    rng = np.random.default_rng(43)
    for _ in range(3000):
        n, length = int(rng.integers(1, 70)), int(rng.integers(0, 12))  # an edge has 42 bins or so
        flags = rng.random(n) < rng.uniform(0, 1)
        if length <= 1:
            want = bool(flags.any())
        else:
            run = np.convolve(flags.astype(np.int32), np.ones(length, np.int32), mode="valid")
            want = bool((run >= length).any())
        assert hands._has_run(flags, length) is want


def test_quarter_size_is_opencvs_area_resize() -> None:
    """`quarter_size` gives exactly cv2.resize's INTER_AREA bytes: top-down images of every height
    the grid's aspect gives (multiples of four go to OpenCV itself), noise, smooth shading,
    saturated white and black, and the reader's own top-down images."""
    import cv2

    from swarmplay_rt.vision.dataset import make_sample
    from swarmplay_rt.vision.quarter_size import quarter_size
    from swarmplay_rt.vision.reader import BoardReader

    rng = np.random.default_rng(47)
    images = []
    for h in (290, 291, 250, 301, 222, 246, 256, 180, 9, 8):
        for kind in range(4):
            grey = rng.integers(0, 256, (h, 256), dtype=np.uint8)
            if kind == 1:
                grey = cv2.GaussianBlur(grey, (0, 0), 4)
            elif kind == 2:
                grey[:] = 255
            elif kind == 3:
                grey[:] = rng.choice(np.array([0, 255], np.uint8), grey.shape)
            images.append(grey)
    images.append(rng.integers(0, 256, (290, 254), dtype=np.uint8))  # not four to a pixel
    for level in ("clean", "hard"):
        sample = make_sample(rng, level, (1280, 720))
        images.append(BoardReader(sample.camera).canonical(sample.image))
    for grey in images:
        h, w = grey.shape
        want = cv2.resize(grey, (w // 4, h // 4), interpolation=cv2.INTER_AREA)
        got = quarter_size(grey)
        assert got.dtype == want.dtype and np.array_equal(got, want), grey.shape


def test_mark_colour_medians_are_numpys_median_bit_for_bit() -> None:
    from swarmplay_rt.vision.held_card import _median_colour

    rng = np.random.default_rng(11)
    for k in range(3000):
        n = int(rng.integers(1, 400))
        colours = (rng.random((n, 3)) * float(rng.choice([0.3, 1.0, 2.5]))).astype(np.float32)
        if k % 3 == 0:  # ties, as a flat card's colours have
            colours = (np.round(colours * 8) / 8).astype(np.float32)
        expected = np.median(colours, axis=0)
        got = _median_colour(colours)
        assert got.dtype == expected.dtype and got.shape == expected.shape
        assert np.array_equal(got.view(np.uint32), expected.view(np.uint32))


def test_shares_along_the_ink_card_line_are_clipped_as_np_clip_clips() -> None:
    rng = np.random.default_rng(12)
    values = (rng.normal(0.5, 0.8, 20000)).astype(np.float32)
    clipped = np.minimum(np.maximum(values, -0.15), 1.15)
    expected = np.clip(values, -0.15, 1.15)
    assert clipped.dtype == expected.dtype
    assert np.array_equal(clipped.view(np.uint32), expected.view(np.uint32))
