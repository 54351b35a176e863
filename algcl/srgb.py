"""Linear light to 8-bit sRGB, exactly as the sRGB formula rounds: the formula itself
(`srgb_formula`), its 255 thresholds, and the bucket tables through which `srgb_bytes` (numpy) and
the render programs' ``srgb_bytes`` kernel (kernels/encode.cl) give its bytes without a power per
value.

>>> srgb_bytes(np.array([0.0, 0.5, 1.0])).tolist()
[0, 188, 255]
"""

from __future__ import annotations

import functools
import math

import numpy as np


def srgb_formula(linear: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] encoded as 8-bit sRGB by the sRGB formula itself, in float64: the
    definition that `srgb_bytes` computes faster (NaN is left to the platform's cast; float32
    values are converted first, not encoded in float32).

    >>> srgb_formula(np.array([0.0, 0.5, 1.0])).tolist()
    [0, 188, 255]
    """
    c = np.clip(np.asarray(linear, np.float64), 0.0, 1.0)
    encoded = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return np.round(encoded * 255).astype(np.uint8)


# srgb_bytes' buckets: [0, 1] cut into this many equal parts. A power of two, so that c * SRGB_BUCKETS
# is exact and a value falls in the bucket its real value does; at most 1/3.3e-4 = 3294 (the closest
# two thresholds of srgb_formula are 3.035e-4 apart, at the bottom of its linear part), so that no
# bucket holds two thresholds.
SRGB_BUCKETS = 4096


@functools.cache
def srgb_thresholds() -> np.ndarray:
    """The 255 thresholds of `srgb_formula`: element k - 1 is the least float64 in [0, 1] that it
    encodes as k or more (found by bisection on the floats' bit patterns, which sort as the floats
    do). The bisection needs the formula non-decreasing: it is, around every threshold
    (tests/test_srgb.py) and over every float32 in [0, 1] (tests/test_srgb.py's slow test).

    >>> t = srgb_thresholds()[187:188]
    >>> srgb_formula(t).tolist(), srgb_formula(np.nextafter(t, 0)).tolist()
    ([188], [187])
    """
    wanted = np.arange(1, 256)
    low = np.zeros(255, np.int64)  # encodes below k
    high = np.full(255, np.array(1.0).view(np.int64))  # encodes as k or more
    while np.any(high - low > 1):
        mid = low + (high - low) // 2
        reached = srgb_formula(mid.view(np.float64)) >= wanted
        high, low = np.where(reached, mid, high), np.where(reached, low, mid)
    return high.view(np.float64)


# srgb_bytes works through its input this many values at a time, so that its temporary arrays stay
# in the processor's cache.
SRGB_CHUNK = 1 << 16


@functools.cache
def _srgb_buckets() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per bucket i of `SRGB_BUCKETS` (and i = SRGB_BUCKETS, for 1.0): the byte at its start,
    i / SRGB_BUCKETS; the one threshold that may follow within it (+inf past the last); and that
    threshold rounded up to float32, which a float32 value reaches exactly when it reaches the
    threshold."""
    thresholds = srgb_thresholds()
    if np.diff(thresholds).min() <= 1 / SRGB_BUCKETS:
        raise AssertionError("SRGB_BUCKETS puts two sRGB thresholds in one bucket")
    start = np.searchsorted(thresholds, np.arange(SRGB_BUCKETS + 1) / SRGB_BUCKETS, side="right")
    following = np.append(thresholds, np.inf)[start]
    single = following.astype(np.float32)
    single = np.where(single < following, np.nextafter(single, np.float32(np.inf)), single)
    return start.astype(np.uint8), following, single


def srgb_bytes(linear: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] encoded as 8-bit sRGB: the bytes of `srgb_formula`, correctly rounded,
    from its thresholds (`srgb_thresholds`) through a table of `SRGB_BUCKETS` buckets (a value's
    bucket gives the byte at its start and the one threshold that may follow in it), without a power
    per value. Below 0 is 0, above 1 is 255, NaN is 0. float32 values are taken as they are (each
    is a float64 exactly).

    >>> srgb_bytes(np.array([0.0, 0.5, 1.0])).tolist()
    [0, 188, 255]
    """
    start, following, single = _srgb_buckets()
    linear = np.asarray(linear)
    if linear.dtype == np.float32:
        following = single
    shaped = linear.reshape(1) if linear.ndim == 0 else linear
    out = np.empty(shaped.shape, np.uint8)
    rows = max(1, SRGB_CHUNK // max(1, math.prod(shaped.shape[1:])))  # leading indices per chunk
    for r in range(0, shaped.shape[0], rows):
        c = np.fmax(shaped[r:r + rows], 0.0)  # fmax and fmin take NaN to the bound
        np.fmin(c, 1.0, out=c)
        i = (c * SRGB_BUCKETS).astype(np.int32)
        part = out[r:r + rows]
        np.take(start, i, out=part)
        part += c >= following[i]
    return out.reshape(linear.shape)


def srgb_tables() -> tuple[np.ndarray, np.ndarray]:
    """The tables of `srgb_bytes` for float32 values, as kernels/encode.cl takes them: per bucket
    (`SRGB_BUCKETS` + 1 of them) the byte at its start (uint8) and the threshold that may follow in
    it, rounded up to float32 (+inf where none does).

    >>> [t.shape for t in srgb_tables()]
    [(4097,), (4097,)]
    """
    start, _, single = _srgb_buckets()
    return start, single
