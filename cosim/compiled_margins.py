"""The scans of one loop's margins in one compiled pass, the same numbers as numpy's to the bit.

:func:`cosim.margins.loop_margins` reads the margins off the log magnitude and the phase of
the open loop on a grid: the phase unwrapped as :func:`numpy.unwrap` does it, the gain
crossovers where the log magnitude falls through 0, and the phase crossovers where
``floor((phase + pi) / 2 pi)`` changes. In numpy that is about fifteen passes over the grid for
a handful of crossings, and a margin fit asks for it some twenty thousand times.
:func:`margin_scan` makes the same passes in one loop, with the same floating-point operations
(subtraction, comparison, the floor modulo of C ``fmod`` and the divisor's sign, floor,
division) in the same order; the logarithms and angles, whose last bits depend on the library
that computes them, stay numpy's, computed before. The tests hold it to numpy's unwrap and to
the previous margins bit for bit.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["margin_scan", "loop_crossovers", "row_margins"]

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_LN10 = math.log(10.0)


@numba.njit(cache=True, nogil=True, inline="always")
def _unwrapped(d, total, jumped):
    """numpy.unwrap's running correction after a step ``d`` of the raw angle: ``(total, jumped)``
    (0 before the first jump)."""
    if not (abs(d) < _PI):
        # np.mod(d - -pi, 2 pi) + -pi: numba's float % is Python's (LLVM frem, C fmod's
        # rule, then the divisor's sign), which is numpy's npy_divmod
        ddmod = (d - -_PI) % _TWO_PI + -_PI
        if ddmod == -_PI and d > 0.0:
            ddmod = _PI
        total = ddmod - d if not jumped else total + (ddmod - d)
        jumped = True
    return total, jumped


@numba.njit(cache=True, nogil=True)
def _scan(raw, lm, phase, k, falls, crossings):
    n = raw.shape[0]
    phase[0] = raw[0]
    # numpy.unwrap: the correction's running sum (0 before the first jump), added to the angle
    total = 0.0
    jumped = False
    for i in range(1, n):
        total, jumped = _unwrapped(raw[i] - raw[i - 1], total, jumped)
        phase[i] = raw[i] + total
    for i in range(n):
        k[i] = np.floor((phase[i] + _PI) / _TWO_PI)
    nf = nc = 0
    for i in range(n - 1):
        if lm[i] >= 0.0 and lm[i + 1] < 0.0:
            falls[nf] = i
            nf += 1
        if k[i] != k[i + 1]:
            crossings[nc] = i
            nc += 1
    return nf, nc


def margin_scan(raw_angle_rad, log_magnitude):
    """The unwrapped phase and the crossings of one loop on a grid.

    Parameters
    ----------
    raw_angle_rad : numpy.ndarray
        ``arctan2(imag L, real L)`` on the grid (rad, float64, two points or more).
    log_magnitude : numpy.ndarray
        ``ln |L|`` on the same grid.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, list, list)
        The phase as :func:`numpy.unwrap` gives it (rad); ``floor((phase + pi) / 2 pi)``; the
        indices ``i`` where ``ln |L|`` falls through 0 between ``i`` and ``i + 1`` (gain
        crossovers) and those where the floor changes (phase crossovers).
    """
    raw = np.ascontiguousarray(raw_angle_rad, dtype=np.float64)
    lm = np.ascontiguousarray(log_magnitude, dtype=np.float64)
    n = raw.size
    phase, k = np.empty(n), np.empty(n)
    falls, crossings = np.empty(max(n - 1, 0), np.int64), np.empty(max(n - 1, 0), np.int64)
    nf, nc = _scan(raw, lm, phase, k, falls, crossings)
    return phase, k, falls[:nf].tolist(), crossings[:nc].tolist()




@numba.njit(cache=True, nogil=True)
def _one(raw, lm, deg_per_rad, ln10):
    # _scan and the crossings' margins in one pass: each interval (i - 1, i) as soon as the
    # phase and floor at i are known, the same operations on the same numbers; the phase and
    # the gain margins are chosen apart, so taking their crossings interleaved chooses the same
    total = 0.0
    jumped = False
    p0 = raw[0]
    k0 = np.floor((p0 + _PI) / _TWO_PI)
    best, i_pm, f_pm = np.inf, -1, 0.0
    gm_best, i_gm, f_gm = np.inf, -1, 0.0
    for i in range(1, raw.shape[0]):
        total, jumped = _unwrapped(raw[i] - raw[i - 1], total, jumped)
        p1 = raw[i] + total
        k1 = np.floor((p1 + _PI) / _TWO_PI)
        l0, l1 = lm[i - 1], lm[i]
        if l0 >= 0.0 and l1 < 0.0:
            f = l0 / (l0 - l1)
            ph = p0 + f * (p1 - p0)
            pm = (ph * deg_per_rad + 180.0 + 180.0) % 360.0 - 180.0
            if pm == -180.0:
                pm = 180.0
            if pm < best:
                best, i_pm, f_pm = pm, i - 1, f
        if k0 != k1:
            top = k1 if k1 > k0 else k0  # Python's max(k[i - 1], k[i])
            target = top * 2.0 * _PI - _PI
            f = (target - p0) / (p1 - p0)
            mag = l0 + f * (l1 - l0)
            if mag < 0.0:
                gm = -20.0 * mag / ln10
                if gm < gm_best:
                    gm_best, i_gm, f_gm = gm, i - 1, f
        p0, k0 = p1, k1
    return best, i_pm, f_pm, gm_best, i_gm, f_gm


def loop_crossovers(raw_angle_rad, log_magnitude, deg_per_rad):
    """The smallest phase and gain margins of one loop on a grid, as :func:`cosim.margins.loop_margins`
    takes them in Python (the crossings of :func:`margin_scan`, each interpolated linearly, the
    first of the smallest), the same operations in the same order; the crossover frequencies
    are left to the caller (``math.exp``, whose last bit is the C library's).

    Returns
    -------
    tuple
        ``(phase_margin_deg, i, f, gain_margin_dB, j, g)``: a margin (``inf`` when none), the
        grid interval ``i`` (-1 when none) where it is taken and the fraction ``f`` into it.
    """
    return _one(np.ascontiguousarray(raw_angle_rad, dtype=np.float64),
                np.ascontiguousarray(log_magnitude, dtype=np.float64), float(deg_per_rad), _LN10)


@numba.njit(cache=True, nogil=True)
def _rows(raw, lm, deg_per_rad, ln10, pm_out, gm_out):
    m, n = raw.shape
    phase, k = np.empty(n), np.empty(n)
    falls, crossings = np.empty(n, np.int64), np.empty(n, np.int64)
    for r in range(m):
        nf, nc = _scan(raw[r], lm[r], phase, k, falls, crossings)
        lr = lm[r]
        best = np.inf
        for j in range(nf):
            i = falls[j]
            f = lr[i] / (lr[i] - lr[i + 1])
            ph = phase[i] + f * (phase[i + 1] - phase[i])
            pm = (ph * deg_per_rad + 360.0) % 360.0 - 180.0
            if pm == -180.0:
                pm = 180.0
            # numpy.minimum: a NaN wins
            if not (best <= pm):
                best = pm if (pm < best or pm != pm) else best
        pm_out[r] = best
        best = np.inf
        for j in range(nc):
            i = crossings[j]
            k0, k1 = k[i], k[i + 1]
            top = k0 if (k0 != k0 or k0 >= k1) else k1  # numpy.maximum: a NaN wins
            target = top * 2.0 * _PI - _PI
            g = (target - phase[i]) / (phase[i + 1] - phase[i])
            mag = lr[i] + g * (lr[i + 1] - lr[i])
            gm = -20.0 * mag / ln10 if mag < 0.0 else np.inf
            if not (best <= gm):
                best = gm if (gm < best or gm != gm) else best
        gm_out[r] = best


def row_margins(raw_angle_rad, log_magnitude, deg_per_rad):
    """The phase and gain margins (deg, dB) of each row of 2-D arrays of one loop a row, as
    :func:`cosim.margins_screen.pilot_margins_batch` forms them with numpy (the crossings of
    :func:`margin_scan`, each interpolated linearly, the smallest per row, ``inf`` where a row has
    none), the same operations in the same order, so the same numbers.

    Parameters
    ----------
    raw_angle_rad, log_magnitude : numpy.ndarray
        ``arctan2(imag L, real L)`` and ``ln |L|``, shape (rows, frequencies), two or more frequencies.
    deg_per_rad : float
        :data:`cosim.units.DEG_PER_RAD`.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
    """
    raw = np.ascontiguousarray(raw_angle_rad, dtype=np.float64)
    lm = np.ascontiguousarray(log_magnitude, dtype=np.float64)
    pm, gm = np.empty(raw.shape[0]), np.empty(raw.shape[0])
    _rows(raw, lm, float(deg_per_rad), _LN10, pm, gm)
    return pm, gm
