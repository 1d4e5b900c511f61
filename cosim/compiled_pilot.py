"""The pilot's loop coefficients in compiled code, the same numbers as :func:`cosim.pilot.loop_coefficients`.

A fit makes the coefficients of tens of thousands of pilots, each about twenty microseconds
of Python (range checks, three closed forms, four small arrays and a matrix product). Here
:func:`coefficients` does :func:`cosim.pilot.loop_coefficients`' operations on the same
numbers in the same order (its range tests, :func:`cosim.pilot.delay_taps`, the closed forms
of :func:`cosim.pilot.phi_gamma_of` (compiled as it is), libm's ``exp`` and ``expm1``, which numba calls as Python does). The one
product, ``B_old = Phi((1-f)h) Gamma(fh)``, is numpy's ``@`` of a 2 x 2 by a 2 x 1 matrix,
which numpy hands to its BLAS as ``cblas_dgemv(ColMajor, Trans, 2, 2, 1, A, 2, x, 1, 0, y,
1)`` (numpy's ``matmul.c.src``, ``gemv``): its kernel rounds as it rounds (it fuses the
multiply-adds), so it is called here, the same function of the same library
(:func:`numpy_gemv`), not copied. :func:`agrees` checks the two routes on sample pilots;
:class:`cosim.compiled_run.LoopCost` uses this only where they agree, and the tests hold
them equal over thousands of pilots.
"""

from __future__ import annotations

import ctypes
import math

import numba
import numpy as np

from cosim.fmi_address import c_call
from cosim.pilot import loop_coefficients, loop_ranges, phi_gamma_of

__all__ = ["coefficients", "numpy_gemv", "ranges", "agrees", "COEFFICIENTS"]

#: The length of :func:`coefficients`' array: ``a`` (4), ``b_old`` (2), ``b_new`` (2), the
#: product's matrix (4) and vector (2).
COEFFICIENTS = 14

# numpy's BLAS's ILP64 dgemv under the names numpy's wheels give it (scipy-openblas64)
_GEMV_NAMES = ("scipy_cblas_dgemv64_", "cblas_dgemv64_")
_COL_MAJOR, _TRANS = 102, 112  # CBLAS_ORDER.CblasColMajor, CBLAS_TRANSPOSE.CblasTrans


def numpy_gemv():
    """The address of numpy's ILP64 ``cblas_dgemv`` (the one its ``@`` calls), or 0 when none of
    the loaded BLAS libraries (threadpoolctl's list) has one that gives ``@``'s numbers on 256
    sample products; looked up once per process."""
    if _GEMV:
        return _GEMV[0]
    import scipy.optimize  # noqa: F401 - its BLAS loaded, as in a fit's boxes, before the list is made
    from threadpoolctl import ThreadpoolController

    found = 0
    for info in ThreadpoolController().info():
        if info.get("user_api") != "blas" or not info.get("filepath"):
            continue
        try:
            lib = ctypes.CDLL(info["filepath"])
        except OSError:
            continue
        for name in _GEMV_NAMES:
            fn = getattr(lib, name, None)
            if fn is not None and _same_products(ctypes.cast(fn, ctypes.c_void_p).value):
                found = ctypes.cast(fn, ctypes.c_void_p).value
                break
        if found:
            break
    _GEMV.append(found)
    return found


_GEMV = []


@numba.njit(cache=True, nogil=True)
def _gemv_products(gemv, samples, out):
    for i in range(samples.shape[0]):
        out[i, :] = 0.0
        c_call(gemv, (np.int32(_COL_MAJOR), np.int32(_TRANS), np.int64(2), np.int64(2), 1.0, samples[i].ctypes.data,
                      np.int64(2), samples[i].ctypes.data + 4 * 8, np.int64(1), 0.0, out[i].ctypes.data, np.int64(1)))


def _same_products(gemv, n=256):
    """Whether ``gemv`` gives numpy's ``A @ x`` for ``n`` sample upper-triangular 2 x 2 ``A``
    and 2 x 1 ``x`` (a fused multiply-add or not shows in about one in seven)."""
    rng = np.random.default_rng(11)
    samples = rng.standard_normal((n, 6)) * 10.0 ** rng.uniform(-4, 4, (n, 6))
    samples[:, 2] = 0.0
    out = np.empty((n, 2))
    _gemv_products(gemv, samples, out)
    return all(np.array_equal((s[:4].reshape(2, 2) @ s[4:].reshape(2, 1)).ravel(), o) for s, o in zip(samples, out))


def ranges():
    """:func:`cosim.pilot.loop_ranges` as the three arrays :func:`coefficients` takes."""
    lows, exclusive, highs = zip(*loop_ranges())
    return np.array(lows), np.array(exclusive, dtype=np.bool_), np.array(highs)


# the pilot's closed forms themselves, compiled: one home for their operations
_phi_gamma_of = numba.njit(cache=True, nogil=True, inline="always")(phi_gamma_of)


@numba.njit(cache=True, nogil=True)
def coefficients(Kp, TL_s, TI_s, tau_s, TN_s, step_s, lows, exclusive, highs, gemv, out):
    """:func:`cosim.pilot.loop_coefficients` into ``out`` (:data:`COEFFICIENTS` floats: ``a``,
    ``b_old``, ``b_new``, then scratch); returns ``m``, or -1 when a value fails its range test
    (``loop_coefficients`` then says which, in its words). ``gemv``: :func:`numpy_gemv`."""
    values = (Kp, TL_s, TI_s, tau_s, TN_s, step_s)
    for i in range(6):
        v = values[i]
        if not (math.isfinite(v) and (v > lows[i] if exclusive[i] else v >= lows[i]) and v <= highs[i]):
            return -1
    samples = tau_s / step_s  # delay_taps
    m = int(math.floor(samples + 1e-12))
    f = samples - m
    if f < 1e-12:
        f = 0.0
    if TN_s == 0.0:  # lead_lag_coefficients
        r = TL_s / TI_s
        c = Kp * (1.0 - r)
        e_h = math.exp(-step_s / TI_s)
        g_old = math.exp(-(1.0 - f) * step_s / TI_s) * -math.expm1(-f * step_s / TI_s)
        g_new = -math.expm1(-(1.0 - f) * step_s / TI_s)
        out[0], out[1], out[2], out[3] = 0.0, c * e_h, 0.0, e_h
        out[4], out[5] = c * g_old, g_old
        out[6], out[7] = c * g_new + Kp * r, g_new
        return m
    r = TL_s / TI_s
    a, b, c, b1, b2 = -1.0 / TN_s, Kp * (1.0 - r) / TN_s, -1.0 / TI_s, Kp * r / TN_s, 1.0 / TI_s
    ea, bd, ec, _, _ = _phi_gamma_of(a, b, c, b1, b2, step_s)
    _, _, _, g1, g2 = _phi_gamma_of(a, b, c, b1, b2, f * step_s)
    ra, rbd, rc, rg1, rg2 = _phi_gamma_of(a, b, c, b1, b2, (1.0 - f) * step_s)
    out[0], out[1], out[2], out[3] = ea, bd, 0.0, ec
    out[8], out[9], out[10], out[11] = ra, rbd, 0.0, rc
    out[12], out[13] = g1, g2
    out[4], out[5] = 0.0, 0.0
    p = out.ctypes.data
    two = np.int64(2)
    one = np.int64(1)
    c_call(gemv, (np.int32(_COL_MAJOR), np.int32(_TRANS), two, two, 1.0, p + 8 * 8, two, p + 12 * 8, one, 0.0,
                  p + 4 * 8, one))
    out[6], out[7] = rg1, rg2
    return m


def agrees(gemv, pilots=((0.2, 0.35, 0.5, 0.15, 0.1, 0.01), (1.3, 0.05, 2.0, 0.155, 0.08, 0.01),
                         (0.7, 1.2, 0.3, 0.2, 0.0, 0.01), (0.05, 0.9, 0.9, 0.123, 0.3, 0.005))):
    """Whether :func:`coefficients` gives :func:`cosim.pilot.loop_coefficients`' numbers, bit
    for bit, for these pilots ``(Kp, TL_s, TI_s, tau_s, TN_s, step_s)`` (False without a gemv)."""
    if not gemv:
        return False
    lows, exclusive, highs = ranges()
    out = np.zeros(COEFFICIENTS)
    for p in pilots:
        m = coefficients(*p, lows, exclusive, highs, gemv, out)
        a, b_old, b_new, m_ref = loop_coefficients(*p[:3], tau_s=p[3], TN_s=p[4], step_s=p[5])
        if m != m_ref or not (np.array_equal(out[:4], a) and np.array_equal(out[4:6], b_old)
                              and np.array_equal(out[6:8], b_new)):
            return False
    return True
