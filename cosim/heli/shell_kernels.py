"""The scalar arithmetic of :meth:`cosim.heli.model.Helicopter.f` after the main rotor's loads,
compiled: the same numbers as its Python form, to the bit.

After :meth:`cosim.heli.rotor.MainRotor.loads` (whose dot products and 3x3 solve stay numpy's
BLAS calls) ``f`` does some 400 scalar float operations in Python: the main rotor's loads
carried to body axes, the tail rotor (:meth:`cosim.heli.rotor.TailRotor.loads` with its
Glauert inflow), the fuselage and the two surfaces (:mod:`cosim.heli.airframe`), the rigid
body and the engine. :func:`after_rotor` does them in one call (the tail rotor's vortex-ring
inflow by :mod:`cosim.heli.vrs_kernels`), each IEEE operation on the
same operands in the same order as the Python expressions (written the same way, so the
order is Python's left to right; numba compiles without fast-math: no reassociation, no
fused multiply-add), with the same libm calls (``sin``, ``cos``, ``atan2``, ``asin``,
``tanh``, ``sqrt``: CPython's math module calls the C library's, as numba does; tests/
test_heli_shell.py holds them equal on many inputs). What it does not reproduce it leaves to
the Python form, which then computes the whole ``f`` (:func:`after_rotor` returns False):

* a state that is not finite (CPython raises on ``sin(inf)``, its ``min``/``max`` and
  ``bisect`` treat NaN their own way), an incidence that is NaN, a pitch attitude at +-90 deg
  (the Python form raises);
* ``math.hypot`` (CPython's own algorithm, not the C library's) and ``omega ** 2`` (CPython's
  ``pow``) are computed by the caller and passed in.

The aircraft's constants come in one array (:data:`C_NAMES` order, ``Helicopter.shell_constants``), the
fuselage's tables in two (rows: abscissa, then the tables that share it). The signature is
explicit (and :func:`earth_from_body`'s, which Python calls too), so they are compiled (or read
from numba's cache) on import, before a study's cases fork; the functions they call are compiled
into them (their own signatures are left to numba: each one given would be loaded on import).
numba keys a cached function on its own file only: after editing vrs_kernels.py or
rotor_kernels.py, touch this file (tests/test_heli_shell.py would show the stale copy).
"""

import math

import numba

from cosim.heli.vrs_kernels import newton_inflow

__all__ = ["C_NAMES", "earth_from_body", "after_rotor", "segment", "inflow_flap"]

#: the constants' order in the array :func:`after_rotor` takes
C_NAMES = ("rho", "R", "mr_area", "half_k", "cs", "ss", "xh", "zh", "gear_tr", "tR", "xt", "zt", "tr_area",
           "fin_blockage", "tr_lock", "tr_k", "tr_flap_spring", "tr_flap_inertia", "tr_k3", "tr_delta0",
           "tr_delta2", "tr_solidity", "tr_k_profile", "tr_vortex_ring",
           "Sp", "Ss", "fl", "fxa", "fza",
           "t_x", "t_z", "t_S", "t_a", "t_i0", "t_clmax", "t_d0", "t_d1", "t_d2",
           "n_x", "n_z", "n_S", "n_a", "n_i0", "n_clmax", "n_d0", "n_d1", "n_d2",
           "m", "g", "Ixx", "Iyy", "Izz", "Ixz", "J00", "J02", "J11", "J20", "J22",
           "e_inertia", "e_k3", "e_tau", "e_omega_i", "pow_two")
(RHO, R, MR_AREA, HALF_K, CS, SS, XH, ZH, GEAR_TR, TR_R, XT, ZT, TR_AREA, FIN_BLOCKAGE, TR_LOCK, TR_K,
 TR_FLAP_SPRING, TR_FLAP_INERTIA, TR_K3, TR_DELTA0, TR_DELTA2, TR_SOLIDITY, TR_K_PROFILE, TR_VORTEX_RING,
 SP, SS_F, FL, FXA, FZA, TAILPLANE, FIN, M_KG, G, IXX, IYY, IZZ, IXZ, J00, J02, J11, J20, J22,
 E_INERTIA, E_K3, E_TAU, E_OMEGA_I, POW_TWO) = (*range(29), 29, 38, *range(47, 63))


@numba.njit("void(float64[:, ::1], float64, float64, float64)", cache=True, nogil=True)
def earth_from_body(E, phi, theta, psi):
    """:func:`cosim.inverse.earth_from_body` (L_EB, 3-2-1 Euler angles) written to ``E`` (3, 3)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    E[0, 0], E[0, 1], E[0, 2] = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
    E[1, 0], E[1, 1], E[1, 2] = ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp
    E[2, 0], E[2, 1], E[2, 2] = -st, sf * ct, cf * ct


@numba.njit(cache=True, nogil=True)
def segment(x, v):
    """``(i, inside)``: :func:`cosim.heli.airframe._segment`'s segment (``bisect_right(x, v) - 1``)
    for v not NaN; inside 0 below the table (i = 0) or above it (i = -1)."""
    n = x.size
    if v <= x[0]:
        return 0, 0
    if v >= x[n - 1]:
        return n - 1, 0
    lo, hi = 0, n
    while lo < hi:  # bisect.bisect_right's loop
        mid = (lo + hi) // 2
        if v < x[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1, 1


@numba.njit(cache=True, nogil=True)
def _lookup(tab, row, i, inside, t):
    y = tab[row]
    return y[i] + t * (y[i + 1] - y[i]) if inside else y[i]


@numba.njit(cache=True, nogil=True)
def _surface(c, k, xz, u, v, w, p, q, r, rho):
    """:meth:`cosim.heli.airframe.Surface.loads` with its constants at ``c[k:k + 9]``."""
    x, z, S, a, i0, clmax, d0, d1, d2 = c[k], c[k + 1], c[k + 2], c[k + 3], c[k + 4], c[k + 5], c[k + 6], \
        c[k + 7], c[k + 8]
    ul = u + q * z
    vl = v + r * x - p * z
    wl = w - q * x
    a_, n_ = (ul, wl) if xz else (ul, vl)
    V2 = a_ * a_ + n_ * n_
    if V2 < 1e-8:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    V = math.sqrt(V2)
    alpha = (math.atan2(n_, a_) if a_ >= 0.0 else math.atan2(n_, -a_)) + i0
    cl = clmax * math.tanh(a * alpha / clmax)
    cd = d0 + d1 * alpha + d2 * alpha * alpha
    qS = 0.5 * rho * V2 * S
    fa = qS * (cl * n_ - cd * a_) / V
    fn = qS * (-cl * a_ - cd * n_) / V
    if xz:
        X, Y, Z = fa, 0.0, fn
    else:
        X, Y, Z = fa, fn, 0.0
    return X, Y, Z, -z * Y, z * X - x * Z, x * Y


@numba.njit("boolean(float64[::1], float64[::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64, "
            "float64, float64, float64, float64, float64, float64, float64, float64, float64, float64, float64, "
            "float64, float64, float64, float64, float64, float64, float64, float64, float64, float64)",
            cache=True, nogil=True)
def after_rotor(out, c, ta, tb, E, uu, v, w, p, q, r, phi, th, psi, om, qe, t0tr, cw, sw,
                cx, cy, ct, cq, b1c, b1s, hyp_t, omt_sq):
    """Write ``f(x, u)`` (11,) to ``out[:11]`` and L_EB(phi, th, psi) to ``E`` (3, 3) (as
    :func:`earth_from_body` builds it) from the state, the tail-rotor collective ``t0tr``, the
    main rotor's hub-wind direction ``cw``, ``sw`` and loads ``cx .. b1s``
    (:meth:`cosim.heli.rotor.MainRotor.loads`), ``hyp_t`` = ``math.hypot`` of the tail rotor's
    in-plane velocity and ``omt_sq`` = ``(om * gear_tr) ** 2``; False (``out`` unspecified)
    where the Python form must compute it (module docstring)."""
    for a in (uu, v, w, p, q, r, phi, th, psi, om, qe, t0tr, cw, sw, cx, cy, ct, cq, b1c, b1s, hyp_t, omt_sq):
        if not abs(a) < math.inf:
            return False
    rho = c[RHO]
    OR = om * c[R]
    # ---- main rotor, hub-wind -> shaft -> body (Helicopter._loads_at)
    f0 = rho * c[MR_AREA] * OR * OR
    Xw, Yw, Zw = f0 * cx, f0 * cy, -f0 * ct
    half_k = c[HALF_K]
    Lw, Mw = -half_k * b1s, -half_k * b1c
    Q_R = f0 * c[R] * cq
    Xs, Ys = cw * Xw - sw * Yw, sw * Xw + cw * Yw
    Ls, Ms = cw * Lw - sw * Mw, sw * Lw + cw * Mw
    Zs = Zw
    cs, ss, xh, zh = c[CS], c[SS], c[XH], c[ZH]
    X = cs * Xs - ss * Zs
    Y = Ys
    Z = ss * Xs + cs * Zs
    L = cs * Ls - ss * Q_R + (-zh * Y)
    M = Ms + (zh * X - xh * Z)
    N = ss * Ls + cs * Q_R + (xh * Y)
    # ---- tail rotor (TailRotor.loads, _newton_inflow)
    omt = om * c[GEAR_TR]
    tR = c[TR_R]
    ORt = omt * tR
    xt, zt = c[XT], c[ZT]
    vt = v + r * xt - p * zt
    mu = hyp_t / ORt
    mu_z = -vt / ORt
    gl = c[TR_LOCK] / (1.0 + c[TR_FLAP_SPRING] / (c[TR_FLAP_INERTIA] * omt_sq))
    k, k3 = c[TR_K], c[TR_K3]
    mu2 = mu * mu
    den = 1.0 - k3 * gl * (1.0 + mu2) / 8.0
    th_a = t0tr / den
    th_l = -k3 * gl / 6.0 / den
    ct_a = k * th_a * (1.0 / 3.0 + 0.5 * mu2)
    ct_l = k * (th_l * (1.0 / 3.0 + 0.5 * mu2) - 0.5)
    a = abs(ct_a - ct_l * mu_z)
    if 1e-6 > a:  # Python's max(a, 1e-6)
        a = 1e-6
    nu = newton_inflow(ct_a, ct_l, mu, mu_z, 1.0, math.sqrt(a / 2.0), c[TR_VORTEX_RING] != 0.0, c[POW_TWO])
    lam = nu - mu_z
    ctt = ct_a + ct_l * lam
    delta = c[TR_DELTA0] + c[TR_DELTA2] * ctt * ctt
    cqt = ctt * lam + c[TR_SOLIDITY] * delta / 8.0 * (1.0 + c[TR_K_PROFILE] * mu2)
    f0t = rho * c[TR_AREA] * ORt * ORt
    T_T = f0t * ctt * c[FIN_BLOCKAGE]
    Q_T = f0t * tR * cqt
    Y += T_T
    L += -zt * T_T
    N += xt * T_T
    # ---- fuselage (Fuselage.loads)
    V2 = uu * uu + v * v + w * w
    if V2 < 1e-8:
        X0, Y0, Z0, L0, M0, N0 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    else:
        V = math.sqrt(V2)
        alpha = math.atan2(w, uu) if uu >= 0.0 else math.atan2(w, -uu)
        sb = v / V
        if sb < 1.0:  # Python's max(-1.0, min(1.0, sb))
            sb = sb if sb > -1.0 else -1.0
        else:
            sb = 1.0
        beta = math.asin(sb)
        if alpha != alpha or beta != beta:
            return False
        i, inside = segment(ta[0], alpha)
        t = (alpha - ta[0, i]) / (ta[0, i + 1] - ta[0, i]) if inside else 0.0
        cd_a, cm_a = _lookup(ta, 1, i, inside, t), _lookup(ta, 2, i, inside, t)
        i, inside = segment(tb[0], beta)
        t = (beta - tb[0, i]) / (tb[0, i + 1] - tb[0, i]) if inside else 0.0
        cd_b, cy_b = _lookup(tb, 1, i, inside, t), _lookup(tb, 2, i, inside, t)
        cl_b, cn_b = _lookup(tb, 3, i, inside, t), _lookup(tb, 4, i, inside, t)
        qd = 0.5 * rho * V2
        Sp, Ss, fl = c[SP], c[SS_F], c[FL]
        D = qd * (Sp * cd_a + Ss * cd_b)
        X0 = -D * uu / V
        Y0 = -D * v / V + qd * Ss * cy_b
        Z0 = -D * w / V
        L0 = qd * Ss * fl * cl_b
        M0 = qd * Sp * fl * cm_a
        N0 = qd * Ss * fl * cn_b
        xa, za = c[FXA], c[FZA]
        L0 += -za * Y0
        M0 += za * X0 - xa * Z0
        N0 += xa * Y0
    X1, Y1, Z1, L1, M1, N1 = _surface(c, TAILPLANE, True, uu, v, w, p, q, r, rho)
    X2, Y2, Z2, L2, M2, N2 = _surface(c, FIN, False, uu, v, w, p, q, r, rho)
    X = X + X0 + X1 + X2
    Y = Y + Y0 + Y1 + Y2
    Z = Z + Z0 + Z1 + Z2
    L = L + L0 + L1 + L2
    M = M + M0 + M1 + M2
    N = N + N0 + N1 + N2
    # ---- rigid body and engine (Helicopter.f, Engine.rates)
    m, g = c[M_KG], c[G]
    sph, cph = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(th), math.cos(th)
    if abs(cth) < 1e-6:
        return False
    Ixx, Iyy, Izz, Ixz = c[IXX], c[IYY], c[IZZ], c[IXZ]
    h0 = Ixx * p - Ixz * r
    h1 = Iyy * q
    h2 = -Ixz * p + Izz * r
    m0 = L - (q * h2 - r * h1)
    m1 = M - (r * h0 - p * h2)
    m2 = N - (p * h1 - q * h0)
    out[3] = c[J00] * m0 + c[J02] * m2
    out[4] = c[J11] * m1
    out[5] = c[J20] * m0 + c[J22] * m2
    tq = q * sph + r * cph
    out[0] = X / m - g * sth - (q * w - r * v)
    out[1] = Y / m + g * cth * sph - (r * uu - p * w)
    out[2] = Z / m + g * cth * cph - (p * v - q * uu)
    out[6] = p + tq * sth / cth
    out[7] = q * cph - r * sph
    out[8] = tq / cth
    out[9] = (qe - (Q_R + c[GEAR_TR] * Q_T)) / c[E_INERTIA]
    out[10] = (c[E_K3] * (c[E_OMEGA_I] - om) - qe) / c[E_TAU]
    earth_from_body(E, phi, th, psi)
    return True


@numba.njit("boolean(float64[::1], float64[:, ::1], float64, float64, float64, float64, float64, float64, float64, "
            "float64, float64, float64, boolean, boolean, float64, float64, float64)", cache=True, nogil=True)
def inflow_flap(out, sol, k, t_theta, t_pq, t_l, d0, d1, d_rc, d2, mu, mu_z, skew, vortex_ring, delta0, delta2,
                two):
    """:meth:`cosim.heli.rotor.MainRotor.loads` between its solve and its in-plane integrands:
    C_T's parts (``k`` = sigma a / 2 and the dot products ``w uT^2 theta``, ``w uT upq``,
    ``w uT``, ``TW s0``, ``TW s1``, ``w uT rc``, ``TW s2``), the inflow (Glauert's root, the
    vortex ring's if ``vortex_ring``) with the wake-skew gradient (``skew``), the flapping from
    the solve's columns ``sol`` (3, 3), C_T and the profile drag delta:
    ``out[:8] = (b0, b1c, b1s, nu, lam1c, lam, ct, delta)``. False if ``sol`` is not finite.
    ``two`` = 2.0, at run time (see :mod:`cosim.heli.vrs_kernels`)."""
    finite = True
    for i in range(3):
        for j in range(3):
            if not abs(sol[i, j]) < math.inf:
                finite = False
    ct_a = k * (t_theta - t_pq - d0)
    ct_l = k * (-t_l - d1)
    ct_c = k * (-d_rc - d2)
    a = abs(ct_a - ct_l * mu_z)
    nu = newton_inflow(ct_a, ct_l, mu, mu_z, 1.0, math.sqrt((a if not 1e-6 > a else 1e-6) / 2.0), vortex_ring, two)
    lam1c = 0.0
    if skew and mu > 0.0:
        a = abs(nu - mu_z)
        lam1c = nu * mu / (math.sqrt(mu * mu + a * a) + a)
        ct_a = ct_a + ct_c * lam1c
        a = abs(ct_a - ct_l * mu_z)
        nu = newton_inflow(ct_a, ct_l, mu, mu_z, 1.0, math.sqrt((a if not 1e-6 > a else 1e-6) / 2.0), vortex_ring,
                           two)
    lam = nu - mu_z
    for i in range(3):
        out[i] = sol[i, 0] + sol[i, 1] * lam + sol[i, 2] * lam1c
    ct = ct_a + ct_l * lam
    out[3], out[4], out[5], out[6], out[7] = nu, lam1c, lam, ct, delta0 + delta2 * ct * ct
    return finite
