r"""Closed-loop poles of the pilot loop on plant data (the delay exact), and which are the plant's own.

The characteristic equation of the pilot loop of design section 1 with its pure delay is a
quasi-polynomial (:func:`loop_poles`); its rightmost roots decide stability, and they come from
a Pade approximant's polynomial roots refined by Newton's iteration on the exact equation.
:mod:`cosim.margins` re-exports these names beside the margins; :mod:`cosim.margins_grid`
finds the same poles for many pilots at once.

Poles the attitude loop does not hold: the hover phugoid appears in the roll and yaw transfer
functions as an unstable pair nearly cancelled by a zero, and no gain in that axis moves it
far; in sideways flight the lateral plant has an unstable pair of its own (at 20 kt, the
side-step level 1 trim, +0.22 +- 0.16j 1/s) beside a right-half-plane zero pair (+0.04 +-
0.43j): the roll loop moves the pair from the pole towards the zero, and no pilot within the
bounds takes it into the left half plane (computed, a 7 x 7 x 7 grid over the bounds and
Nelder-Mead from its best: the least unstable pilot loop, +0.033 1/s, is at Kp = 0.26, TL =
0.39 s, TI = 0.1 s, with a phase margin of -21 deg; keeping 30 deg and 6 dB, +0.063 1/s). These are slow modes, an order of
magnitude below the crossover, that a pilot holds with his outer (position, speed) loops, not
with the attitude loop analysed here (McRuer and Krendel 1974, multiloop structure: the outer
loops close at a fraction of the inner loop's crossover). A closed-loop pole is counted as
such a plant mode (reported in ``plant_own_unstable_poles``, not held against the pilot) when
its nearest open-loop plant pole is unstable and within :data:`PLANT_POLE_RADIUS` (50 %) of
that pole's modulus, and it lies below half the crossover frequency; or when it lies between
that unstable pole ``p`` and a right-half-plane plant zero ``z`` (no further from either than
they are from each other, ``|s - p| <= |z - p|`` and ``|s - z| <= |z - p|``): the root-locus
branch that leaves ``p`` ends on ``z``, so raising or lowering this loop's gain only slides the
pole between two right-half-plane points and no pilot of this structure stabilises it (the 20 kt pair: the least unstable pilot within the
bounds, above, leaves it at +0.033 1/s, next to the zero's +0.036); or when it is within
:data:`UNMOVED_RADIUS` (5 %) of an unstable plant pole at any frequency (the loop left it where
it was). A pole the loop moved near the crossover, or away from the plant's slow pole-zero
region (a pilot-induced oscillation), is the pilot loop's.
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["loop_poles", "poles_of", "pade", "pilot_loop_max_real", "classify_poles", "PLANT_POLE_RADIUS",
           "UNMOVED_RADIUS", "STABILITY_PADE_ORDER"]

#: A slow closed-loop pole within this fraction of an unstable open-loop plant pole's modulus
#: is that plant mode's (see the module docstring).
PLANT_POLE_RADIUS = 0.50
#: A closed-loop pole within this fraction of an unstable plant pole's modulus is one the pilot
#: loop did not move at all, at any frequency (e.g. the hover phugoid under a low yaw gain).
UNMOVED_RADIUS = 0.05
#: The Pade order whose polynomial roots start Newton's iteration on the exact characteristic
#: equation in :func:`loop_poles`.
STABILITY_PADE_ORDER = 6


@functools.lru_cache(maxsize=64)
def pade(tau_s, order):
    """Numerator and denominator (highest power first) of the ``(order, order)`` Pade
    approximant of ``exp(-tau s)``: ``c_k = (2n - k)! n! / ((2n)! k! (n - k)!)``."""
    n = order
    c = [math.factorial(2 * n - k) * math.factorial(n) / (math.factorial(2 * n) * math.factorial(k)
                                                          * math.factorial(n - k)) for k in range(n + 1)]
    den = np.array([c[k] * tau_s ** k for k in range(n, -1, -1)])
    num = np.array([c[k] * (-tau_s) ** k for k in range(n, -1, -1)])
    return num, den


def loop_poles(record, Kp, TL_s, TI_s, tau_s, TN_s, pade_order=STABILITY_PADE_ORDER):
    r"""Closed-loop poles (1/s) of the pilot loop on plant data, the delay exact.

    ``1 + Y_p P = 0`` is the quasi-polynomial equation

    .. math:: f(s) = D(s) + N(s)\,e^{-\tau s} = 0, \quad
              D = \mathrm{den}\,(1 + T_{act} s)(1 + T_I s)(1 + T_N s), \quad
              N = \mathrm{sign}\,K_p\,\mathrm{num}\,(1 + T_L s),

    of retarded type (``deg N < deg D``): it has infinitely many roots, but only finitely many
    in any half plane ``Re s > c``, the others running off to the left as ``Re s ~ -(k/tau)
    ln|s|`` with ``k`` the relative degree (Bellman and Cooke, *Differential-Difference
    Equations*, 1963), so the rightmost roots, which decide stability, are the slow ones a Pade
    approximant finds. The roots of ``D Q_d + N Q_n`` (``Q_n/Q_d`` the Pade approximant of
    order ``pade_order``) start Newton's iteration on the exact ``f``; a root is kept refined
    when the iteration converges to a relative residual below 1e-10 (near the Pade roots' own
    spurious ones, ``|tau s|`` of the order of ``pade_order``, it need not, and those are
    left as found: far left of the slow poles that matter).

    Returns
    -------
    numpy.ndarray of complex
        The roots, the exact-delay ones refined.
    """
    den_act = np.convolve(np.asarray(record["den"], dtype=float), [float(record["actuator_tau_s"]), 1.0])
    return poles_of(den_act, float(record["sign"]), np.asarray(record["num"], dtype=float),
                    Kp, TL_s, TI_s, tau_s, TN_s, pade_order)


def poles_of(den_act, sign, num, Kp, TL_s, TI_s, tau_s, TN_s, pade_order=STABILITY_PADE_ORDER):
    """:func:`loop_poles` from the plant's polynomials (:meth:`cosim.margins.PlantResponse.plant_polynomials`)."""
    conv = np.convolve
    D = conv(den_act, conv([TI_s, 1.0], [TN_s, 1.0]))
    N = sign * Kp * conv(num, [TL_s, 1.0])
    if tau_s <= 0.0:
        return np.roots(np.polyadd(D, N))
    qn, qd = pade(float(tau_s), int(pade_order))
    roots = np.roots(np.polyadd(conv(D, qd), conv(N, qn))).astype(complex)
    # Newton on the exact f, all roots near enough to be refined at once: powers of s once per
    # iteration give D, N and their derivatives as four dot products
    keep = np.flatnonzero(np.abs(tau_s * roots) < 0.5 * pade_order)
    s = roots[keep]
    nD, nN = D.size - 1, N.size - 1
    dD, dN = D[:-1] * np.arange(nD, 0, -1), N[:-1] * np.arange(nN, 0, -1)
    for _ in range(6):
        V = s[:, None] ** np.arange(nD, -1, -1)
        Dv, Nv = V @ D, V[:, nD - nN:] @ N
        e = np.exp(-tau_s * s)
        f = Dv + Nv * e
        step = f / (V[:, 1:] @ dD + e * (V[:, nD - nN + 1:] @ dN - tau_s * Nv))
        s = s - step
        if np.all(np.abs(step) <= 1e-13 * (1.0 + np.abs(s))):
            break
    V = s[:, None] ** np.arange(nD, -1, -1)
    Dv, Nv = V @ D, (V[:, nD - nN:] @ N) * np.exp(-tau_s * s)
    ok = np.abs(Dv + Nv) <= 1e-10 * (np.abs(Dv) + np.abs(Nv))
    roots[keep[ok]] = s[ok]
    return roots


def pilot_loop_max_real(plant_response, Kp, TL_s, TI_s, tau_s, TN_s, crossover_rad_s):
    """The largest real part (1/s) of the pilot loop's closed-loop poles (exact delay,
    :func:`loop_poles`), the plant's own unstable modes left out (:func:`classify_poles`);
    ``-inf`` when the pilot loop has no pole, NaN without plant data."""
    if plant_response.record is None:
        return math.nan
    cl = poles_of(*plant_response.plant_polynomials(), Kp, TL_s, TI_s, tau_s, TN_s)
    pilot, _ = classify_poles(cl, plant_response.plant_poles, crossover_rad_s, plant_response.plant_zeros)
    return float(np.max(pilot.real)) if pilot.size else -math.inf


def classify_poles(closed_loop_poles, plant_poles, crossover_rad_s, plant_zeros=()):
    """Split closed-loop poles (1/s) into the pilot loop's and the plant's own.

    Parameters
    ----------
    closed_loop_poles, plant_poles : array_like of complex
        The pilot loop's closed-loop poles and the open-loop plant poles (1/s).
    crossover_rad_s : float
        The loop's gain crossover (rad/s); NaN or None for none.
    plant_zeros : array_like of complex, optional
        The plant zeros (1/s): a pole held between an unstable plant pole and a
        right-half-plane zero is the plant's own (see the module docstring).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The pilot loop's poles and the plant's own (see the module docstring for the rule).

    Example
    -------
    >>> pilot, own = classify_poles([0.06 + 0.30j, -2.0], [0.217 + 0.16j, -0.37], 1.5,
    ...                             [0.036 + 0.434j])
    >>> own, pilot
    (array([0.06+0.3j]), array([-2.+0.j]))
    """
    cl = np.asarray(closed_loop_poles, dtype=complex)
    ol = np.asarray(plant_poles, dtype=complex)
    zr = np.asarray(plant_zeros, dtype=complex)
    wc = crossover_rad_s if crossover_rad_s and math.isfinite(crossover_rad_s) else math.inf
    rhp_zeros = zr[zr.real > 0.0]
    own = np.zeros(cl.size, dtype=bool)
    for i, p in enumerate(cl):
        if not ol.size:
            continue
        d = np.abs(ol - p)
        j = int(np.argmin(d))
        if ol[j].real < 0.0:
            continue
        # the plant's own: a pole the loop leaves where it was (within UNMOVED_RADIUS), or a
        # slow one below half the crossover still near its open-loop place, or one on its way
        # from that pole to a slow right-half-plane zero (the branch ends there: no gain of
        # this loop takes it out of the right half plane)
        gap = np.abs(rhp_zeros - ol[j])
        held = bool(np.any((d[j] <= gap) & (np.abs(rhp_zeros - p) <= gap)))
        own[i] = (d[j] <= UNMOVED_RADIUS * abs(ol[j]) or (abs(p) < 0.5 * wc and d[j] <= PLANT_POLE_RADIUS * abs(ol[j]))
                  or held)
    return cl[~own], cl[own]
