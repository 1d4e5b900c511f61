"""Margins and pilot-loop stability of many pilots at once, for grids over (Kp, TL, TI).

:mod:`cosim.margins` computes one pilot at a time, as SLSQP asks for them. A picture of the
cost landscape (:mod:`cosim.landscape`) or the search for the pilot that comes closest to the
margins (:func:`cosim.fit.constraints.best_reachable`) asks for thousands of pilots that are
known in advance; here the same quantities are formed for all of them at once by numpy
broadcasting (pilots along the first axis, frequencies or roots along the last).

- :func:`pilot_margins_grid` repeats :func:`cosim.margins.pilot_margins` operation for
  operation on rows of a 2-D array (:func:`loop_rows`, in place in one block), the crossings chosen as the point function chooses them
  (the first of the smallest) and their frequencies by ``math.exp`` as there. Measured on the
  study's plants it equals the point function bit for bit (tests/test_margins_grid.py); it is
  not proved to, since numpy may pick other SIMD kernels for other array shapes.
- :func:`slice_phase_margins` gives the phase margins and crossovers of a grid that shares one
  lag (a landscape's slice) from the factored loop ``Kp (1 + TL s) C(s)``: ``C``'s magnitude
  and phase once, a phase per lead, no gain margins; equal to :func:`pilot_margins_grid`'s to
  rounding (about 1e-13 deg), not bit for bit.
- :func:`pilot_loop_max_real_grid` finds the exact-delay closed-loop poles of
  :func:`cosim.pilot_poles.loop_poles` for every pilot: Pade polynomials built by broadcasting,
  their roots as the eigenvalues of a stack of companion matrices (what :func:`numpy.roots`
  does for one), Newton's iteration on the exact characteristic equation for all roots at
  once (each root until its step passes the point function's stopping test), and :func:`cosim.pilot_poles.classify_poles`'s rule as array comparisons. The polynomial
  products and sums run in another order than :func:`numpy.convolve`'s, so the poles agree
  with the point function to rounding (about 1e-12 relative), not bit for bit.

Example
-------
>>> from cosim.margins import PlantResponse, pilot_margins
>>> pr = PlantResponse.from_record({"num": [4.0], "den": [1.0, 2.0, 0.0], "actuator_tau_s": 0.05, "sign": 1})
>>> g = pilot_margins_grid(pr, [[0.1], [0.2]], [0.3, 0.5], 0.5, 0.15, 0.1)   # 2 x 2 pilots
>>> g["phase_margin_deg"].shape
(2, 2)
>>> bool(g["phase_margin_deg"][1, 0] == pilot_margins(pr, 0.2, 0.3, 0.5, 0.15, 0.1)["phase_margin_deg"])
True
"""

from __future__ import annotations

import math

import numpy as np

from cosim.margins import unwrap_phase
from cosim.pilot_poles import PLANT_POLE_RADIUS, STABILITY_PADE_ORDER, UNMOVED_RADIUS, pade
from cosim.slice_roots import companion_roots
from cosim.units import DEG_PER_RAD

__all__ = ["margins_of_rows", "loop_rows", "pilot_margins_grid", "slice_phase_margins", "pilot_loop_max_real_grid", "loop_poles_grid", "CHUNK"]

#: Pilots per block of the frequency-domain arrays (1200 frequencies each): about 1.2 MB a block, inside the cache.
CHUNK = 64
#: Pilots per block of the closed-loop poles: their arrays are small (a dozen roots a pilot), so a
#: block is large, and numpy's per-call overhead (Horner's rule is a Python loop over the
#: coefficients) is paid a few times per grid rather than once per 64 pilots.
POLE_CHUNK = 1024

_KEYS = ("phase_margin_deg", "crossover_rad_s", "gain_margin_dB", "phase_crossover_rad_s")


def _pilots(Kp, TL_s, TI_s):
    """The three parameters broadcast to one shape, and that shape."""
    kp, tl, ti = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (Kp, TL_s, TI_s)))
    return kp.ravel(), tl.ravel(), ti.ravel(), kp.shape


def _first_smallest(rows, values, n):
    """Per row (``rows`` ascending, each row's entries in increasing frequency), the position in
    ``values`` of the smallest, the first of equals (what a scan keeping a strict ``<`` finds),
    and which of the ``n`` rows have any."""
    order = np.lexsort((values, rows))  # stable: equals stay in increasing frequency
    first = order[np.r_[True, rows[order][1:] != rows[order][:-1]]] if rows.size else order
    has = np.zeros(n, dtype=bool)
    has[rows[first]] = True
    return first, has


def _exp(values):
    # math.exp for the crossover frequencies (numpy's SIMD exp may differ from libm's in the
    # last bit): one home for how they are computed, a few per loop
    return np.array([math.exp(v) for v in values.tolist()], dtype=float)


def _where_rows(mask):
    """``numpy.nonzero`` of a 2-D mask (rows, then columns, in row-major order), from the flat
    indices: a third of its time."""
    return np.divmod(np.flatnonzero(mask), mask.shape[1])


def _phase_margins(lw, lm, phase, phase_row, pm_out, wc_out):
    """The phase margin and gain crossover of each row of ``ln |L|`` (``lm``) into ``pm_out`` and
    ``wc_out`` (left alone where a row has no crossover); row ``r``'s phase is ``phase[r]``, or
    ``phase[phase_row[r]]`` when rows share one (:func:`slice_phase_margins`)."""
    # gain crossovers: |L| falling through 1
    r, i = _where_rows((lm[:, :-1] >= 0.0) & (lm[:, 1:] < 0.0))
    a, b = lm[r, i], lm[r, i + 1]
    f = a / (a - b)
    q = r if phase_row is None else phase_row[r]
    ph = phase[q, i] + f * (phase[q, i + 1] - phase[q, i])
    pm = (ph * DEG_PER_RAD + 180.0 + 180.0) % 360.0 - 180.0
    pm = np.where(pm == -180.0, 180.0, pm)
    first, has = _first_smallest(r, pm, lm.shape[0])
    pm_out[has] = pm[first]
    j = i[first]
    wc_out[has] = _exp(lw[j] + f[first] * (lw[j + 1] - lw[j]))


def margins_of_rows(log_omega, L):
    """:func:`loop_margins` of each row of ``L`` (n, m) on one grid (``ln omega``, m values).

    Every crossing is interpolated element by element with the same arithmetic (so, in IEEE
    floating point, the same bits) whether one loop or many are asked for; a row's margin is the
    smallest over its crossings, the first (lowest frequency) of equals.

    Returns
    -------
    dict of numpy.ndarray
        ``phase_margin_deg``, ``crossover_rad_s``, ``gain_margin_dB``, ``phase_crossover_rad_s``
        of each row, NaN where there is no crossing of that kind.
    """
    lw = log_omega
    lm = np.abs(L)
    np.log(lm, out=lm)
    phase = unwrap_phase(np.arctan2(L.imag, L.real))  # numpy.angle's own formula
    n = L.shape[0]
    out = {k: np.full(n, math.nan) for k in ("phase_margin_deg", "crossover_rad_s", "gain_margin_dB",
                                                "phase_crossover_rad_s")}
    _phase_margins(lw, lm, phase, None, out["phase_margin_deg"], out["crossover_rad_s"])
    # phase crossovers: angle + pi through a multiple of 2 pi, where |L| < 1
    k = np.floor((phase + math.pi) / (2.0 * math.pi))
    r, i = _where_rows(k[:, :-1] != k[:, 1:])
    target = np.maximum(k[r, i], k[r, i + 1]) * 2.0 * math.pi - math.pi
    g = (target - phase[r, i]) / (phase[r, i + 1] - phase[r, i])
    mag = lm[r, i] + g * (lm[r, i + 1] - lm[r, i])
    below = mag < 0.0
    r, i, g, mag = r[below], i[below], g[below], mag[below]
    gm = -20.0 * mag / math.log(10.0)
    first, has = _first_smallest(r, gm, n)
    out["gain_margin_dB"][has] = gm[first]
    j = i[first]
    out["phase_crossover_rad_s"][has] = _exp(lw[j] + g[first] * (lw[j + 1] - lw[j]))
    return out


def loop_rows(plant_response, kp, tl, ti, tau_s, TN_s, out=None):
    """The open loops ``L`` (n, m) of the pilots ``kp``, ``tl``, ``ti`` (1-D, n each) on the
    plant's grid: :func:`cosim.margins.pilot_margins`' expression, operation for operation
    (``Kp (1 + TL s) / (1 + TI s) exp(-tau s) / (1 + TN s) P``, left to right), each written
    into ``out`` (a complex (n, m) array, made when None) rather than into a new temporary; a
    lag shared by all pilots (a landscape's slice) has its ``1 + TI s`` formed once, the same
    numbers for every row."""
    delay, lag = plant_response.pilot_fixed_factors(tau_s, TN_s)
    s = plant_response.s
    L = np.multiply(tl[:, None], s, out=out)
    np.add(L, 1, out=L)
    np.multiply(kp[:, None], L, out=L)
    lag_rows = (1 + ti[0] * s) if ti.size and (ti == ti[0]).all() else (1 + ti[:, None] * s)
    np.divide(L, lag_rows, out=L)
    np.multiply(L, delay, out=L)
    np.divide(L, lag, out=L)
    return np.multiply(L, plant_response.response, out=L)


def _margins_block(plant_response, kp, tl, ti, tau_s, TN_s, out=None):
    return margins_of_rows(plant_response.log_omega, loop_rows(plant_response, kp, tl, ti, tau_s, TN_s, out))


def pilot_margins_grid(plant_response, Kp, TL_s, TI_s, tau_s, TN_s):
    """:func:`cosim.margins.pilot_margins` of many pilots at once.

    Parameters
    ----------
    plant_response : cosim.margins.PlantResponse
    Kp, TL_s, TI_s : array_like
        Gain (-), lead and lag (s), broadcast against each other (e.g. a meshgrid, or rows).
    tau_s, TN_s : float
        The fixed delay and neuromuscular lag (s).

    Returns
    -------
    dict of numpy.ndarray
        ``phase_margin_deg``, ``crossover_rad_s``, ``gain_margin_dB``,
        ``phase_crossover_rad_s``, each of the broadcast shape (NaN where there is no crossover
        of that kind), as :func:`cosim.margins.loop_margins` defines them.
    """
    kp, tl, ti, shape = _pilots(Kp, TL_s, TI_s)
    out = {k: np.empty(kp.size) for k in _KEYS}
    buf = np.empty((min(CHUNK, kp.size), plant_response.s.size), dtype=complex)
    for a in range(0, kp.size, CHUNK):
        n = min(CHUNK, kp.size - a)
        block = _margins_block(plant_response, kp[a:a + n], tl[a:a + n], ti[a:a + n], tau_s, TN_s, buf[:n])
        for k in _KEYS:
            out[k][a:a + CHUNK] = block[k]
    return {k: v.reshape(shape) for k, v in out.items()}


#: The largest step (rad) of a slice's phase between neighbouring frequencies that
#: :func:`slice_phase_margins` takes: well inside the pi at which an unwrap would read the step
#: otherwise, so that its continuous phase is the point function's to rounding.
SLICE_PHASE_STEP = 3.0


def slice_phase_margins(plant_response, Kp, TL_s, TI_s, tau_s, TN_s):
    """Phase margins and gain crossovers of a grid of pilots that share their lag: a
    landscape's slice (:func:`cosim.landscape.stability_grid`).

    With one ``TI`` the loop factors as ``L = Kp (1 + TL s) C(s)``, ``C`` the same for every
    pilot, so that ``ln |L| = ln Kp + ln |1 + TL s| + ln |C|`` and the continuous phase of ``L``
    is ``atan(TL omega)`` plus that of ``C``, whatever ``Kp`` (positive): the magnitudes, angles
    and unwrapping that :func:`pilot_margins_grid` takes for each of the ``len(Kp) len(TL)``
    pilots are taken here for ``C`` once and for each ``TL``. The crossings are then found and
    interpolated as there (:func:`margins_of_rows`); the values are the point function's to
    rounding (a logarithm of a product is the sum of logarithms to an ulp or two: about 1e-13
    deg in a phase margin), not bit for bit. A grid this does not cover (a ``Kp`` not positive,
    a phase that steps by more than :data:`SLICE_PHASE_STEP` between frequencies) is left to
    :func:`pilot_margins_grid`.

    Parameters
    ----------
    plant_response : cosim.margins.PlantResponse
    Kp, TL_s : array_like
        The gains (-) and leads (s) of the grid's columns and rows (1-D).
    TI_s, tau_s, TN_s : float
        The lag, delay and neuromuscular lag (s) of every pilot.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``phase_margin_deg`` and ``crossover_rad_s``, shape ``(len(TL_s), len(Kp))`` (TL along
        the first axis, as a ``meshgrid(Kp, TL_s)``), NaN where there is no gain crossover.
    """
    kp, tl = (np.asarray(v, dtype=float).ravel() for v in (Kp, TL_s))
    ti = float(TI_s)
    delay, lag = plant_response.pilot_fixed_factors(tau_s, TN_s)
    s = plant_response.s
    C = 1 / (1 + ti * s) * delay / lag * plant_response.response
    lead = 1 + tl[:, None] * s
    phase = np.arctan2(lead.imag, lead.real) + unwrap_phase(np.arctan2(C.imag, C.real))
    # the point function's branch: its unwrapped phase starts in (-pi, pi]
    phase -= 2.0 * math.pi * np.ceil((phase[:, :1] - math.pi) / (2.0 * math.pi))
    if not ((kp > 0.0).all() and (np.abs(np.diff(phase, axis=1)) < SLICE_PHASE_STEP).all()):
        K, T = np.meshgrid(kp, tl)
        m = pilot_margins_grid(plant_response, K, T, ti, tau_s, TN_s)
        return m["phase_margin_deg"], m["crossover_rad_s"]
    row = np.log(np.abs(lead)) + np.log(np.abs(C))
    n = kp.size
    pm, wc = np.full(tl.size * n, math.nan), np.full(tl.size * n, math.nan)
    step = max(1, CHUNK // max(n, 1))  # rows of TL a block, about CHUNK pilots
    for a in range(0, tl.size, step):
        rows = row[a:a + step]
        lm = (rows[:, None, :] + np.log(kp)[None, :, None]).reshape(rows.shape[0] * n, -1)
        which = np.repeat(np.arange(a, a + rows.shape[0]), n)
        _phase_margins(plant_response.log_omega, lm, phase, which, pm[a * n:(a + rows.shape[0]) * n],
                       wc[a * n:(a + rows.shape[0]) * n])
    return pm.reshape(tl.size, n), wc.reshape(tl.size, n)


def _conv(a, b):
    """Row-wise polynomial products of (n, p) and (n, q) coefficient arrays (highest power first)."""
    n, p = a.shape
    q = b.shape[1]
    out = np.zeros((n, p + q - 1), dtype=np.result_type(a, b))
    for j in range(q):
        out[:, j:j + p] += a * b[:, j:j + 1]
    return out


def _horner(c, s):
    """Polynomials (rows of ``c``, highest power first) each at its point of ``s`` (1-D, one a row)."""
    v = np.zeros_like(s)
    for k in range(c.shape[1]):
        np.multiply(v, s, out=v)
        np.add(v, c[:, k], out=v)
    return v


def loop_poles_grid(plant_response, Kp, TL_s, TI_s, tau_s, TN_s, pade_order=STABILITY_PADE_ORDER, roots_of=None):
    """:func:`cosim.pilot_poles.loop_poles` of many pilots (1-D arrays of one length ``n``);
    ``roots_of`` finds the Pade polynomials' roots (rows of coefficients, highest power first;
    default :func:`cosim.slice_roots.companion_roots`).

    Returns
    -------
    numpy.ndarray of complex, shape (n, r)
        Every pilot's closed-loop poles (1/s), the exact-delay ones refined by Newton's iteration
        (a root is kept refined when its relative residual ends below 1e-10, as in the point
        function).
    """
    den_act, sign, num = plant_response.plant_polynomials()
    kp, tl, ti = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (Kp, TL_s, TI_s))
    n = kp.size
    ones = np.ones(n)
    D = _conv(np.broadcast_to(den_act, (n, den_act.size)), np.stack([ti * TN_s, ti + TN_s, ones], axis=1))
    N = _conv((sign * kp)[:, None] * num[None, :], np.stack([tl, ones], axis=1))
    if tau_s > 0.0:
        qn, qd = pade(float(tau_s), int(pade_order))
        a, b = _conv(D, np.broadcast_to(qd, (n, qd.size))), _conv(N, np.broadcast_to(qn, (n, qn.size)))
    else:
        a, b = D, N
    char = a.copy()
    char[:, char.shape[1] - b.shape[1]:] += b
    # numpy.roots for a stack: the companion matrices' eigenvalues (the leading coefficient,
    # den's times T_act T_I T_N, is never zero; a zero constant term, a root at the origin, is
    # one more eigenvalue of the same matrix)
    roots = (roots_of or companion_roots)(char)
    if tau_s <= 0.0:
        return roots
    # Newton's iteration on the exact f for the roots near enough to be refined, each with its
    # pilot's coefficients, as one flat array: a root whose step has fallen to the point
    # function's stopping test (it converges quadratically: two or three steps from the Pade
    # roots) is left where it is and the others go on, six steps at most as there
    row, col = np.nonzero(np.abs(tau_s * roots) < 0.5 * pade_order)
    coef = [np.asfortranarray(c[row]) for c in (D, N, _derivative(D), _derivative(N))]
    s = roots[row, col]
    active = np.arange(s.size)
    for _ in range(6):
        z = s[active]
        Dc, Nc, dDc, dNc = (c[active] for c in coef) if active.size < s.size else coef
        e = np.exp(-tau_s * z)
        Nv = _horner(Nc, z)
        step = (_horner(Dc, z) + Nv * e) / (_horner(dDc, z) + e * (_horner(dNc, z) - tau_s * Nv))
        z = z - step
        s[active] = z
        active = active[~(np.abs(step) <= 1e-13 * (1.0 + np.abs(z)))]
        if not active.size:
            break
    Dv, Nv = _horner(coef[0], s), _horner(coef[1], s) * np.exp(-tau_s * s)
    ok = np.abs(Dv + Nv) <= 1e-10 * (np.abs(Dv) + np.abs(Nv))
    out = roots.copy()
    out[row[ok], col[ok]] = s[ok]
    return out


def _derivative(c):
    m = c.shape[1] - 1
    return c[:, :-1] * np.arange(m, 0, -1)[None, :]


def _own(poles, plant_poles, crossover_rad_s, plant_zeros):
    """:func:`cosim.pilot_poles.classify_poles`'s rule on (n, r) poles: True where a pole is the plant's own."""
    if not plant_poles.size:
        return np.zeros(poles.shape, dtype=bool)
    d = np.abs(poles[:, :, None] - plant_poles[None, None, :])
    j = np.argmin(d, axis=2)
    dj = np.take_along_axis(d, j[:, :, None], axis=2)[:, :, 0]
    near = plant_poles[j]
    wc = np.where(np.isfinite(crossover_rad_s) & (crossover_rad_s != 0), crossover_rad_s, np.inf)
    radius = np.abs(near)
    own = (dj <= UNMOVED_RADIUS * radius) | ((np.abs(poles) < 0.5 * wc[:, None]) & (dj <= PLANT_POLE_RADIUS * radius))
    # held between the unstable plant pole and a right-half-plane zero (the branch ends there)
    zeros = plant_zeros[plant_zeros.real > 0.0]
    if zeros.size:
        gap = np.abs(zeros[None, None, :] - near[:, :, None])
        own |= ((dj[:, :, None] <= gap) & (np.abs(zeros[None, None, :] - poles[:, :, None]) <= gap)).any(axis=2)
    return (near.real >= 0.0) & own


def pilot_loop_max_real_grid(plant_response, Kp, TL_s, TI_s, tau_s, TN_s, crossover_rad_s, chunk=POLE_CHUNK,
                             roots_of=None):
    """:func:`cosim.pilot_poles.pilot_loop_max_real` of many pilots at once.

    Parameters
    ----------
    plant_response : cosim.margins.PlantResponse
    Kp, TL_s, TI_s, crossover_rad_s : array_like
        The pilots (-, s, s) and their crossovers (rad/s, from :func:`pilot_margins_grid`),
        broadcast against each other.
    tau_s, TN_s : float
        The fixed delay and neuromuscular lag (s).
    chunk : int
        Pilots a block.
    roots_of : callable, optional
        How the blocks' Pade polynomials are solved (:func:`loop_poles_grid`).

    Returns
    -------
    numpy.ndarray
        The largest real part (1/s) of each pilot loop's poles, the plant's own unstable modes
        left out; ``-inf`` where the pilot loop has no pole; NaN everywhere without plant data.
    """
    kp, tl, ti = (np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (Kp, TL_s, TI_s, crossover_rad_s))))[:3]
    wc = np.broadcast_to(np.asarray(crossover_rad_s, dtype=float), kp.shape).ravel()
    shape = kp.shape
    if plant_response.record is None:
        return np.full(shape, math.nan)
    kp, tl, ti = kp.ravel(), tl.ravel(), ti.ravel()
    out = np.empty(kp.size)
    for a in range(0, kp.size, chunk):
        sl = slice(a, a + chunk)
        poles = loop_poles_grid(plant_response, kp[sl], tl[sl], ti[sl], tau_s, TN_s, roots_of=roots_of)
        own = _own(poles, plant_response.plant_poles, wc[sl], plant_response.plant_zeros)
        out[sl] = np.where(own, -np.inf, poles.real).max(axis=1)
    return out.reshape(shape)
