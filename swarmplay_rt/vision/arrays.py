"""Small array steps of the reader's hot path, each giving exactly the values of the numpy call it
stands for (same sums in the same order, same interpolation), without numpy's general-purpose
wrapping, which on the reader's small arrays costs more than the arithmetic."""

from __future__ import annotations

import math

import numpy as np


def mean(values: np.ndarray, axis: int) -> np.ndarray:
    """values.mean(axis) of a float array of two or more dimensions: numpy's own sum and division."""
    out: np.ndarray = np.add.reduce(values, axis=axis)
    np.true_divide(out, np.intp(values.shape[axis]), out=out, casting="unsafe")
    return out


def percentile(values: np.ndarray, q: float) -> float:
    """float(np.percentile(values, q)) (numpy's default linear method) of a non-empty array."""
    flat = values.ravel()
    n = flat.size
    k = (n - 1) * (q / 100)
    lo = math.floor(k)
    hi = min(lo + 1, n - 1)
    part = np.partition(flat, (lo, hi) if hi != lo else lo)
    a, b = float(part[lo]), float(part[hi])
    t, d = k - lo, b - a
    return b - d * (1 - t) if t >= 0.5 else a + d * t  # numpy's _lerp, exact at both ends


def any_of(labels: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """labels == any of `wanted` (label numbers; for a few, np.isin's set-up costs more)."""
    if len(wanted) > 12:  # many: one table look-up per pixel beats a comparison pass per label
        table = np.zeros(int(max(wanted)) + 1, bool)
        table[wanted] = True
        found: np.ndarray = table[np.minimum(labels, len(table) - 1)] & (labels < len(table))
        return found
    out: np.ndarray = labels == wanted[0]
    for label in wanted[1:]:
        out |= labels == label
    return out


def labels_on_ring(labels: np.ndarray) -> set[int]:
    """The label numbers on the outermost rows and columns of `labels`."""
    ring = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    return set(np.unique(ring).tolist())
