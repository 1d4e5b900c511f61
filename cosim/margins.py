r"""Stability margins of the pilot loop and how good a pilot a fitted loop is.

The open loop of design section 1 is ``L(j w) = Y_p(j w) P(j w)``, with the precision pilot
``Y_p`` (its delay exact, ``exp(-j w tau)``, never a Pade approximant here) and the plant
response ``P`` seen by the pilot: actuator, plant and orientation sign. ``P`` comes either from
plant data (``sign num/den / (1 + T_act s)``, :func:`PlantResponse.from_record`) or from a
measurement through the FMU (:mod:`cosim.bode`, :func:`PlantResponse.from_measurement`).

Margins (classical definitions, e.g. Franklin, Powell and Emami-Naeini, *Feedback Control of
Dynamic Systems*, section 6.4):

- phase margin: ``180 deg + angle L`` at a gain crossover (``|L|`` falling through 1), the
  smallest over all gain crossovers, the angle continuous from the grid's lowest frequency
  and reduced to (-180, 180] deg;
- gain margin: ``-20 log10 |L|`` at a phase crossover (angle ``L`` through -180 deg modulo
  360) where ``|L| < 1``, the smallest: how much more gain the loop takes before the Nyquist
  curve reaches -1.

Margins and stability. With unstable open-loop plant poles (the hover phugoid, the lateral
modes in sideways flight) margins read off the frequency response do not by themselves say the
closed loop is stable: the Nyquist criterion counts the encirclements of -1 against the number
of unstable open-loop poles (Franklin et al., section 6.3), and a loop can show 30 deg and 6 dB
while a slow pair stays in the right half plane. The margins say how much phase or gain the
loop takes before its stability changes, so they mean what they say only once the closed loop
is known to be stable. The closed-loop poles therefore come with every margin here: from plant
data, the exact-delay roots of the characteristic equation (:func:`loop_poles`), which the
margin estimate also constrains (:class:`cosim.fit.MarginConstraints`); a measured response has
no poles, and there only the margins are known.

Loop quality. A pilot loop is ``adequate`` when its phase margin is at least
:data:`ADEQUATE_PHASE_MARGIN_DEG` (30 deg) and its gain margin at least
:data:`ADEQUATE_GAIN_MARGIN_DB` (6 dB) and its own closed-loop poles are stable; ``unstable``
when a pole of the pilot loop has a non-negative real part (or, with a measured plant and
no poles, a margin is not positive); ``marginal`` otherwise.

Why 30 deg and 6 dB. For automatic flight-control loops MIL-F-9490D (1975), table I, requires
6 dB of gain margin and 45 deg of phase margin; the general design rule is a phase margin of
30-60 deg and a gain margin above 6 dB for satisfactory performance (Ogata, *Modern Control
Engineering*, on phase and gain margins), a second-order loop's closed-loop damping being about
``PM / 100`` (Franklin et al., section 6.4: 30 deg gives a damping ratio near 0.3). For the loop
a human closes, the crossover model (McRuer and Jex, "A review of quasi-linear pilot models",
IEEE Trans. Human Factors in Electronics HFE-8, 1967; McRuer and Krendel, *Mathematical Models
of Human Pilot Behavior*, AGARDograph AG-188, 1974) says the pilot adapts gain and lead so that
near crossover ``Y_p Y_c ~ w_c exp(-tau_e s) / s``, whose phase margin is ``90 deg - w_c tau_e``:
with this pilot's delay and neuromuscular lag (tau + T_N = 0.25 s as an effective delay) and the
crossovers of 2-4 rad/s fitted here, that is 33-61 deg (our arithmetic on the model, not a
number quoted from it). We take the lower end, 30 deg, for a pilot who trades margin for
bandwidth in an aggressive precision task (45 deg is the automatic loop's, which must hold it
over the flight envelope and the tolerances), and keep the 6 dB gain margin of both sources.
The study's margin estimate holds these same thresholds by default.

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

Example
-------
>>> import numpy as np
>>> w = np.logspace(-2, 2, 4001)
>>> L = 1.0 / (1j * w) * np.exp(-0.5j * w)          # an integrator with a 0.5 s delay
>>> m = loop_margins(w, L)
>>> round(m["crossover_rad_s"], 3), round(m["phase_margin_deg"], 1)   # 90 - 0.5 rad
(1.0, 61.4)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cosim.pilot import precision_pilot_response
from cosim.units import DEG_PER_RAD

__all__ = ["PlantResponse", "loop_margins", "pilot_margins", "pilot_margins_batch", "classify_poles", "loop_quality", "loop_poles",
           "pilot_loop_max_real", "ADEQUATE_PHASE_MARGIN_DEG", "ADEQUATE_GAIN_MARGIN_DB", "PLANT_POLE_RADIUS",
           "UNMOVED_RADIUS", "MARGIN_OMEGA", "QUALITIES", "STABILITY_PADE_ORDER"]

#: Thresholds of ``adequate`` (see the module docstring for the sources).
ADEQUATE_PHASE_MARGIN_DEG = 30.0
ADEQUATE_GAIN_MARGIN_DB = 6.0
#: A slow closed-loop pole within this fraction of an unstable open-loop plant pole's modulus
#: is that plant mode's (see the module docstring).
PLANT_POLE_RADIUS = 0.50
#: A closed-loop pole within this fraction of an unstable plant pole's modulus is one the pilot
#: loop did not move at all, at any frequency (e.g. the hover phugoid under a low yaw gain).
UNMOVED_RADIUS = 0.05
QUALITIES = ("adequate", "marginal", "unstable")
#: The grid of the margins on plant data (rad/s): log-spaced, 0.05-60 rad/s, fine enough that
#: the interpolated crossover is within 0.01 deg of the exact one.
MARGIN_OMEGA = np.logspace(math.log10(0.05), math.log10(60.0), 1200)
#: The Pade order whose polynomial roots start Newton's iteration on the exact characteristic
#: equation in :func:`loop_poles`.
STABILITY_PADE_ORDER = 6


@dataclass(frozen=True)
class PlantResponse:
    """The plant as the pilot sees it, ``P(j w)`` from pilot output to attitude (rad/rad).

    Attributes
    ----------
    omega_rad_s : numpy.ndarray
        The frequencies (rad/s), increasing.
    response : numpy.ndarray of complex
        ``P`` at those frequencies.
    source : str
        ``"plant data"`` or ``"measured through the FMU"`` (fit.json says which).
    record : dict or None
        The plant data (num, den, actuator_tau_s, sign) when known: the closed-loop poles need it.
    """

    omega_rad_s: np.ndarray
    response: np.ndarray
    source: str
    record: dict = None

    @classmethod
    def from_record(cls, record, omega_rad_s=None):
        """``sign num/den / (1 + T_act s)`` of a plant data record on ``omega_rad_s``."""
        w = MARGIN_OMEGA if omega_rad_s is None else np.asarray(omega_rad_s, dtype=float)
        s = 1j * w
        p = float(record["sign"]) * np.polyval(record["num"], s) / np.polyval(record["den"], s)
        p = p / (1.0 + float(record["actuator_tau_s"]) * s)
        keep = {k: record[k] for k in ("num", "den", "actuator_tau_s", "sign")}
        return cls(w, p, "plant data", keep)

    @classmethod
    def from_measurement(cls, omega_rad_s, response, fine=MARGIN_OMEGA):
        """A measured response, interpolated onto ``fine`` inside the measured span (log
        magnitude and continuous phase, linear in log frequency)."""
        w = np.asarray(omega_rad_s, dtype=float)
        g = np.asarray(response, dtype=complex)
        grid = fine[(fine >= w[0]) & (fine <= w[-1])]
        lw = np.log(w)
        mag = np.interp(np.log(grid), lw, np.log(np.abs(g)))
        ph = np.interp(np.log(grid), lw, np.unwrap(np.angle(g)))
        return cls(grid, np.exp(mag + 1j * ph), "measured through the FMU", None)

    @cached_property
    def plant_poles(self):
        """The open-loop plant poles (1/s) of the plant data (an empty array when measured)."""
        return np.roots(self.record["den"]) if self.record is not None else np.array([], dtype=complex)

    @cached_property
    def plant_zeros(self):
        """The plant zeros (1/s) of the plant data (an empty array when measured)."""
        return np.roots(self.record["num"]) if self.record is not None else np.array([], dtype=complex)


def loop_margins(omega_rad_s, L):
    """Margins of a sampled open loop.

    Returns
    -------
    dict
        ``phase_margin_deg`` (smallest over the gain crossovers), ``crossover_rad_s`` (where
        it is), ``gain_margin_dB`` (smallest over the phase crossovers with ``|L| < 1``) and
        ``phase_crossover_rad_s``; NaN where there is no crossover of that kind.
    """
    w = np.asarray(omega_rad_s, dtype=float)
    L = np.asarray(L, dtype=complex)
    lw = np.log(w)
    lm = np.log(np.abs(L))
    phase = np.unwrap(np.angle(L))
    out = {"phase_margin_deg": math.nan, "crossover_rad_s": math.nan, "gain_margin_dB": math.nan,
           "phase_crossover_rad_s": math.nan}
    falls = np.flatnonzero((lm[:-1] >= 0.0) & (lm[1:] < 0.0))
    best = math.inf
    for i in falls:
        f = lm[i] / (lm[i] - lm[i + 1])
        ph = phase[i] + f * (phase[i + 1] - phase[i])
        pm = (ph * DEG_PER_RAD + 180.0 + 180.0) % 360.0 - 180.0
        pm = 180.0 if pm == -180.0 else pm
        if pm < best:
            best = pm
            out["phase_margin_deg"] = float(pm)
            out["crossover_rad_s"] = float(math.exp(lw[i] + f * (lw[i + 1] - lw[i])))
    # phase crossovers: angle + pi through a multiple of 2 pi
    k = np.floor((phase + math.pi) / (2.0 * math.pi))
    gm_best = math.inf
    for i in np.flatnonzero(k[:-1] != k[1:]):
        target = (max(k[i], k[i + 1])) * 2.0 * math.pi - math.pi
        f = (target - phase[i]) / (phase[i + 1] - phase[i])
        mag = lm[i] + f * (lm[i + 1] - lm[i])
        if mag < 0.0:
            gm = -20.0 * mag / math.log(10.0)
            if gm < gm_best:
                gm_best = gm
                out["gain_margin_dB"] = float(gm)
                out["phase_crossover_rad_s"] = float(math.exp(lw[i] + f * (lw[i + 1] - lw[i])))
    return out


def pilot_margins(plant_response, Kp, TL_s, TI_s, tau_s, TN_s):
    """:func:`loop_margins` of the pilot ``(Kp, TL, TI, tau, TN)`` times ``plant_response``."""
    w = plant_response.omega_rad_s
    L = precision_pilot_response(w, Kp, TL_s, TI_s, tau_s, TN_s) * plant_response.response
    return loop_margins(w, L)


def pilot_margins_batch(plant_response, pilots, tau_s, TN_s, stride=1):
    """Phase and gain margins of many pilots at once, as :func:`loop_margins` defines them.

    Parameters
    ----------
    plant_response : PlantResponse
    pilots : array_like, shape (n, 3)
        Rows of (Kp, TL_s, TI_s).
    tau_s, TN_s : float
        The delay and neuromuscular lag (s).
    stride : int
        Use every ``stride``-th frequency of the plant response's grid (1: all, and then the
        same formulas on the same grid as :func:`pilot_margins`, equal to it to rounding; more:
        cheaper and coarser, for a screen against a threshold with a guard, not for a result).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``phase_margin_deg`` and ``gain_margin_dB`` of each row (NaN where there is no crossover
        of that kind).
    """
    x = np.atleast_2d(np.asarray(pilots, dtype=float))
    w = plant_response.omega_rad_s[::stride]
    s = 1j * w[None, :]
    kp, tl, ti = x[:, :1], x[:, 1:2], x[:, 2:3]
    # the delay, the neuromuscular lag and the plant are common to every pilot
    common = (np.exp(-tau_s * s) / (1 + TN_s * s) * plant_response.response[None, ::stride])
    L = kp * (1 + tl * s) / (1 + ti * s) * common
    lm = np.log(np.abs(L))
    phase = np.unwrap(np.angle(L), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        falls = (lm[:, :-1] >= 0.0) & (lm[:, 1:] < 0.0)
        f = lm[:, :-1] / (lm[:, :-1] - lm[:, 1:])
        ph = phase[:, :-1] + f * (phase[:, 1:] - phase[:, :-1])
        pm = (ph * DEG_PER_RAD + 360.0) % 360.0 - 180.0
        pm = np.where(pm == -180.0, 180.0, pm)
        pm_min = np.where(falls, pm, np.inf).min(axis=1)
        k = np.floor((phase + math.pi) / (2.0 * math.pi))
        cross = k[:, :-1] != k[:, 1:]
        target = np.maximum(k[:, :-1], k[:, 1:]) * 2.0 * math.pi - math.pi
        g = (target - phase[:, :-1]) / (phase[:, 1:] - phase[:, :-1])
        mag = lm[:, :-1] + g * (lm[:, 1:] - lm[:, :-1])
        gm = -20.0 * mag / math.log(10.0)
        gm_min = np.where(cross & (mag < 0.0), gm, np.inf).min(axis=1)
    return np.where(np.isinf(pm_min), np.nan, pm_min), np.where(np.isinf(gm_min), np.nan, gm_min)


def _pade(tau_s, order):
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
    conv = np.convolve
    D = conv(conv(np.asarray(record["den"], dtype=float), [float(record["actuator_tau_s"]), 1.0]),
             conv([TI_s, 1.0], [TN_s, 1.0]))
    N = float(record["sign"]) * Kp * conv(np.asarray(record["num"], dtype=float), [TL_s, 1.0])
    if tau_s <= 0.0:
        return np.roots(np.polyadd(D, N))
    qn, qd = _pade(tau_s, pade_order)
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
    cl = loop_poles(plant_response.record, Kp, TL_s, TI_s, tau_s, TN_s)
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


def _pole_text(poles):
    kept = sorted({(round(float(p.real), 4), round(abs(float(p.imag)), 3)) for p in poles}, key=lambda p: -p[0])
    return " ".join(f"{re:+.4f}{'+-' + format(im, '.3f') + 'j' if im else ''}" for re, im in kept)


def loop_quality(parameters, plant_response):
    """How good a pilot the loop of ``parameters`` (Kp, TL, TI, tau, TN) on the plant is.

    Returns
    -------
    dict
        ``loop_quality`` (one of :data:`QUALITIES`), ``phase_margin_deg``, ``gain_margin_dB``,
        ``crossover_rad_s``, ``pilot_loop_max_real_1_per_s`` (NaN without plant data),
        ``plant_own_unstable_poles`` (text, the plant's own unstable poles the pilot loop
        leaves where they are), ``loop_quality_basis``.
    """
    p = parameters
    m = pilot_margins(plant_response, p["Kp"], p["TL"], p["TI"], p["tau"], p["TN"])
    pm, gm = m["phase_margin_deg"], m["gain_margin_dB"]
    out = {"phase_margin_deg": pm, "gain_margin_dB": gm, "crossover_rad_s": m["crossover_rad_s"],
           "pilot_loop_max_real_1_per_s": math.nan, "plant_own_unstable_poles": ""}
    margins_ok = (math.isfinite(pm) and pm >= ADEQUATE_PHASE_MARGIN_DEG
                  and (not math.isfinite(gm) or gm >= ADEQUATE_GAIN_MARGIN_DB))
    if plant_response.record is not None:
        from cosim.crossover import closed_loop_poles

        r = plant_response.record
        cl = closed_loop_poles(p, r["num"], r["den"], r["actuator_tau_s"], r["sign"])
        pilot, own = classify_poles(cl, plant_response.plant_poles, m["crossover_rad_s"], plant_response.plant_zeros)
        worst = float(np.max(pilot.real)) if pilot.size else -math.inf
        out["pilot_loop_max_real_1_per_s"] = worst
        out["plant_own_unstable_poles"] = _pole_text(own[own.real >= 0])
        out["loop_quality_basis"] = "margins (exact delay) and closed-loop poles (Pade delay) from the plant data"
        stable = worst < 0.0
    else:
        out["loop_quality_basis"] = "margins of the measured response only (no poles without plant data)"
        stable = math.isfinite(pm) and pm > 0.0 and (not math.isfinite(gm) or gm > 0.0)
    out["loop_quality"] = "unstable" if not stable else ("adequate" if margins_ok else "marginal")
    return out
