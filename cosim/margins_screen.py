"""The margins of many pilots at once on one plant, for the margin fit's box screen.

:class:`cosim.fit.MarginConstraints` decides whether SLSQP runs in a box from the margins of a
grid of pilots over it (:meth:`~cosim.fit.MarginConstraints.box_best_slack`), on every 4th
frequency of the margin grid. :func:`pilot_margins_batch` forms the loops of all of them by
numpy broadcasting (pilots along the first axis, frequencies along the last), the logarithms
and angles numpy's, the unwrap, the crossings and their interpolation in one compiled pass
(:func:`cosim.compiled_margins.row_margins`, the same operations as the numpy route here).

A row's margins depend on that row's numbers only: every operation is elementwise, along the
row, or a broadcast of the shared factors, and numpy's complex kernels run the same vector
code on a row's tail as on its body. The neighbouring boxes of a fit share their faces, so a
pilot asked for again is answered from a per-plant memo (over the study, 26,337 of the 49,088
screen rows are computed); tests/test_margins.py holds rows batched apart to rows batched
together, and the compiled route to the numpy one, bit for bit.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from cosim.margins import MEMO_SIZE, compiled, unwrap_phase
from cosim.units import DEG_PER_RAD

__all__ = ["pilot_margins_batch"]


def pilot_margins_batch(plant_response, pilots, tau_s, TN_s, stride=1):
    """Phase and gain margins of many pilots at once, as :func:`cosim.margins.loop_margins` defines them.

    Parameters
    ----------
    plant_response : cosim.margins.PlantResponse
    pilots : array_like, shape (n, 3)
        Rows of (Kp, TL_s, TI_s).
    tau_s, TN_s : float
        The delay and neuromuscular lag (s).
    stride : int
        Use every ``stride``-th frequency of the plant response's grid (1: all, and then the
        same formulas on the same grid as :func:`cosim.margins.pilot_margins`, equal to it to rounding; more:
        cheaper and coarser, for a screen against a threshold with a guard, not for a result).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``phase_margin_deg`` and ``gain_margin_dB`` of each row (NaN where there is no crossover
        of that kind).
    """
    x = np.ascontiguousarray(np.atleast_2d(np.asarray(pilots, dtype=float)))
    cache = plant_response.__dict__.setdefault("_batch_factors", {})
    key = (float(tau_s), float(TN_s), int(stride))
    if key not in cache:
        w = plant_response.omega_rad_s[::stride]
        s = 1j * w[None, :]
        # the delay, the neuromuscular lag and the plant are common to every pilot (and call)
        cache[key] = s, (np.exp(-tau_s * s) / (1 + TN_s * s) * plant_response.response[None, ::stride]), {}
    s, common, memo = cache[key]
    # a row's margins depend on its own numbers only (every operation below is elementwise or
    # along the row; tests/test_margins.py holds rows batched apart to rows batched together):
    # a pilot asked for again (a face a box shares with its neighbours) comes from the memo
    keys = [row.tobytes() for row in x]
    if len(memo) + len(keys) > MEMO_SIZE:
        memo.clear()
    new = {}
    for i, k in enumerate(keys):
        if k not in memo:
            new.setdefault(k, i)
    if new:
        memo.update(zip(new, zip(*_batch_rows(x[list(new.values())], s, common))))
    out = np.array([memo[k] for k in keys]).reshape(-1, 2)
    return out[:, 0].copy(), out[:, 1].copy()


def _batch_rows(x, s, common):
    """:func:`pilot_margins_batch` of the rows ``x`` of (Kp, TL, TI) on ``s`` (1, n), ``common`` the
    delay, lag and plant there."""
    kp, tl, ti = x[:, :1], x[:, 1:2], x[:, 2:3]
    L = kp * (1 + tl * s) / (1 + ti * s) * common
    lm = np.log(np.abs(L))
    raw = np.arctan2(L.imag, L.real)
    if "numba" in sys.modules and L.shape[1] > 1:
        # the crossings and their margins in one compiled pass, the same numbers
        pm_min, gm_min = compiled("row_margins")(raw, lm, DEG_PER_RAD)
    else:
        pm_min, gm_min = _crossing_margins(lm, unwrap_phase(raw))
    return np.where(np.isinf(pm_min), np.nan, pm_min).tolist(), np.where(np.isinf(gm_min), np.nan, gm_min).tolist()


def _crossing_margins(lm, phase):
    # each margin only where it is taken (a crossing), element by element the same arithmetic
    # as on the whole array; the smallest per row, inf where a row has none
    n = len(lm)
    k = np.floor((phase + math.pi) / (2.0 * math.pi))
    with np.errstate(divide="ignore", invalid="ignore"):
        r, i = np.nonzero((lm[:, :-1] >= 0.0) & (lm[:, 1:] < 0.0))
        f = lm[r, i] / (lm[r, i] - lm[r, i + 1])
        ph = phase[r, i] + f * (phase[r, i + 1] - phase[r, i])
        pm = (ph * DEG_PER_RAD + 360.0) % 360.0 - 180.0
        pm_min = np.full(n, np.inf)
        np.minimum.at(pm_min, r, np.where(pm == -180.0, 180.0, pm))
        r, i = np.nonzero(k[:, :-1] != k[:, 1:])
        target = np.maximum(k[r, i], k[r, i + 1]) * 2.0 * math.pi - math.pi
        g = (target - phase[r, i]) / (phase[r, i + 1] - phase[r, i])
        mag = lm[r, i] + g * (lm[r, i + 1] - lm[r, i])
        gm = -20.0 * mag / math.log(10.0)
        gm_min = np.full(n, np.inf)
        np.minimum.at(gm_min, r, np.where(mag < 0.0, gm, np.inf))
    return pm_min, gm_min
