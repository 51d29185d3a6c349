"""Fingers on an O card: a card still in the hand, not yet put down.

Inside a printed mark's outer edge there are only two colours, the ink and the card (a ring's
hole; a disc has none), and their blends where the print is blurred: every pixel lies near the
line between the two in colour. Fingers holding the card (skin of any tone, over the ring or in
its hole) lie off that line, as a neighbour's card or a glare spot does not get inside the mark
whole. Colours are taken under the board's local white (so a light gradient or a lamp leaves
them where they were); the ink colour is the median of the ink, the card's that of the lightest
pixels inside the ring (white, grey or kraft card alike).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmplay_rt.vision import marks

INSIDE = 0.85  # of the mark's radius: inside the outer edge, clear of the card's margin and the board
OFF_LINE = 0.12  # of the local white, in colour space: farther from the ink-card line is foreign
LIGHT_BAND = 0.08  # of the local white, below the lightest tenth inside the mark: the card, not a blend
CARD_CONTRAST = 0.25  # of the local white, in colour space: less, and no card shows inside (a disc)
BEYOND = 0.15  # of the ink-card span: darker than the ink, lighter than the card (noise, a lamp)
EDGE_BLEND = 0.8  # of the way from ink to card: a blend up to there still holds ink
WHITER_MIN = 0.1  # of the grey axis left beside the ink-card line: less, and whitening runs along it
STEP_PX = 2  # pixels between the samples taken inside a mark, each way
FOREIGN_SHARE = 0.08  # of the pixels inside the mark: more is something else over it (fingers)
_GREY_AXIS = np.full(3, 1.0 / np.sqrt(3.0), np.float32)
_GREY_AXIS.flags.writeable = False


@dataclass(frozen=True)
class MarkColours:
    """The colours inside one mark under the local white (BGR, 0..1): each pixel's, its ink's and
    its card's (the ink's again for a disc)."""

    pixels: np.ndarray  # (n, 3) float32
    ink_bgr: np.ndarray
    card_bgr: np.ndarray

    def ink_blend(self, colours: np.ndarray) -> np.ndarray:
        """Per colour (n, 3), whether it is a blend of ink and card with some ink in it (the
        print's blurred edge), not the card's own colour (which a cover of skin or kraft may share)."""
        along = self.card_bgr - self.ink_bgr
        length2 = float(along @ along)
        if length2 < CARD_CONTRAST**2:
            return np.zeros(len(colours), bool)
        share = (colours - self.ink_bgr) @ along / length2
        blend: np.ndarray = (share < EDGE_BLEND) & (self.off_blend(colours) <= OFF_LINE)
        return blend

    def off_blend(self, colours: np.ndarray) -> np.ndarray:
        """Per colour (n, 3), how far it is from every blend of ink and card (a little beyond
        either end), with white added (a lamp's highlight); for a disc, from the ink whitened."""
        off = colours - self.ink_bgr
        along = self.card_bgr - self.ink_bgr
        length2 = float(along @ along)
        grey_axis = _GREY_AXIS
        if length2 >= CARD_CONTRAST**2:
            share = np.minimum(np.maximum(off @ along / length2, -BEYOND), 1.0 + BEYOND)  # np.clip's own
            off -= share[:, None] * along  # np.outer's own product
            # whitened under a lamp's highlight: white added (never taken away) beyond the blend
            whiter = grey_axis - (grey_axis @ along) / length2 * along
            size = float(np.sqrt(whiter @ whiter))
            if size > WHITER_MIN:  # a coloured ink or card: whitening is a direction of its own
                whiter /= size
                off -= np.maximum(off @ whiter, 0.0)[:, None] * whiter
        else:  # no card seen inside (a disc): its ink lit unevenly, whitened under a highlight
            off -= (off @ grey_axis)[:, None] * grey_axis
        distance: np.ndarray = np.sqrt(np.einsum("ij,ij->i", off, off))
        return distance


def mark_colours(
    top: np.ndarray,
    white: np.ndarray,
    norm: np.ndarray,
    centre: tuple[float, float],
    radius_px: float,
    *,
    ink: float,
    hidden: tuple[int, ...] = (),
) -> MarkColours | None:
    """The colours inside the mark (within INSIDE of `radius_px` of `centre`), leaving out the
    `hidden` direction sectors (and one each side) of a mark partly under something; None for a
    grey frame (no colour to judge) or a mark too small to judge."""
    if top.ndim != 3:
        return None
    r = INSIDE * radius_px
    h, w = norm.shape
    cx, cy = centre
    x0, y0 = max(0, int(cx - r)), max(0, int(cy - r))
    x1, y1 = min(w, int(cx + r) + 2), min(h, int(cy + r) + 2)
    if x1 - x0 < 4 or y1 - y0 < 4:
        return None
    step = STEP_PX  # every other pixel each way: shares and medians stay, at a quarter the cost
    # the sample grid broadcast (np.ogrid's rows and columns, without its wrapping): the same
    # squares and sums as on a full grid
    yy, xx = np.arange(y0, y1, step)[:, None], np.arange(x0, x1, step)[None, :]
    inside = (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
    if hidden:
        near = {(k + d) % marks.SECTORS for k in hidden for d in (-1, 0, 1)}
        gx, gy = np.broadcast_arrays(xx - cx, yy - cy)
        inside &= ~np.isin(marks.sectors_of(gx, gy), sorted(near))
    where = (slice(y0, y1, step), slice(x0, x1, step))
    colour = top[where][inside].astype(np.float32) / white[where][inside][:, None]
    grey = norm[where][inside]
    dark = grey < ink
    if np.count_nonzero(dark) < 4:
        return None
    ink_bgr = _median_colour(colour[dark])
    tenth = int(0.9 * (len(grey) - 1))  # the lightest tenth begins here
    light = grey >= max(ink, float(np.partition(grey, tenth)[tenth]) - LIGHT_BAND)
    card_bgr = _median_colour(colour[light]) if np.count_nonzero(light) >= 4 else ink_bgr
    return MarkColours(colour, ink_bgr, card_bgr)


def _median_colour(colours: np.ndarray) -> np.ndarray:
    """np.median(colours, axis=0) of (n, 3) float32 colours without NaN: the same order
    statistics of each channel (its middle one, or the float32 mean of its middle two), without
    the general-purpose wrapping (two thirds of the time on a mark's hundred pixels)."""
    n = len(colours)
    half = n // 2
    channels = np.ascontiguousarray(colours.T)
    if n % 2:
        middle: np.ndarray = np.partition(channels, half, axis=1)[:, half]
        return middle
    part = np.partition(channels, (half - 1, half), axis=1)
    middle = np.add(part[:, half - 1], part[:, half])
    return np.true_divide(middle, np.intp(2), out=middle, casting="unsafe")  # as np.mean of the two


def foreign_share(colours: MarkColours | None) -> float:
    """Share of the pixels inside the mark more than OFF_LINE from every blend of its ink and card
    (0.0 when there is nothing to judge)."""
    if colours is None:
        return 0.0
    return float(np.count_nonzero(colours.off_blend(colours.pixels) > OFF_LINE) / len(colours.pixels))
