"""The vortex-ring inflow of :mod:`cosim.heli.vrs` (numeric form) compiled, to the bit: the tail
rotor's bracketed inflow solve when :func:`cosim.heli.shell_kernels.after_rotor` needs it.

Each function does the IEEE operations of its Python counterpart in the same order (numba
without fast-math). Python's ``max``/``min`` of two floats are written out (the first argument
unless the second compares greater/smaller: NaN as CPython has it), and CPython's ``x ** 2``
(the C library's ``pow``, which is not always ``x * x``: about 1 in 1,000 random doubles differ
in the last bit) is ``pow`` too: ``x ** two`` with ``two`` = 2.0 read at run time, which numba
and LLVM cannot turn into a product, as they do ``x ** 2`` and ``x ** 2.0`` (tests/
test_heli_shell.py). CPython's float ``**`` raises OverflowError where the result overflows;
so does :func:`inflow`.
"""

import math

import numba

from cosim.heli.rotor_kernels import glauert_root
from cosim.heli.vrs import VRS_K, VRS_M_FULL, VRS_M_OFF, VRS_X_END, VRS_X_FULL, VRS_X_ON, VRS_X_WM

__all__ = ["smoothstep", "vrs_weight", "windmill", "leishman", "bridge", "glauert", "inflow", "vrs_inflow",
           "newton_inflow"]

_K0, _K1, _K2, _K3, _K4 = VRS_K


@numba.njit(cache=True, nogil=True)
def smoothstep(t):
    """:func:`cosim.heli.vrs.smoothstep`."""
    return 0.0 if t <= 0.0 else 1.0 if t >= 1.0 else t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


@numba.njit(cache=True, nogil=True)
def vrs_weight(X, M):
    """:func:`cosim.heli.vrs.vrs_weight`."""
    wx = smoothstep((X - VRS_X_ON) / (VRS_X_FULL - VRS_X_ON))
    return 0.0 if wx == 0.0 else wx * (1.0 - smoothstep((M - VRS_M_FULL) / (VRS_M_OFF - VRS_M_FULL)))


@numba.njit(cache=True, nogil=True)
def windmill(X):
    """:func:`cosim.heli.vrs.windmill`."""
    a = 0.25 * X * X - 1.0
    if 0.0 > a:  # max(a, 0.0)
        a = 0.0
    return 1.0 / (0.5 * X + math.sqrt(a))


@numba.njit(cache=True, nogil=True)
def leishman(X):
    """:func:`cosim.heli.vrs.leishman`'s value (its first result)."""
    x = -X
    v = _K0 + x * (_K1 + x * (_K2 + x * (_K3 + x * _K4)))
    return v / _K0


@numba.njit(cache=True, nogil=True)
def _leishman_slope(X):
    x = -X
    dv = _K1 + x * (2.0 * _K2 + x * (3.0 * _K3 + x * 4.0 * _K4))
    return -dv / _K0


@numba.njit(cache=True, nogil=True)
def bridge(X):
    """:func:`cosim.heli.vrs.bridge`."""
    y0, m0 = leishman(VRS_X_END), _leishman_slope(VRS_X_END)
    y1 = windmill(VRS_X_WM)
    s1 = math.sqrt(0.25 * (VRS_X_WM * VRS_X_WM) - 1.0)  # VRS_X_WM ** 2 = 6.25 exactly either way
    m1 = -(0.5 + 0.25 * VRS_X_WM / s1) * y1 * y1
    h = VRS_X_WM - VRS_X_END
    t = (X - VRS_X_END) / h
    t2, t3 = t * t, t * t * t
    return ((2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + t) * h * m0
            + (-2.0 * t3 + 3.0 * t2) * y1 + (t3 - t2) * h * m1)


@numba.njit(cache=True, nogil=True)
def glauert(X, M):
    """:func:`cosim.heli.vrs.glauert` (numeric form)."""
    lo, hi = 0.0, (0.0 if 0.0 > X else X) + 1.0
    g = hi
    MM = M * M
    for _ in range(100):
        d = g - X
        q = d * d + MM
        f = g * g * q - 1.0
        if f == 0.0:
            return g
        if f > 0.0:
            hi = g
        else:
            lo = g
        df = 2.0 * g * (q + g * d)
        gn = g - f / df if df > 0.0 else lo - 1.0
        if not (lo < gn and gn < hi):
            gn = 0.5 * (lo + hi)
        if abs(gn - g) <= 1e-15 * g:
            return gn
        g = gn
    return g


@numba.njit(cache=True, nogil=True)
def inflow(ct, mu, mu_z, two):
    """:func:`cosim.heli.vrs.inflow` (its numeric form, ``_inflow_numeric``); ``two`` = 2.0."""
    s = 1.0 if ct >= 0.0 else -1.0
    nh = math.sqrt(0.5 * abs(ct))
    if nh < 1e-12:
        v2 = mu * mu + mu_z * mu_z
        return ct / (2.0 * math.sqrt(v2)) if v2 > 1e-24 else 0.0
    X, M = s * mu_z / nh, mu / nh
    w = vrs_weight(X, M)
    if w > 0.0:
        ga = leishman(X) if X <= VRS_X_END else windmill(X) if X >= VRS_X_WM else bridge(X)
        sq = (M * ga) ** two
        if abs(sq) == math.inf and abs(M * ga) < math.inf:
            raise OverflowError("(34, 'Numerical result out of range')")
        g_vrs = ga / math.sqrt(1.0 + sq)
    else:
        g_vrs = 0.0
    g = g_vrs if w == 1.0 else (1.0 - w) * glauert(X, M) + w * g_vrs
    return s * nh * g


@numba.njit(cache=True, nogil=True)
def vrs_inflow(ct_a, ct_l, mu, mu_z, kappa, nu, two):
    """:func:`cosim.heli.vrs.vrs_inflow` (numeric form); ``two`` = 2.0."""
    a, ha = nu, nu - inflow(ct_a + ct_l * (kappa * nu - mu_z), mu, mu_z, two)
    if ha == 0.0:
        return a
    d = -ha * (1.0 + 1e-9) - math.copysign(1e-15, ha)
    b = a + d
    hb = b - inflow(ct_a + ct_l * (kappa * b - mu_z), mu, mu_z, two)
    while ha * hb > 0.0:
        a, ha = b, hb
        d *= 2.0
        b = a + d
        hb = b - inflow(ct_a + ct_l * (kappa * b - mu_z), mu, mu_z, two)
    for _ in range(200):
        c = (a * hb - b * ha) / (hb - ha)
        hc = c - inflow(ct_a + ct_l * (kappa * c - mu_z), mu, mu_z, two)
        if hc == 0.0:
            return c
        if hc * hb < 0.0:
            a, ha = b, hb
        else:
            ha *= 0.5
        b, hb = c, hc
        ab = abs(b)
        if abs(b - a) <= 1e-14 * (ab if ab > 1.0 else 1.0):  # max(1.0, abs(b))
            break
    return b


@numba.njit(cache=True, nogil=True)
def newton_inflow(ct_a, ct_l, mu, mu_z, kappa, nu, vortex_ring, two):
    """:func:`cosim.heli.rotor._newton_inflow` (numeric form); ``two`` = 2.0."""
    nu0 = nu
    nu, step = glauert_root(ct_a, ct_l, mu, mu_z, kappa, nu)
    if not vortex_ring:
        return nu
    ct = ct_a + ct_l * (kappa * nu - mu_z)
    nh = math.sqrt(0.5 * abs(ct))
    if nh > 1e-12 and abs(step) < 1e-12:
        X = (1.0 if ct >= 0.0 else -1.0) * mu_z / nh
        if (X - VRS_X_ON) / (VRS_X_FULL - VRS_X_ON) <= 0.0 or vrs_weight(X, mu / nh) == 0.0:
            return nu
    return vrs_inflow(ct_a, ct_l, mu, mu_z, kappa, nu if abs(step) < 1e-12 else nu0, two)
