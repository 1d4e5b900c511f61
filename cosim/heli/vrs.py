"""The vortex-ring / turbulent-wake inflow, for cosim/heli/rotor.py (whose docstring derives
it): Leishman's empirical axial-descent curve, a C1 bridge to momentum theory's windmill brake
state, the C2 smoothstep of the blend, Glauert's normalised root that the blend starts from,
the blended inflow itself (:func:`inflow`) and the bracketed root of the rotor's coupled
inflow equation through it (:func:`vrs_inflow`).
"""

import math

from cosim.heli import solvers
from cosim.heli.ops import ops

#: Leishman (2006) sec. 2.14 empirical axial-descent curve, v_i/v_h = sum K[n] x^n for
#: -2 <= x = V_c/v_h <= 0; K[0] is the induced-power factor, divided out here (kappa is
#: applied by the caller), so that the curve is 1 in hover like momentum theory.
VRS_K = (1.15, -1.125, -1.372, -1.718, -0.655)
#: descent ratio X = mu_z/nu_h over which momentum theory hands over to the empirical curve
VRS_X_ON, VRS_X_FULL = 0.1, 0.5
#: descent ratio over which the empirical curve's end hands over to the windmill brake state
VRS_X_END, VRS_X_WM = 2.0, 2.5
#: edgewise ratio M = mu/nu_h over which the treatment fades back to Glauert's form
VRS_M_FULL, VRS_M_OFF = 0.7, 1.2


def smoothstep(t):
    """C2 quintic step: 0 for t <= 0, 1 for t >= 1."""
    if not ops.traced:  # the same branches without building them as closures
        return 0.0 if t <= 0.0 else 1.0 if t >= 1.0 else t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    return ops.where(t <= 0.0, lambda: 0.0, lambda: ops.where(
        t >= 1.0, lambda: 1.0, lambda: t * t * t * (10.0 + t * (-15.0 + 6.0 * t))))


def windmill(X):
    """Momentum theory's windmill brake state in axial descent, X >= 2 (v_i/v_h)."""
    return 1.0 / (0.5 * X + ops.sqrt(ops.max2(0.25 * X * X - 1.0, 0.0)))


def leishman(X):
    """Leishman's curve normalised on its hover value, and its X derivative (X = -x)."""
    k0, k1, k2, k3, k4 = VRS_K
    x = -X
    v = k0 + x * (k1 + x * (k2 + x * (k3 + x * k4)))
    dv = k1 + x * (2.0 * k2 + x * (3.0 * k3 + x * 4.0 * k4))
    return v / k0, -dv / k0


def bridge(X):
    """The C1 cubic Hermite bridge from Leishman's curve at X = 2 to the windmill state at 2.5."""
    y0, m0 = leishman(VRS_X_END)
    y1 = windmill(VRS_X_WM)
    s1 = math.sqrt(0.25 * VRS_X_WM ** 2 - 1.0)
    # d/dX [1/(X/2 + s)] = -(1/2 + X/(4 s)) / (X/2 + s)^2
    m1 = -(0.5 + 0.25 * VRS_X_WM / s1) * y1 * y1
    h = VRS_X_WM - VRS_X_END
    t = (X - VRS_X_END) / h
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * h * m0
            + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * h * m1)


def axial(X):
    """Ideal-rotor axial-descent inflow nu/nu_h at descent ratio X >= VRS_X_ON: Leishman's
    curve up to X = 2, a C1 cubic Hermite bridge to the windmill brake state by X = 2.5."""
    return ops.where(X <= VRS_X_END, lambda: leishman(X)[0], lambda: ops.where(
        X >= VRS_X_WM, lambda: windmill(X), lambda: bridge(X)))


def glauert(X, M):
    """Root g of Glauert's normalised equation g^2 ((g - X)^2 + M^2) = 1 (nu/nu_h), where
    it has one (everywhere outside X > 1.77, M < 0.61, the fold of the equation, which
    the vortex-ring region covers): Newton kept inside the bracket [0, max(X, 0) + 1]
    (f(0) = -1 < 0 <= f(max(X, 0) + 1)), bisecting when a step would leave it."""
    if ops.traced:
        return solvers.glauert_fixed(X, M)
    lo, hi = 0.0, max(X, 0.0) + 1.0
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
        if not lo < gn < hi:
            gn = 0.5 * (lo + hi)
        if abs(gn - g) <= 1e-15 * g:
            return gn
        g = gn
    return g


def vrs_weight(X, M):
    """Weight of the vortex-ring treatment: 0 outside X > VRS_X_ON, M < VRS_M_OFF."""
    wx = smoothstep((X - VRS_X_ON) / (VRS_X_FULL - VRS_X_ON))
    if not ops.traced:
        return 0.0 if wx == 0.0 else wx * (1.0 - smoothstep((M - VRS_M_FULL) / (VRS_M_OFF - VRS_M_FULL)))
    return ops.where(wx == 0.0, lambda: 0.0, lambda: wx * (
        1.0 - smoothstep((M - VRS_M_FULL) / (VRS_M_OFF - VRS_M_FULL))))


def inflow(ct, mu, mu_z):
    """Uniform induced inflow nu (before kappa) for thrust ct at edgewise mu and axial mu_z
    (mu_z > 0 against the induced flow, i.e. descent): a smooth, single-valued function.

    Outside the vortex-ring region this is Glauert's momentum root
    nu = C_T / (2 sqrt(mu^2 + (nu - mu_z)^2)); inside, it is blended with the empirical
    curve (see ``vrs_inflow``)."""
    if ops.traced:
        return ops.call("inflow", _inflow, ct, mu, mu_z)
    return _inflow_numeric(ct, mu, mu_z)


def _inflow_numeric(ct, mu, mu_z):
    """:func:`_inflow` in numeric runs, its ``ops.where`` branches (and :func:`axial`'s) as
    Python ones: the same operations (the rotor's vortex-ring solve calls this often)."""
    s = 1.0 if ct >= 0.0 else -1.0
    nh = math.sqrt(0.5 * abs(ct))
    if nh < 1e-12:
        v2 = mu * mu + mu_z * mu_z
        return ct / (2.0 * math.sqrt(v2)) if v2 > 1e-24 else 0.0
    X, M = s * mu_z / nh, mu / nh
    w = vrs_weight(X, M)
    if w > 0.0:
        ga = leishman(X)[0] if X <= VRS_X_END else windmill(X) if X >= VRS_X_WM else bridge(X)
        g_vrs = ga / math.sqrt(1.0 + (M * ga) ** 2)
    else:
        g_vrs = 0.0
    g = g_vrs if w == 1.0 else (1.0 - w) * glauert(X, M) + w * g_vrs
    return s * nh * g


def _inflow(ct, mu, mu_z):
    w_ = ops.where
    s = w_(ct >= 0.0, lambda: 1.0, lambda: -1.0)
    nh = ops.sqrt(0.5 * ops.fabs(ct))

    def small():
        v2 = mu * mu + mu_z * mu_z
        return w_(v2 > 1e-24, lambda: ct / (2.0 * ops.sqrt(v2)), lambda: 0.0)

    def regular():
        X, M = s * mu_z / nh, mu / nh
        w = vrs_weight(X, M)

        def vrs():
            ga = axial(X)
            return ga / ops.sqrt(1.0 + (M * ga) ** 2)

        g_vrs = w_(w > 0.0, vrs, lambda: 0.0)
        g = w_(w == 1.0, lambda: g_vrs, lambda: (1.0 - w) * glauert(X, M) + w * g_vrs)
        return s * nh * g

    return w_(nh < 1e-12, small, regular)


def _vrs_residual(v, ct_a, ct_l, mu, mu_z, kappa):
    """h(v) of :func:`vrs_inflow`."""
    return v - inflow(ct_a + ct_l * (kappa * v - mu_z), mu, mu_z)


def vrs_inflow(ct_a, ct_l, mu, mu_z, kappa, nu):
    """Root of h(nu) = nu - inflow(ct_a + ct_l (kappa nu - mu_z), mu, mu_z), bracketed.

    ``inflow`` increases with C_T and C_T falls with nu (ct_l < 0), so h increases with a
    slope of at least 1 and its root is unique and lies within ``|h(nu)|`` of ``nu``: the step
    -h(nu) brackets it (stepping further out if rounding says otherwise), and the Illinois
    (modified regula falsi) method, which keeps the bracket, finds it."""
    def h(v):
        return _vrs_residual(v, ct_a, ct_l, mu, mu_z, kappa)

    if ops.traced:
        return solvers.illinois_fixed(_vrs_residual, nu, (ct_a, ct_l, mu, mu_z, kappa))
    a, ha = nu, h(nu)
    if ha == 0.0:
        return a
    d = -ha * (1.0 + 1e-9) - math.copysign(1e-15, ha)
    b, hb = a + d, h(a + d)
    while ha * hb > 0.0:
        a, ha = b, hb
        d *= 2.0
        b, hb = a + d, h(a + d)
    for _ in range(200):
        c = (a * hb - b * ha) / (hb - ha)
        hc = h(c)
        if hc == 0.0:
            return c
        if hc * hb < 0.0:
            a, ha = b, hb
        else:
            ha *= 0.5
        b, hb = c, hc
        if abs(b - a) <= 1e-14 * max(1.0, abs(b)):
            break
    return b
