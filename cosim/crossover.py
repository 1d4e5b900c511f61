r"""Crossover analysis of a fitted pilot: open loop pilot x actuator x plant.

The open loop of design section 1 is

.. math::

    L(j\omega) = Y_p(j\omega) \cdot \frac{1}{1 + T_{act} j\omega} \cdot s_g G(j\omega)

with the pilot's delay exact (``exp(-j omega tau)``, not a Pade approximation), the plant
``G = num/den`` of the plant data file and its orientation sign ``s_g``. The crossover
frequency is the highest frequency at which ``|L|`` falls through 1 (McRuer's crossover model
describes the loop near there, ``L ~ omega_c e^{-j omega tau_e} / (j omega)``); the phase
margin is ``180 deg + angle L`` there, the angle taken continuously from the lowest
frequency of the grid and reduced to (-180, 180] deg.

Example
-------
>>> import numpy as np
>>> w = np.logspace(-2, 2, 2000)
>>> L = loop_response(w, dict(Kp=1.0, TL=0.0, TI=1e-9, tau=0.0, TN=1e-9), [1.0], [1.0, 0.0], 1e-9, 1.0)
>>> round(crossover(w, L)[0], 3)   # the integrator 1/s crosses over at 1 rad/s with 90 deg margin
1.0
"""

from __future__ import annotations

import math

import numpy as np

from cosim.pilot import precision_pilot_response

__all__ = ["loop_response", "crossover", "gain_margin", "closed_loop_poles", "pole_table", "analyse", "loop_summary",
           "plot_bode", "bode_phase_deg", "DEFAULT_OMEGA", "PADE_ORDER"]

#: Order of the Pade approximant of the delay used for the closed-loop poles only (the
#: frequency response above uses the exact delay). Order 10 is accurate in phase to well
#: beyond 100 rad/s for tau = 0.15 s, far above any crossover here.
PADE_ORDER = 10

#: The frequency grid of the analysis (rad/s).
DEFAULT_OMEGA = np.logspace(-2, 2, 4001)


def loop_response(omega_rad_s, parameters, num, den, actuator_tau_s, sign):
    """``L(j omega)`` for pilot ``parameters`` (keys Kp, TL, TI, tau, TN; seconds) and plant
    ``sign * num/den`` (descending powers of s) behind a first-order actuator."""
    w = np.asarray(omega_rad_s, dtype=float)
    s = 1j * w
    p = parameters
    pilot = precision_pilot_response(w, p["Kp"], p["TL"], p["TI"], p["tau"], p["TN"])
    plant = sign * np.polyval(num, s) / np.polyval(den, s)
    return pilot * plant / (1.0 + actuator_tau_s * s)


def crossover(omega_rad_s, L):
    """``(omega_c rad/s, phase margin deg)`` of a sampled open loop; NaN when ``|L|`` never falls through 1."""
    w = np.asarray(omega_rad_s, dtype=float)
    mag = np.abs(L)
    above = mag >= 1.0
    falls = np.flatnonzero(above[:-1] & ~above[1:])
    if falls.size == 0:
        return float("nan"), float("nan")
    i = falls[-1]
    # interpolate log|L| against log omega between the two grid points
    lm0, lm1 = math.log(mag[i]), math.log(mag[i + 1])
    f = lm0 / (lm0 - lm1)
    wc = math.exp(math.log(w[i]) + f * (math.log(w[i + 1]) - math.log(w[i])))
    phase = np.unwrap(np.angle(L))
    ph = phase[i] + f * (phase[i + 1] - phase[i])
    pm = math.degrees(ph) + 180.0
    pm = (pm + 180.0) % 360.0 - 180.0
    if pm == -180.0:
        pm = 180.0
    return wc, pm


def gain_margin(omega_rad_s, L):
    """``(omega_180 rad/s, gain margin dB)``: where the phase of ``L`` (taken continuously from
    the lowest frequency) first falls through -180 deg (mod 360) above the lowest frequency,
    and ``-20 log10 |L|`` there; NaN when it never does."""
    w = np.asarray(omega_rad_s, dtype=float)
    phase = np.degrees(np.unwrap(np.angle(L)))
    # distance below the nearest -180 + k 360 line falling through zero
    d = (phase + 180.0) / 360.0
    k = np.floor(d)
    cross = np.flatnonzero(k[1:] < k[:-1])
    if cross.size == 0:
        return float("nan"), float("nan")
    i = cross[0]
    line = 360.0 * k[i] - 180.0
    f = (phase[i] - line) / (phase[i] - phase[i + 1])
    w180 = math.exp(math.log(w[i]) + f * (math.log(w[i + 1]) - math.log(w[i])))
    mag = math.exp(math.log(abs(L[i])) + f * (math.log(abs(L[i + 1])) - math.log(abs(L[i]))))
    return w180, -20.0 * math.log10(mag)


def pole_table(poles):
    """Each pole (one of a complex pair) with its natural frequency ``|p|`` (rad/s) and damping
    ratio ``-Re p / |p|`` (negative: unstable), slowest first; JSON-ready dicts."""
    rows = []
    for p in sorted((complex(p) for p in poles if complex(p).imag >= 0), key=lambda p: (abs(p), p.real)):
        wn = abs(p)
        rows.append({"real_1_per_s": p.real, "imag_rad_s": p.imag, "natural_frequency_rad_s": wn,
                     "damping_ratio": (-p.real / wn) if wn > 0 else float("nan")})
    return rows


def closed_loop_poles(parameters, num, den, actuator_tau_s, sign, pade_order=PADE_ORDER):
    """Poles (1/s) of the unity-feedback loop of pilot, actuator and plant.

    The phase margin alone does not tell whether the loop is stable when the plant itself is
    unstable (the hover phugoid) or when ``|L|`` crosses 1 more than once; the poles do. The
    delay is replaced here by a Pade approximant of order ``pade_order``; the series connection
    is formed in state space (no high-order polynomials), python-control's steps taken in numpy
    alone (:mod:`cosim.seriesloop`: the same poles, without a second of importing).
    """
    from cosim.seriesloop import feedback_poles, pade

    p = parameters
    blocks = [
        (sign * np.asarray(num, dtype=float), np.asarray(den, dtype=float)),
        ([1.0], [actuator_tau_s, 1.0]),
        ([p["Kp"] * p["TL"], p["Kp"]], [p["TI"], 1.0]),
        ([1.0], [p["TN"], 1.0]),
    ]
    if p["tau"] > 0:
        blocks.append(pade(p["tau"], pade_order))
    return np.asarray(feedback_poles(blocks))


def analyse(parameters, plant_record, omega_rad_s=None):
    """Crossover frequency (rad/s), phase margin (deg), closed-loop stability and the response
    for a plant data record."""
    w = DEFAULT_OMEGA if omega_rad_s is None else np.asarray(omega_rad_s, dtype=float)
    args = (plant_record["num"], plant_record["den"], plant_record["actuator_tau_s"], plant_record["sign"])
    L = loop_response(w, parameters, *args)
    wc, pm = crossover(w, L)
    poles = closed_loop_poles(parameters, *args)
    worst = float(np.max(poles.real))
    unstable = sorted({(round(float(p.real), 4), round(abs(float(p.imag)), 3)) for p in poles if p.real >= 0},
                      key=lambda p: -p[0])
    return {"crossover_rad_s": wc, "phase_margin_deg": pm, "closed_loop_max_real_1_per_s": worst,
            "closed_loop_stable": worst < 0.0,
            "closed_loop_unstable_poles": " ".join(f"{re:+.4f}{'+-' + format(im, '.3f') + 'j' if im else ''}"
                                                  for re, im in unstable),
            "omega_rad_s": w, "L": L, "poles": poles}


def loop_summary(analysis):
    """The JSON-ready part of :func:`analyse` for fit.json's ``loop``: crossover, phase and gain
    margins, stability and the closed-loop poles with natural frequency and damping."""
    w180, gm = gain_margin(analysis["omega_rad_s"], analysis["L"])
    return {"crossover_rad_s": analysis["crossover_rad_s"], "phase_margin_deg": analysis["phase_margin_deg"],
            "phase_crossover_rad_s": w180, "gain_margin_dB": gm,
            "closed_loop_stable": bool(analysis["closed_loop_stable"]),
            "closed_loop_max_real_1_per_s": analysis["closed_loop_max_real_1_per_s"],
            "closed_loop_poles": pole_table(analysis["poles"])}


def bode_phase_deg(analysis):
    """The phase of ``analysis["L"]`` (deg) as the Bode plot shows it: continuous, and shifted by
    whole turns so that it reads ``phase margin - 180 deg`` at the crossover (an unstable plant's
    phase unwrapped from the lowest frequency may otherwise sit a turn away, +190 deg beside a
    10 deg margin)."""
    w, L = analysis["omega_rad_s"], analysis["L"]
    wc, pm = analysis["crossover_rad_s"], analysis["phase_margin_deg"]
    phase = np.degrees(np.unwrap(np.angle(L)))
    if math.isfinite(wc):
        at_wc = np.interp(math.log(wc), np.log(w), phase)
        phase = phase + 360.0 * round((pm - 180.0 - at_wc) / 360.0)
    return phase


def plot_bode(analysis, path, title=""):
    """Bode plot of the open loop with the crossover marked."""
    from cosim.figlayout import layout
    from cosim.figures import figure, log_axes, release, save_png, thin

    w, L = analysis["omega_rad_s"], analysis["L"]
    fig, (a1, a2) = figure("bode")
    a1.semilogx(*thin(w, 20 * np.log10(np.abs(L))))
    a1.axhline(0.0, color="k", lw=0.8)
    a1.set_ylabel("|L| (dB)")
    wc, pm = analysis["crossover_rad_s"], analysis["phase_margin_deg"]
    a2.semilogx(*thin(w, bode_phase_deg(analysis)))
    a2.axhline(-180.0, color="k", lw=0.8)
    a2.set_ylabel("phase of L (deg)")
    a2.set_xlabel("frequency (rad/s)")
    if math.isfinite(wc):
        for ax in (a1, a2):
            ax.axvline(wc, color="C3", ls="--", lw=0.8)
        a1.set_title(f"{title}  omega_c = {wc:.2f} rad/s, phase margin = {pm:.1f} deg".strip())
    for ax in (a1, a2):
        ax.grid(True, which="both", alpha=0.3)
    log_axes(a1, a2)
    layout(fig)  # tight_layout's margins, from text metrics (cosim.figlayout)
    save_png(fig, path)
    release(fig)  # for the next figure of its kind in this process
