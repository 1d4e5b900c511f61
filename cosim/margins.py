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
data, the exact-delay roots of the characteristic equation (:func:`cosim.pilot_poles.loop_poles`), which the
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

Which closed-loop poles are the pilot loop's and which the plant's own (the hover phugoid, the
lateral pair of sideways flight): :mod:`cosim.pilot_poles`, whose names this module re-exports.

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
import struct
import sys
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from cosim.pilot_poles import (  # noqa: F401
    PLANT_POLE_RADIUS,
    STABILITY_PADE_ORDER,
    UNMOVED_RADIUS,
    classify_poles,
    loop_poles,
    pade,
    pilot_loop_max_real,
    poles_of,
)
from cosim.units import DEG_PER_RAD

# the closed-loop poles (cosim.pilot_poles) are imported here for the loop quality and so that
# callers find them beside the margins; they are documented in their own module
__all__ = ["PlantResponse", "loop_margins", "pilot_margins", "loop_quality", "unwrap_phase", "compiled",
           "ADEQUATE_PHASE_MARGIN_DEG", "ADEQUATE_GAIN_MARGIN_DB", "MARGIN_OMEGA", "QUALITIES", "MEMO_SIZE"]

#: Thresholds of ``adequate`` (see the module docstring for the sources).
ADEQUATE_PHASE_MARGIN_DEG = 30.0
ADEQUATE_GAIN_MARGIN_DB = 6.0
QUALITIES = ("adequate", "marginal", "unstable")
#: The grid of the margins on plant data (rad/s): log-spaced, 0.05-60 rad/s, fine enough that
#: the interpolated crossover is within 0.01 deg of the exact one.
MARGIN_OMEGA = np.logspace(math.log10(0.05), math.log10(60.0), 1200)


_ONE, _PAIR = struct.Struct("d"), struct.Struct("2d")
_PILOT = struct.Struct("5d")


def _keep(cache, key, value, size=8):
    if len(cache) >= size:
        cache.clear()
    cache[key] = value
    return value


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

    # What follows does not depend on the pilot: computed once per plant, with the very same
    # numpy calls the per-pilot functions made each time, so every value stays bit for bit.
    @cached_property
    def s(self):
        """``j omega`` on the grid (1/s), as :func:`cosim.pilot.precision_pilot_response` forms it."""
        return 1j * np.asarray(self.omega_rad_s, dtype=float)

    @cached_property
    def log_omega(self):
        """``ln omega`` on the grid (the margins interpolate linearly in it)."""
        return np.log(np.asarray(self.omega_rad_s, dtype=float))

    def pilot_fixed_factors(self, tau_s, TN_s):
        """``(exp(-tau s), 1 + TN s)`` on the grid: the pilot's fixed delay and neuromuscular lag."""
        cache = self.__dict__.setdefault("_fixed_factors", {})
        key = (float(tau_s), float(TN_s))
        if key not in cache:
            cache[key] = (np.exp(-tau_s * self.s), 1 + TN_s * self.s)
        return cache[key]

    def pilot_gain_lead_lag(self, Kp, TL_s, TI_s):
        """``(Kp (1 + TL s), 1 + TI s)`` on the grid, as :func:`pilot_margins`' formula forms them,
        kept for the last few values of each (the same arrays, so the same bits): SLSQP's
        forward differences move one parameter at a time."""
        leads, gains, lags = self.__dict__.setdefault("_lead_lag", ({}, {}, {}))
        kt = _PAIR.pack(Kp, TL_s)
        gain = gains.get(kt)
        if gain is None:
            lead = leads.get(kt[8:])
            if lead is None:
                lead = _keep(leads, kt[8:], 1 + TL_s * self.s)
            gain = _keep(gains, kt, Kp * lead)
        ti = _ONE.pack(TI_s)
        den = lags.get(ti)
        return gain, (_keep(lags, ti, 1 + TI_s * self.s) if den is None else den)

    def pilot_margins(self, Kp, TL_s, TI_s, tau_s, TN_s):
        """:func:`pilot_margins` of the pilot on this plant."""
        return pilot_margins(self, Kp, TL_s, TI_s, tau_s, TN_s)

    def plant_polynomials(self):
        """``(den (1 + T_act s), sign, num)`` of the plant data as float arrays (highest power
        first), or None when measured: the pilot-independent parts of
        :func:`cosim.pilot_poles.loop_poles`."""
        if self.record is None:
            return None
        cache = self.__dict__
        if "_plant_polynomials" not in cache:
            r = self.record
            den_act = np.convolve(np.asarray(r["den"], dtype=float), [float(r["actuator_tau_s"]), 1.0])
            cache["_plant_polynomials"] = (den_act, float(r["sign"]), np.asarray(r["num"], dtype=float))
        return cache["_plant_polynomials"]

    def __getstate__(self):
        # the caches are derived from the fields and rebuilt on first use: a worker process is
        # sent the plant response, not the memo of every pilot the parent asked about
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def memo(self):
        """A dict for the per-pilot results of this plant (:func:`pilot_margins`): a margin fit
        asks for the same pilot again (SLSQP's line search and its end checks, about 15 % of
        the calls)."""
        return self.__dict__.setdefault("_memo", {})


def unwrap_phase(angle_rad):
    """:func:`numpy.unwrap` along the last axis (period 2 pi): the same operations on the same
    numbers, so the same bits, without its generic argument handling, and the (slow) floating
    modulo taken only at the jumps, where numpy's correction is not set back to zero; one line
    of float64 (one loop's phase) takes a leaner route to the same bits."""
    p = np.asarray(angle_rad)
    if p.ndim == 1 and p.dtype == np.float64 and p.size > 1:
        return _unwrap_line(p)
    dd = p[..., 1:] - p[..., :-1]
    ph_correct = np.zeros(dd.shape)
    jump = ~(abs(dd) < math.pi)
    if jump.any():
        d = dd[jump]
        ddmod = np.mod(d - -math.pi, 2 * math.pi) + -math.pi
        np.copyto(ddmod, math.pi, where=(ddmod == -math.pi) & (d > 0))
        ph_correct[jump] = ddmod - d
    up = np.array(p, copy=True, dtype=float)
    up[..., 1:] = p[..., 1:] + ph_correct.cumsum(-1)
    return up


def _unwrap_line(p):
    """:func:`unwrap_phase` of one line (a 1-D float64 array of two or more), the same bits with
    less work.

    The correction's running sum is zero before the first jump and constant between two
    jumps, so it is the running sum of the few jumps' corrections alone (numpy's cumsum adds
    each to a zero, which leaves it as it is: a correction ``ddmod - d`` is never -0.0), spread
    over its stretches and added to the phase as there. The corrections are taken in Python
    floats: its ``%`` is numpy's floor modulo (C ``fmod``, then the divisor's sign), so the
    same numbers, without a dozen numpy calls on arrays of two or three elements.
    """
    dd = p[1:] - p[:-1]
    jump = np.flatnonzero(~(abs(dd) < math.pi)).tolist()
    up = np.empty(p.shape)
    up[0] = p[0]
    correct = np.zeros(dd.shape)
    total = 0.0
    for j, (start, end) in enumerate(zip(jump, jump[1:] + [dd.size])):
        d = float(dd[start])
        ddmod = (d - -math.pi) % (2 * math.pi) + -math.pi
        if ddmod == -math.pi and d > 0:
            ddmod = math.pi
        total = ddmod - d if j == 0 else total + (ddmod - d)
        correct[start:end] = total
    np.add(p[1:], correct, out=up[1:])  # + 0.0 before the first jump, as numpy's unwrap adds it
    return up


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
    return _margins(np.log(w), np.asarray(L, dtype=complex))


_COMPILED = {}


def compiled(name):
    """A function of :mod:`cosim.compiled_margins` (which imports numba), imported on first use."""
    f = _COMPILED.get(name)
    if f is None:
        import cosim.compiled_margins

        f = _COMPILED[name] = getattr(cosim.compiled_margins, name)
    return f


def _margins(lw, L):
    """:func:`loop_margins` with ``ln omega`` given (one loop: a scan over its few crossings is
    cheaper than :func:`cosim.margins_grid.margins_of_rows`' array bookkeeping, and gives the same numbers)."""
    lm = np.log(np.abs(L))
    raw = np.arctan2(L.imag, L.real)  # numpy.angle's own formula
    if "numba" in sys.modules and lm.size > 1:
        # the unwrap, the crossings and their margins in one compiled pass, the same bits; only
        # where numba is loaded already (a fit's process), not imported for one margin
        pm, i, f, gm, j, g = compiled("loop_crossovers")(raw, lm, DEG_PER_RAD)
        nan = math.nan
        out = {"phase_margin_deg": nan, "crossover_rad_s": nan, "gain_margin_dB": nan, "phase_crossover_rad_s": nan}
        if i >= 0:
            w0 = float(lw[i])
            out["phase_margin_deg"], out["crossover_rad_s"] = pm, math.exp(w0 + f * (float(lw[i + 1]) - w0))
        if j >= 0:
            w0 = float(lw[j])
            out["gain_margin_dB"], out["phase_crossover_rad_s"] = gm, math.exp(w0 + g * (float(lw[j + 1]) - w0))
        return out
    phase = unwrap_phase(raw)
    falls = np.flatnonzero((lm[:-1] >= 0.0) & (lm[1:] < 0.0)).tolist()
    # phase crossovers: angle + pi through a multiple of 2 pi
    k = np.floor((phase + math.pi) / (2.0 * math.pi))
    crossings = np.flatnonzero(k[:-1] != k[1:]).tolist()
    out = {"phase_margin_deg": math.nan, "crossover_rad_s": math.nan, "gain_margin_dB": math.nan,
           "phase_crossover_rad_s": math.nan}
    # the few crossings in Python floats (the same IEEE operations as on numpy's scalars, and
    # Python's % is numpy's floor modulo), a tenth of the cost of numpy scalar arithmetic
    best = math.inf
    for i in falls:
        l0, l1, p0, p1 = float(lm[i]), float(lm[i + 1]), float(phase[i]), float(phase[i + 1])
        f = l0 / (l0 - l1)
        ph = p0 + f * (p1 - p0)
        pm = (ph * DEG_PER_RAD + 180.0 + 180.0) % 360.0 - 180.0
        pm = 180.0 if pm == -180.0 else pm
        if pm < best:
            best = pm
            out["phase_margin_deg"] = pm
            w0 = float(lw[i])
            out["crossover_rad_s"] = math.exp(w0 + f * (float(lw[i + 1]) - w0))
    gm_best = math.inf
    for i in crossings:
        l0, l1, p0, p1 = float(lm[i]), float(lm[i + 1]), float(phase[i]), float(phase[i + 1])
        target = (max(float(k[i]), float(k[i + 1]))) * 2.0 * math.pi - math.pi
        f = (target - p0) / (p1 - p0)
        mag = l0 + f * (l1 - l0)
        if mag < 0.0:
            gm = -20.0 * mag / math.log(10.0)
            if gm < gm_best:
                gm_best = gm
                out["gain_margin_dB"] = gm
                w0 = float(lw[i])
                out["phase_crossover_rad_s"] = math.exp(w0 + f * (float(lw[i + 1]) - w0))
    return out


#: Per-plant memo of :func:`pilot_margins` is cleared when it holds this many pilots.
MEMO_SIZE = 20000


def pilot_margins(plant_response, Kp, TL_s, TI_s, tau_s, TN_s):
    """:func:`loop_margins` of the pilot ``(Kp, TL, TI, tau, TN)`` times ``plant_response``.

    The loop is formed exactly as ``precision_pilot_response(w, ...) * P`` (the pilot's fixed
    factors and ``ln omega`` computed once per plant, its gain-lead and lag factors kept for
    the last few values, :meth:`PlantResponse.pilot_gain_lead_lag`), and a pilot asked for
    again is answered from the plant's memo: the same values, bit for bit, as computing them
    afresh (tests/test_fit_fastpaths.py holds the compiled crossings to the numpy route).
    """
    memo = plant_response.memo()
    key = _PILOT.pack(Kp, TL_s, TI_s, tau_s, TN_s)  # the float64 bytes of the five
    hit = memo.get(key)
    if hit is None:
        delay, lag = plant_response.pilot_fixed_factors(tau_s, TN_s)
        # Kp * (1 + TL_s * s) / (1 + TI_s * s) * delay / lag * response, left to right
        gain, lead_lag = plant_response.pilot_gain_lead_lag(Kp, TL_s, TI_s)
        L = gain / lead_lag * delay / lag * plant_response.response
        hit = _margins(plant_response.log_omega, L)
        if len(memo) >= MEMO_SIZE:
            memo.clear()
        memo[key] = hit
    return dict(hit)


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
