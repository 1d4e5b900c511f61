r"""The frequency response of a plant FMU, measured through the FMU in a closed loop.

No model file is needed, so this works on a vendor's FMU: the plant is flown through the
master (:func:`cosim.master.simulate`) with a known, low-gain pilot closing the loop, and the
response from the pilot's output ``u`` (what the plant input receives, orientation sign
included) to the attitude ``y`` is estimated at every grid frequency.

Why in closed loop. Our hover plants have an unstable phugoid pair (about +0.07 +- 0.45j 1/s,
``models/plants/*.json``) and the 40 kt side-step plant a faster one (+0.27 +- 0.40j): flown
open loop they diverge and no steady state exists. Closing the loop with a known pilot (gain
:data:`PROBE_PILOT`, a pure gain behind the pilot's delay and lag) holds the fast dynamics, and
for a noise-free linear plant ``y = G u`` holds exactly whatever the feedback, so ``G`` comes
straight from ``u`` and ``y`` (the direct closed-loop estimate; with noise it would be
biased, Ljung, *System Identification*, 2nd ed., section 13.4, but a simulated FMU has none).

Why sine dwell with a fitted transient. A pilot loop in roll or yaw cannot move the hover
phugoid (its zero sits next to it), so even the closed loop has a slowly growing mode and a
periodic steady state never settles: a DFT over whole periods (multisine or dwell) leaks the
growing transient into every line (we measured up to 5 dB and 100 deg of error near
0.45 rad/s that way). Instead each frequency is a sine dwell of the reference (exactly that
frequency, no grid rounding), and over the record after a settling time the samples of ``y``
and ``u`` are fitted by least squares with ``cos w t``, ``sin w t`` and the closed loop's own
free responses as further columns: the responses to reference pulses at
:data:`TRANSIENT_PULSES` instants, simulated through the same master. For a linear plant the
transient is a free response of the same loop from a state the reference reached, so it lies
in the span of those columns and the fit separates it exactly, growing or decaying; the fit's
relative residual is the quality column (zero for an LTI plant up to rounding; large means the
plant is not linear or not time-invariant at this amplitude).

The input is held over each communication step (zero-order hold), so the sampled ratio is
the response of the ZOH-sampled plant, ``G(j w) e^{-j w h/2} sinc(w h / 2)`` to first order
(Franklin, Powell and Workman, *Digital Control of Dynamic Systems*, 3rd ed., section 6.3.2);
that factor is divided out so the result is the continuous plant's response, comparable with
the plant data. Inputs held at a value (``--hold``) and trim offsets act on the loop as
constant inputs: one run without excitation records what they do alone, and it is subtracted
from every other run (superposition), so they leave the estimate untouched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.errors import CosimError
from cosim.units import DEG_PER_RAD, RAD_PER_DEG

__all__ = ["BodeMeasurement", "measure", "parse_omega", "write_bode", "PROBE_PILOT", "TRANSIENT_PULSES",
           "DEFAULT_OMEGA_TEXT", "MAX_WINDOW_S", "MAX_GROWTH", "dwell_window_s", "growth_rate"]

#: The known pilot that closes the loop during the measurement: Kp, TL, TI (TL = TI: a pure gain).
PROBE_PILOT = (0.05, 0.1, 0.1)
#: Instants (s) of the reference pulses whose responses span the transient.
TRANSIENT_PULSES = tuple(0.5 * k for k in range(16))
#: The default grid, LOW:HIGH:N (rad/s, log-spaced).
DEFAULT_OMEGA_TEXT = "0.1:30:60"
#: The longest fit window (s) that still holds three periods; a slower sine gets as many whole
#: periods as fit in it, at least one.
MAX_WINDOW_S = 90.0
#: How far the probe loop's free response may grow over a record. The probe pilot cannot hold
#: an unstable plant's slow mode (the hover phugoid: yaw +0.23 1/s), which grows through the
#: whole record; beyond about 1e6 rad the master stops the run as a runaway, and the fit needs
#: the growing transient and the sine in the same double-precision record.
MAX_GROWTH = 1e7


def dwell_window_s(omega_rad_s, longest_s=MAX_WINDOW_S):
    """The fit window of a sine dwell at ``omega_rad_s`` (s): three periods, or as many whole
    periods as fit in ``longest_s`` (at least one), and never under 30 s."""
    period = 2.0 * math.pi / omega_rad_s
    periods = 3 if 3.0 * period <= longest_s else max(1, int(longest_s // period))
    return max(periods * period, 30.0)


def growth_rate(t, y):
    """The growth rate (1/s) of a free response ``y(t)`` from its envelope over the last two
    15 s spans of the record (0 when it does not grow)."""
    a = np.max(np.abs(y[(t >= t[-1] - 30.0) & (t < t[-1] - 15.0)]), initial=0.0)
    b = np.max(np.abs(y[t >= t[-1] - 15.0]), initial=0.0)
    return math.log(b / a) / 15.0 if a > 0.0 and b > a else 0.0


def parse_omega(text):
    """``"LOW:HIGH:N"`` -> N log-spaced frequencies (rad/s); CosimError on a bad grid."""
    try:
        low, high, n = text.split(":")
        low, high, n = float(low), float(high), int(n)
    except ValueError:
        raise CosimError(f"--omega {text!r} is not LOW:HIGH:N (rad/s, N a whole number)") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
        raise CosimError(f"--omega needs 0 < LOW < HIGH, got {low:g}:{high:g}")
    if not 2 <= n <= 2000:
        raise CosimError(f"--omega needs N between 2 and 2000 points, got {n}")
    return np.logspace(math.log10(low), math.log10(high), n)


@dataclass(frozen=True)
class BodeMeasurement:
    """``response`` (complex, rad/rad, pilot output to attitude) at ``omega_rad_s``; ``residual``
    is the least-squares fit's relative residual per frequency."""

    omega_rad_s: np.ndarray
    response: np.ndarray
    residual: np.ndarray
    simulations: int

    def frame(self):
        """bode.csv's columns: omega_rad_s, magnitude_dB, phase_deg (continuous), residual, real, imag."""
        import pandas as pd

        g = self.response
        return pd.DataFrame({"omega_rad_s": self.omega_rad_s, "magnitude_dB": 20.0 * np.log10(np.abs(g)),
                             "phase_deg": np.unwrap(np.angle(g)) * DEG_PER_RAD, "residual": self.residual,
                             "real": g.real, "imag": g.imag})


def _reference(t, values):
    from cosim.reference import from_arrays

    return from_arrays(t, values, name="bode excitation")


def measure(plant, omega_rad_s, step_s=0.01, amplitude_deg=1.0, settle_s=20.0, engine="auto", pilot=None):
    """Measure the plant's frequency response through the master.

    Parameters
    ----------
    plant : cosim.protocol.SteppedPlant
        An opened plant (sign, holds and parameters as the fit would use them).
    omega_rad_s : array_like
        The frequencies (rad/s), each flown as its own sine dwell. Those whose dwell does not
        fit in the record the loop allows (its free response grows at most :data:`MAX_GROWTH`
        times) are left out: the result's ``omega_rad_s`` holds the ones measured.
    step_s : float
        Communication step (s).
    amplitude_deg : float
        Amplitude of the reference sine (deg).
    settle_s : float
        Time before the fit window (s): the fast transients die out in it.
    pilot : cosim.settings.PilotSettings, optional
        The probe pilot's delay and lag (default settings).

    Returns
    -------
    BodeMeasurement
    """
    from cosim import master
    from cosim.settings import PilotSettings

    w = np.asarray(omega_rad_s, dtype=float)
    ps = pilot or PilotSettings(step_s=step_s)
    kp, tl, ti = PROBE_PILOT
    amp = amplitude_deg * RAD_PER_DEG

    def fly(t, r):
        h = master.simulate(plant, _reference(t, r), kp, tl, ti, tau_s=ps.tau_s, TN_s=ps.TN_s, step_s=step_s,
                            engine=engine)
        return h.response_rad, h.pilot_output_rad

    # how long a record the loop allows: its free response, from a pulse, over 40 s
    t_probe = step_s * np.arange(int(round(40.0 / step_s)) + 1)
    y_probe, _ = fly(t_probe, np.where(t_probe < 0.5 * step_s, amp, 0.0))
    sigma = growth_rate(t_probe, y_probe - fly(t_probe, np.zeros_like(t_probe))[0])
    record_s = settle_s + math.log(MAX_GROWTH) / sigma if sigma > 0.0 else math.inf
    windows = [dwell_window_s(wi, min(MAX_WINDOW_S, record_s - settle_s)) for wi in w]
    keep_w = np.array([settle_s + win <= record_s for win in windows])
    if not keep_w.any():
        raise CosimError(f"the probe loop grows e-fold every {1.0 / sigma:.3g} s: no frequency of the grid "
                         f"fits in a {record_s:.0f} s record; measure above {2 * math.pi / (record_s - settle_s):.3g} rad/s")
    w, windows = w[keep_w], [win for win, k in zip(windows, keep_w) if k]
    t_all = step_s * np.arange(int(round((settle_s + max(windows)) / step_s)) + 1)
    # the loop without excitation: what held inputs and trim offsets do by themselves,
    # subtracted from every run (superposition)
    y0, u0 = fly(t_all, np.zeros_like(t_all))
    # the transient basis: responses of the same loop to short reference pulses
    basis_y, basis_u = [], []
    for t_p in TRANSIENT_PULSES:
        r = np.where(np.abs(t_all - t_p) < 0.5 * step_s, amp, 0.0)
        y, u = fly(t_all, r)
        basis_y.append(y - y0)
        basis_u.append(u - u0)
    basis_y, basis_u = np.array(basis_y).T, np.array(basis_u).T
    response = np.empty(w.size, dtype=complex)
    residual = np.empty(w.size)
    for i, (wi, win) in enumerate(zip(w, windows)):
        n = int(round((settle_s + win) / step_s)) + 1
        t = t_all[:n]
        y, u = fly(t, amp * np.sin(wi * t))
        y, u = y - y0[:n], u - u0[:n]
        keep = t >= settle_s
        ty = t[keep]
        harm = np.column_stack([np.cos(wi * ty), np.sin(wi * ty)])
        coef = []
        res = []
        for data, basis in ((y, basis_y), (u, basis_u)):
            cols = np.column_stack([harm, basis[:n][keep]])
            norm = np.linalg.norm(cols, axis=0)
            norm[norm == 0] = 1.0
            c, *_ = np.linalg.lstsq(cols / norm, data[keep], rcond=1e-12)
            c = c / norm
            fit = cols @ c
            coef.append(c[0] - 1j * c[1])
            res.append(np.linalg.norm(data[keep] - fit) / max(abs(coef[-1]) * math.sqrt(keep.sum() / 2.0), 1e-300))
        x = 0.5 * wi * step_s
        response[i] = coef[0] / coef[1] * np.exp(1j * x) / (math.sin(x) / x)
        residual[i] = max(res)
    if not np.all(np.isfinite(response)):
        raise CosimError("the measured response is not finite: the plant output does not follow its input")
    return BodeMeasurement(w, response, residual, 3 + len(TRANSIENT_PULSES) + w.size)


def write_bode(measurement, out_dir, title=""):
    """bode.csv and bode.png of a :class:`BodeMeasurement` in ``out_dir``; returns the csv path."""
    from pathlib import Path

    from cosim.figures import log_axes, save_png, subplots
    from cosim.results import atomic_write_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frame = measurement.frame()
    atomic_write_text(out / "bode.csv", frame.to_csv(index=False, float_format="%.10g"))
    fig, (a1, a2) = subplots(2, 1, figsize=(7, 6), sharex=True)
    a1.semilogx(frame.omega_rad_s, frame.magnitude_dB, "o-", ms=3)
    a1.set_ylabel("|P| (dB, deg/deg)")
    a2.semilogx(frame.omega_rad_s, frame.phase_deg, "o-", ms=3)
    a2.set_ylabel("phase of P (deg)")
    a2.set_xlabel("frequency (rad/s)")
    a1.set_title(title or "plant frequency response measured through the FMU")
    for ax in (a1, a2):
        ax.grid(True, which="both", alpha=0.3)
    log_axes(a1, a2)
    fig.tight_layout()
    save_png(fig, out / "bode.png")
    return out / "bode.csv"
