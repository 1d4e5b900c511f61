"""The inverse simulation's attitude ripple, its source (the zero dynamics of the path
constraint), and the pilot-like smoothed path that does not excite it.

Why there is a ripple. The inverse (:mod:`cosim.inverse`) makes the four controls hold the
earth-axis position (x, y, z) and heading psi on the desired path. The internal dynamics
left free by that constraint are the zero dynamics of the square system
``x' = A x + B u, y = (x_E, y_E, z_E, psi)``: its transmission zeros, the finite
generalised eigenvalues ``s`` of ``[[A - sI, B], [C, 0]]`` (Emami-Naeini and Van Dooren,
"Computation of zeros of linear multivariable systems", Automatica 18(4), 1982; the zero
dynamics of an exact inverse: Isidori, Nonlinear Control Systems, 3rd ed., 1995, ch. 4).
For the Lynx-class model in the hover they are a pitch pair at about -0.40 +/- 5.08j rad/s
(damping ratio 0.08) and a roll pair at about -1.0 +/- 8.5j (0.12), besides a well-damped
pair near 14 rad/s (:func:`transmission_zeros`). Physically: with the thrust vector fixed by
the path, the fuselage swings about the rotor on the hub-moment and thrust-offset stiffness,
and only the small fuselage and tail damping acts. Frozen along the level 1 quick-hop's
30-degree nose-up deceleration the pitch pair's damping falls to about zero. The ripple's
frequency (about 4.9 rad/s in the quick-hop, 9 rad/s in the side-step) and size do not move
with the inverse step (0.025-0.1 s) or the position/heading correction time constant
(0.5-4 s): it is the physics of flying the path exactly, not an artefact of the method.

What a pilot does instead: he does not fly the corners of the task's acceleration profile
exactly. :func:`smoothed_path` is the documented "pilot-like" option: the MTE's path
convolved with a Gaussian of standard deviation ``sigma_s`` (no overshoot; gain
``exp(-(omega sigma)^2 / 2)``, 0.31 at 5.1 rad/s for 0.3 s), flown from a stabilised
condition ``4 sigma`` before the task starts until ``4 sigma`` after it ends. The inverse
then holds that path exactly.

How big the ripple is (:func:`ripple_measures`, written to inverse.json): the attitude change
minus its quasi-steady fit (least squares on the path's acceleration and velocity along and
across the heading, their squares, the vertical acceleration and the heading change: the
attitude a steady acceleration at that speed needs), as an RMS in degrees, and that residual
band-passed over :data:`RIPPLE_BAND_RAD_S` (the zero pairs' frequencies), RMS in degrees.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.axes import AXES
from cosim.units import DEG_PER_RAD

__all__ = ["RIPPLE_BAND_RAD_S", "ripple_measures", "transmission_zeros", "path_zeros", "smoothed_path"]

#: Band (rad/s) of the ripple measure: both lightly damped zero pairs of the path constraint.
RIPPLE_BAND_RAD_S = (3.5, 12.0)
_G = 9.80665  # m/s^2, the standard gravity the quasi-steady tilt is measured against


def _quasi_steady_residual(res, axis):
    """Attitude change (deg) minus its least-squares quasi-steady fit (module docstring)."""
    t = res.time_s
    p = res.path.at(t)
    c, s = np.cos(p.psi), np.sin(p.psi)
    a_fwd, a_side = c * p.acc[:, 0] + s * p.acc[:, 1], -s * p.acc[:, 0] + c * p.acc[:, 1]
    v_fwd, v_side = c * p.vel[:, 0] + s * p.vel[:, 1], -s * p.vel[:, 0] + c * p.vel[:, 1]
    X = np.column_stack([np.ones_like(t), a_fwd / _G, a_side / _G, v_fwd, v_side, v_fwd ** 2, v_side ** 2,
                         p.acc[:, 2] / _G, (p.psi - p.psi[0]) * DEG_PER_RAD])
    y = res.attitude_change(axis) * DEG_PER_RAD
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return y - X @ coef


def ripple_measures(res, axis=None, band_rad_s=RIPPLE_BAND_RAD_S):
    """The ripple of an inverse simulation's attitude (module docstring).

    Parameters
    ----------
    res : cosim.inverse.InverseResult
    axis : str, optional
        pitch, roll or yaw (default: the manoeuvre's).
    band_rad_s : (float, float)
        The band of the band-limited measure (rad/s).

    Returns
    -------
    dict
        ``rms_deg`` (attitude minus quasi-steady fit, RMS), ``band_rms_deg`` (that residual
        band-passed, RMS), ``peak_rad_s`` (frequency of the residual's spectral peak in the
        band), ``band_rad_s``.
    """
    from cosim.scipysignal import signal as scipy_signal

    signal = scipy_signal()
    axis = axis or res.axis
    e = _quasi_steady_residual(res, axis)
    h = float(np.median(np.diff(res.time_s)))
    fs_hz = 1.0 / h
    lo, hi = band_rad_s[0] / (2 * math.pi), min(band_rad_s[1] / (2 * math.pi), 0.45 * fs_hz)
    sos = signal.butter(2, [lo, hi], btype="band", fs=fs_hz, output="sos")
    band = signal.sosfiltfilt(sos, e) if e.size > 15 else np.zeros_like(e)
    nfft = 1 << max(12, int(math.ceil(math.log2(max(e.size, 2)))) + 2)
    spec = np.abs(np.fft.rfft(e * np.hanning(e.size), nfft))
    w = np.fft.rfftfreq(nfft, h) * 2 * math.pi
    inband = (w >= band_rad_s[0]) & (w <= band_rad_s[1])
    peak = float(w[inband][np.argmax(spec[inband])]) if inband.any() else float("nan")
    return {"rms_deg": float(np.sqrt(np.mean(e ** 2))), "band_rms_deg": float(np.sqrt(np.mean(band ** 2))),
            "peak_rad_s": peak, "band_rad_s": list(band_rad_s)}


def transmission_zeros(A, B, C, D=None):
    """Finite transmission zeros of ``(A, B, C, D)``: the finite generalised eigenvalues of the
    Rosenbrock pencil ``[[A, B], [C, D]] - s [[I, 0], [0, 0]]`` (square systems; Emami-Naeini
    and Van Dooren 1982). Returns a complex array sorted by imaginary part, then real part."""
    from scipy.linalg import eigvals

    A, B, C = (np.asarray(m, dtype=float) for m in (A, B, C))
    n, m = B.shape
    p = C.shape[0]
    D = np.zeros((p, m)) if D is None else np.asarray(D, dtype=float)
    M = np.block([[A, B], [C, D]])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    z = eigvals(M, N)
    z = z[np.isfinite(z) & (np.abs(z) < 1e6)]  # the infinite eigenvalues come out huge, not inf
    return np.array(sorted(z, key=lambda v: (round(v.imag, 9), v.real)))


def path_zeros(derivative, x, u, steps=None):
    """Transmission zeros (rad/s) of the inverse's constrained outputs (earth position and
    heading) about state ``x`` (11,) and controls ``u`` (4,).

    ``derivative(X, u)`` is the derivative of the 14-vector [body state, earth position], e.g.
    ``functools.partial(cosim.inverse.augmented_derivative, model)``; it is linearised by
    central differences (increments of :data:`cosim.heli.linear.STATE_STEPS`, 0.01 m).

    Example
    -------
    >>> from functools import partial
    >>> from cosim import inverse
    >>> model = inverse.default_model()
    >>> tr = model.trim(0.0)
    >>> z = path_zeros(partial(inverse.augmented_derivative, model), tr.x, tr.u)
    >>> [round(float(abs(v)), 1) for v in z if v.imag > 0.1 and abs(v) < 6]
    [5.1]
    """
    from cosim.heli.linear import INPUT_STEPS, STATE_STEPS

    x_steps = np.concatenate([STATE_STEPS if steps is None else steps, [0.01, 0.01, 0.01]])
    X0 = np.concatenate([np.asarray(x, dtype=float), np.zeros(3)])
    u0 = np.asarray(u, dtype=float)
    A = np.empty((14, 14))
    B = np.empty((14, 4))
    for j, dx in enumerate(x_steps):
        e = np.zeros(14)
        e[j] = dx
        A[:, j] = (derivative(X0 + e, u0) - derivative(X0 - e, u0)) / (2 * dx)
    for j, du in enumerate(INPUT_STEPS):
        e = np.zeros(4)
        e[j] = du
        B[:, j] = (derivative(X0, u0 + e) - derivative(X0, u0 - e)) / (2 * du)
    C = np.zeros((4, 14))
    C[0, 11] = C[1, 12] = C[2, 13] = 1.0
    C[3, AXES["yaw"].state_index] = 1.0
    return transmission_zeros(A, B, C)


def smoothed_path(fp, sigma_s, nodes=121):
    """The pilot-like path: ``fp`` convolved with a Gaussian of standard deviation ``sigma_s``
    (s), over a window that starts ``4 sigma_s`` before the task and ends ``4 sigma_s`` after
    it, so that it starts and ends in the task's own steady condition (``fp`` is held at its
    initial condition before 0 and continued at its final velocity after the end).

    Returns a :class:`cosim.mte.FlightPath` with the same name, level, axis and initial
    condition, ``duration_s`` longer by ``8 sigma_s``, ``params`` with ``smoothing_s``, and
    the phases shifted by the lead-in; position, velocity, acceleration, heading and their
    derivatives are all the same convolution (it commutes with differentiation).
    """
    from cosim.errors import CosimError
    from cosim.mte import FlightPath, PathPoint

    sigma = float(sigma_s)
    if not (math.isfinite(sigma) and sigma > 0.0):
        raise CosimError(f"path smoothing must be a positive time (s), got {sigma_s!r}")
    pad = 4.0 * sigma
    tau = np.linspace(-pad, pad, int(nodes))
    w = np.exp(-0.5 * (tau / sigma) ** 2)
    w /= w.sum()

    def evaluate(t):
        tt = (t[:, None] - pad + tau[None, :]).ravel()
        p = fp.at(tt)
        k = t.size

        def conv(a):
            a = np.asarray(a)
            return np.tensordot(a.reshape(k, tau.size, *a.shape[1:]), w, axes=([1], [0]))

        return PathPoint(*(conv(v) for v in p))

    params = dict(fp.params)
    params["smoothing_s"] = sigma
    phases = {name: (a + pad, b + pad) for name, (a, b) in fp.phases.items()}
    return FlightPath(fp.name, fp.level, params, fp.axis, fp.initial, fp.initial_speed_m_s, fp.initial_track_rad,
                      fp.duration_s + 2 * pad, fp.sample_s, phases, fp.gates, evaluate)
