"""The fit's tracking cost in one compiled pass, the same number as numpy's to the bit.

:func:`cosim.master.cost_on` is six numpy passes over the run (difference, degrees, square,
trapezoid sum, halving, weighting) and a sum; a fit scores tens of thousands of runs, and the
passes cost about five times the arithmetic. :func:`tracking_cost` does the same floating-point
operations on the same numbers in the same order in one loop, numpy's pairwise summation
included (numpy's ``pairwise_sum`` in ``loops_utils.h.src``: blocks of up to 128 summed with
eight running sums, longer spans halved at a multiple of 8), so its value equals cost_on's bit
for bit; the tests hold the two equal over thousands of lengths and the study's compare over
every fit. numba compiles without fast-math, so it neither reassociates nor fuses the sums.
"""

from __future__ import annotations

import numba
import numpy as np

from cosim.units import DEG_PER_RAD

__all__ = ["tracking_cost", "pairwise_sum"]


@numba.njit(cache=True, nogil=True, inline="always")
def _block_sum(a, lo, n):
    """numpy's ``pairwise_sum`` of a block of at most 128 (eight running sums, then the rest)."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3, r4, r5, r6, r7 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3], a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    end = n - n % 8
    while i < end:
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True, nogil=True)
def _pairwise_sum(a, n):
    """numpy's pairwise summation of ``a[:n]`` (the ``pairwise_sum`` of its add reduction:
    blocks of up to 128 by :func:`_block_sum`, longer spans halved at a multiple of 8, the two
    halves' sums added), the same additions in the same order, so ``np.sum`` of a contiguous
    float64 array to the bit. numpy recurses; a cached numba function must not (numba's cache
    does not hold self-recursive functions reliably), so the halves go on a stack here."""
    if n <= 128:
        return _block_sum(a, 0, n)
    # frames: start, length, stage (0: left half next, 1: right half next, 2: both done), left sum
    lo, ln, stage, left = np.empty(64, np.int64), np.empty(64, np.int64), np.empty(64, np.int64), np.empty(64)
    lo[0], ln[0], stage[0] = 0, n, 0
    top = 0
    value = 0.0
    while top >= 0:
        n2 = ln[top] // 2
        n2 -= n2 % 8
        if stage[top] == 0:
            stage[top] = 1
            child_lo, child_n = lo[top], n2
        elif stage[top] == 1:
            left[top] = value
            stage[top] = 2
            child_lo, child_n = lo[top] + n2, ln[top] - n2
        else:
            value = left[top] + value
            top -= 1
            continue
        if child_n <= 128:
            value = _block_sum(a, child_lo, child_n)
        else:
            top += 1
            lo[top], ln[top], stage[top] = child_lo, child_n, 0
    return value


@numba.njit(cache=True, nogil=True)
def tracking_cost(weights, target_rad, response_rad, scratch):
    """:func:`cosim.master.cost_on` in one pass: ``np.degrees`` (``x * (180/pi)``), the squares,
    the trapezoids ``0.5 (sq[k+1] + sq[k]) w[k]`` into ``scratch`` (length ``n - 1``) and
    numpy's pairwise sum of them: cost_on's operations on the same numbers in the same order,
    so its value to the bit (tested over thousands of lengths), without six passes of numpy.

    Parameters
    ----------
    weights : numpy.ndarray
        :func:`cosim.master.cost_weights` of the grid (``n - 1``, float64, contiguous).
    target_rad, response_rad : numpy.ndarray
        Target and response at the ``n >= 2`` points (rad, float64, contiguous).
    scratch : numpy.ndarray
        ``n - 1`` float64, overwritten.

    Returns
    -------
    float
        ``J`` (deg^2).
    """
    n = target_rad.shape[0]
    prev = (target_rad[0] - response_rad[0]) * DEG_PER_RAD
    prev = prev * prev
    for k in range(n - 1):
        d = (target_rad[k + 1] - response_rad[k + 1]) * DEG_PER_RAD
        sq = d * d
        scratch[k] = 0.5 * (sq + prev) * weights[k]
        prev = sq
    return _pairwise_sum(scratch, n - 1)


def pairwise_sum(a):
    """``np.sum`` of a contiguous 1-D float64 array the way numpy adds it (for tests and for a
    caller that sums in compiled code); a float."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return float(_pairwise_sum(a, a.size))
