r"""The precision pilot model as a discrete-time block with an exact time delay.

The pilot (McRuer's precision model, as used for helicopter pilot identification) is

.. math::

    Y_p(s) = K_p \frac{1 + T_L s}{1 + T_I s} \frac{e^{-\tau s}}{1 + T_N s}

with gain ``Kp`` (control angle per attitude error, dimensionless when both are in the same
unit), lead ``TL_s``, lag ``TI_s``, pure delay ``tau_s`` and neuromuscular lag ``TN_s``, all
in seconds.

Discretisation, for a fixed step ``h``: the master samples the error ``e_k`` at ``t_k`` and
holds it until ``t_{k+1}`` (zero-order hold), so the signal the pilot sees, ``e(t - tau)``, is
a staircase whose steps fall at ``t_j + tau`` - in general between two samples. With
``tau = (m + f) h`` (``m`` an integer, ``0 <= f < 1``) the first ``f h`` of each step carries the
older sample ``e_{k-m-1}`` and the rest carries ``e_{k-m}``. The rational part
``Kp (1 + TL s) / ((1 + TI s)(1 + TN s))`` is integrated exactly over both pieces:

.. math::

    x_{k+1} = \Phi(h) x_k + \Phi((1-f)h)\Gamma(fh)\, e_{k-m-1} + \Gamma((1-f)h)\, e_{k-m},
    \quad \Phi(t) = e^{At},\ \Gamma(t) = \int_0^t e^{As} ds\, B

(the modified z-transform of a ZOH system with fractional delay; Franklin, Powell and
Workman, *Digital Control of Dynamic Systems*, 3rd ed., sec. 4.3.4). The ring buffer read is
"fractional" in that it weighs the two straddling samples by the time each is in force, so
``tau`` need not be a multiple of ``h``: the output moves continuously with ``tau`` (no
staircase) and is analytic in ``Kp``, ``TL`` and ``TI``, so the fit's cost is smooth in the
estimated parameters. (Its slope in ``tau`` has small kinks where ``tau`` crosses a multiple of
``h``; the continuous model driven by a held error has them too.) At every
sample time the block's output equals the continuous model's response to the held error
exactly: a step response matches the continuous one to rounding error. Seen from the
samples, the block is the continuous pilot behind the master's hold, whose frequency
response is the continuous one times about ``exp(-j omega h / 2)`` for ``omega h << 1``.

The output at ``t_k`` depends only on samples before ``t_k`` (the model is strictly proper),
so the block can be stepped in lockstep with a plant.

``TN = 0`` means no neuromuscular lag: the rational part is the first-order lead-lag
``Kp (1 + TL s)/(1 + TI s)`` alone, with its lag state ``z' = (d - z)/TI`` integrated exactly
over the same two pieces (``z_{k+1} = E(h) z_k + E((1-f)h) G(fh) e_{k-m-1} + G((1-f)h) e_{k-m}``,
``E(t) = e^{-t/TI}``, ``G(t) = 1 - E(t)``), and the output at ``t_k`` is the continuous
output ``Kp (TL/TI d + (1 - TL/TI) z)`` just before ``t_k`` (its left limit: the lead-lag
passes the delayed error through, and the error sample ``e_k`` is not yet in force before
``t_k``). The block keeps its two states, the first now the output itself,
``x1_{k+1} = Kp (1 - TL/TI) z_{k+1} + Kp TL/TI e_{k-m}``; these are the limits of the
``TN > 0`` coefficients as ``TN -> 0``, so the output is continuous in ``TN`` down to 0.
With a pass-through the sampled output itself (not only its slope) steps where ``tau``
crosses a multiple of ``h``; a free ``tau`` is best fitted with ``TN > 0``.

Example
-------
>>> p = PrecisionPilot(Kp=0.2, TL_s=0.35, TI_s=0.5, tau_s=0.155, TN_s=0.1, step_s=0.01)
>>> out = [p.step(1.0) for _ in range(2000)]
>>> round(out[-1], 6)  # the static gain is Kp
0.2
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from cosim.settings import LIMITS, PilotSettings, check_limit

_PILOT = PilotSettings()

__all__ = [
    "PrecisionPilot",
    "precision_pilot_response",
    "rational_part_ss",
    "zoh_delay_coefficients",
    "lead_lag_coefficients",
    "delay_taps",
    "loop_coefficients",
    "loop_ranges",
    "phi_gamma_of",
]


def precision_pilot_response(omega_rad_s, Kp, TL_s, TI_s, tau_s=_PILOT.tau_s, TN_s=_PILOT.TN_s):
    """Continuous frequency response ``Y_p(j omega)`` of the precision pilot model.

    Parameters
    ----------
    omega_rad_s : array_like
        Angular frequencies in rad/s.
    Kp, TL_s, TI_s, tau_s, TN_s : float
        Gain (dimensionless), lead, lag, delay and neuromuscular lag (s).

    Returns
    -------
    numpy.ndarray of complex
        The response, the delay exact (``exp(-j omega tau)``, not a Pade approximation).

    Example
    -------
    >>> float(abs(precision_pilot_response([0.0], 0.2, 0.35, 0.5)[0]))
    0.2
    """
    s = 1j * np.asarray(omega_rad_s, dtype=float)
    return Kp * (1 + TL_s * s) / (1 + TI_s * s) * np.exp(-tau_s * s) / (1 + TN_s * s)


def rational_part_ss(Kp, TL_s, TI_s, TN_s):
    """State-space form of ``Kp (1 + TL s) / ((1 + TI s)(1 + TN s))``.

    States: ``x1`` the neuromuscular lag output (the pilot output), ``x2`` the lag state of the
    lead-lag. Returns ``(A, B, C)`` as numpy arrays; there is no direct feedthrough.
    """
    # (1 + TL s)/(1 + TI s) = TL/TI + (1 - TL/TI)/(1 + TI s): with z' = (d - z)/TI its output is
    # v = TL/TI d + (1 - TL/TI) z, and the neuromuscular lag gives x1' = (Kp v - x1)/TN.
    r = TL_s / TI_s
    A = np.array([[-1.0 / TN_s, Kp * (1.0 - r) / TN_s], [0.0, -1.0 / TI_s]])
    B = np.array([[Kp * r / TN_s], [1.0 / TI_s]])
    C = np.array([[1.0, 0.0]])
    return A, B, C


def _phi_gamma_expm(A, B, t):
    """``Phi(t) = exp(A t)`` and ``Gamma(t) = int_0^t exp(A s) ds B`` from one matrix exponential
    (the general route; :func:`_phi_gamma` is the closed form used in the loop)."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * t)
    return E[:n, :n], E[:n, n:]


def _phi_gamma(A, B, t):
    """``Phi(t)`` and ``Gamma(t)`` in closed form for the upper-triangular 2 x 2 ``A`` of
    :func:`rational_part_ss` (eigenvalues ``a = -1/TN``, ``c = -1/TI``, coupling ``b``):

    ``Phi = [[e^at, b d], [0, e^ct]]`` with ``d = (e^at - e^ct)/(a - c) = t e^ct expm1(x)/x``,
    ``x = (a - c) t`` (exact also for ``TI = TN``), and ``Gamma = A^-1 (Phi - I) B``. A fit
    builds a pilot for every simulation, and this is twenty times cheaper than ``expm``.
    """
    ea, bd, ec, g1, g2 = phi_gamma_of(float(A[0, 0]), float(A[0, 1]), float(A[1, 1]), float(B[0, 0]),
                                       float(B[1, 0]), t)
    return np.array([[ea, bd], [0.0, ec]]), np.array([[g1], [g2]])


def phi_gamma_of(a, b, c, b1, b2, t):
    """:func:`_phi_gamma` on plain floats: ``A = [[a, b], [0, c]]``, ``B = [[b1], [b2]]``; returns
    ``(Phi[0,0], Phi[0,1], Phi[1,1], Gamma[0], Gamma[1])``. :mod:`cosim.compiled_pilot` compiles
    this function as it is."""
    ea, ec = math.exp(a * t), math.exp(c * t)
    x = (a - c) * t
    d = t * ec * (math.expm1(x) / x if x != 0.0 else 1.0)
    em_a, em_c = math.expm1(a * t), math.expm1(c * t)
    g2 = b2 * em_c / c
    g1 = b1 * em_a / a + (b * b2 / a) * (d - em_c / c)
    return ea, b * d, ec, g1, g2


def zoh_delay_coefficients(Kp, TL_s, TI_s, tau_s, TN_s, step_s):
    """Exact discretisation of the pilot for held samples and a fractional delay.

    Returns ``(Ad, B_old, B_new, C, m, f)`` for
    ``x[k+1] = Ad x[k] + B_old e[k-m-1] + B_new e[k-m]`` and ``y[k] = C x[k]``, with
    ``tau = (m + f) h``. ``TN_s = 0``: the lead-lag alone (see the module's docstring).
    """
    m, f = delay_taps(tau_s, step_s)
    if TN_s == 0.0:
        return lead_lag_coefficients(Kp, TL_s, TI_s, f, step_s) + (m, f)
    # rational_part_ss's A and B as floats (the same operations), for the closed form
    r = TL_s / TI_s
    a, b, c, b1, b2 = -1.0 / TN_s, Kp * (1.0 - r) / TN_s, -1.0 / TI_s, Kp * r / TN_s, 1.0 / TI_s
    ea, bd, ec, _, _ = phi_gamma_of(a, b, c, b1, b2, step_s)
    _, _, _, g1, g2 = phi_gamma_of(a, b, c, b1, b2, f * step_s)
    ra, rbd, rc, rg1, rg2 = phi_gamma_of(a, b, c, b1, b2, (1.0 - f) * step_s)
    Ad = np.array([[ea, bd], [0.0, ec]])
    B_old = np.array([[ra, rbd], [0.0, rc]]) @ np.array([[g1], [g2]])
    return Ad, B_old, np.array([[rg1], [rg2]]), np.array([[1.0, 0.0]]), m, f


def lead_lag_coefficients(Kp, TL_s, TI_s, f, step_s):
    """``(Ad, B_old, B_new, C)`` of the lead-lag ``Kp (1 + TL s)/(1 + TI s)`` without a
    neuromuscular lag (``TN = 0``) in the two-state form of :func:`zoh_delay_coefficients`:
    states ``x1`` the output just before the sample time, ``x2`` the lag state ``z``.

    Over a step the held, delayed error is ``e_{k-m-1}`` for ``f h`` and ``e_{k-m}`` for the
    rest; with ``E(t) = exp(-t/TI)`` and ``G(t) = 1 - E(t)`` (exact for a constant input),
    ``z_{k+1} = E(h) z_k + E((1-f)h) G(fh) e_{k-m-1} + G((1-f)h) e_{k-m}`` and the output
    before ``t_{k+1}`` is ``Kp (r e_{k-m} + (1 - r) z_{k+1})``, ``r = TL/TI``.
    """
    r = TL_s / TI_s
    c = Kp * (1.0 - r)
    e_h = math.exp(-step_s / TI_s)
    g_old = math.exp(-(1.0 - f) * step_s / TI_s) * -math.expm1(-f * step_s / TI_s)
    g_new = -math.expm1(-(1.0 - f) * step_s / TI_s)
    Ad = np.array([[0.0, c * e_h], [0.0, e_h]])
    B_old = np.array([[c * g_old], [g_old]])
    B_new = np.array([[c * g_new + Kp * r], [g_new]])
    return Ad, B_old, B_new, np.array([[1.0, 0.0]])


def delay_taps(tau_s, step_s):
    """Integer and fractional part of the delay in samples: ``tau = (m + f) h``, ``0 <= f < 1``."""
    samples = tau_s / step_s
    m = int(math.floor(samples + 1e-12))
    f = samples - m
    if f < 1e-12:
        f = 0.0
    return m, f


#: ``name -> (low, low exclusive, high)`` of :data:`cosim.settings.LIMITS`: the test of
#: :func:`cosim.settings.check_limit` without the words of its message, which a fit would
#: otherwise format six times for each of its tens of thousands of pilots.
_RANGES = {name: (lim.get("low_exclusive", lim.get("low")), "low_exclusive" in lim, lim["high"])
           for name, lim in LIMITS.items() if isinstance(lim, dict)}
_LOOP_LIMITS = (("Kp", "Kp"), ("TL", "TL_s"), ("TI", "TI_s"), ("tau_s", "tau_s"), ("TN_s", "TN_s"),
                ("step_s", "step_s"))


def loop_ranges():
    """``[(low, low exclusive, high)]`` of Kp, TL_s, TI_s, tau_s, TN_s and step_s, the tests
    :func:`loop_coefficients` holds them to (floats and bools), for a compiled twin."""
    return [(float(_RANGES[limit][0]), bool(_RANGES[limit][1]), float(_RANGES[limit][2])) for limit, _ in _LOOP_LIMITS]


def loop_coefficients(Kp, TL_s, TI_s, tau_s=_PILOT.tau_s, TN_s=_PILOT.TN_s, step_s=_PILOT.step_s):
    """The pilot's discrete coefficients as a compiled loop takes them: ``(a, b_old, b_new, m)``,
    ``a`` the 2 x 2 ``Ad`` row-major, ``b_old`` and ``b_new`` of length 2 (float arrays), ``m``
    the whole-sample delay taps (:func:`zoh_delay_coefficients`), each parameter first held to
    its physically meaningful range (:func:`cosim.settings.check_limit`).

    The same numbers as :attr:`PrecisionPilot.coefficients`, without making the block: a fit
    flies tens of thousands of pilots, and this is half the cost of building one.

    Raises
    ------
    cosim.errors.CosimError
        For a value outside its range, in the words of :class:`PrecisionPilot`.
    """
    # the physically meaningful ranges that the fit's bounds are held to, in the same words:
    # check_limit only for a value that fails the plain test (it raises), the same test
    for (limit, name), value in zip(_LOOP_LIMITS, (Kp, TL_s, TI_s, tau_s, TN_s, step_s)):
        low, exclusive, high = _RANGES[limit]
        if not (math.isfinite(value) and (value > low if exclusive else value >= low) and value <= high):
            check_limit(limit, value, f"pilot parameter {name}")
    Kp, TL_s, TI_s = float(Kp), float(TL_s), float(TI_s)
    tau_s, TN_s, step_s = float(tau_s), float(TN_s), float(step_s)
    if TN_s == 0.0:
        Ad, B_old, B_new, _, m, _ = zoh_delay_coefficients(Kp, TL_s, TI_s, tau_s, TN_s, step_s)
        return Ad.ravel(), B_old.ravel(), B_new.ravel(), m
    # zoh_delay_coefficients' operations, in its order, straight into the flat arrays (its
    # 2 x 2 and 2 x 1 arrays cost more than the arithmetic); B_old keeps its matrix product,
    # whose BLAS kernel rounds differently from two products and a sum
    m, f = delay_taps(tau_s, step_s)
    r = TL_s / TI_s
    a, b, c, b1, b2 = -1.0 / TN_s, Kp * (1.0 - r) / TN_s, -1.0 / TI_s, Kp * r / TN_s, 1.0 / TI_s
    ea, bd, ec, _, _ = phi_gamma_of(a, b, c, b1, b2, step_s)
    _, _, _, g1, g2 = phi_gamma_of(a, b, c, b1, b2, f * step_s)
    ra, rbd, rc, rg1, rg2 = phi_gamma_of(a, b, c, b1, b2, (1.0 - f) * step_s)
    B_old = np.array([[ra, rbd], [0.0, rc]]) @ np.array([[g1], [g2]])
    return np.array((ea, bd, 0.0, ec)), B_old.ravel(), np.array((rg1, rg2)), m


class PrecisionPilot:
    """Discrete precision pilot: ``step(error) -> output`` once per communication step.

    Parameters
    ----------
    Kp : float
        Gain, control angle per attitude error (dimensionless, one angle unit for both).
    TL_s, TI_s : float
        Lead and lag time constants (s); ``TI_s > 0``.
    tau_s : float
        Pure time delay (s), >= 0 and not restricted to multiples of the step.
    TN_s : float
        Neuromuscular lag (s), >= 0; 0 means none (the lead-lag alone).
    step_s : float
        Step ``h`` between calls of :meth:`step` (s).

    Raises
    ------
    cosim.errors.CosimError
        For a value outside its physically meaningful range (:func:`cosim.settings.check_limit`,
        the ranges the fit's bounds are held to too).
    """

    def __init__(self, Kp, TL_s, TI_s, tau_s=_PILOT.tau_s, TN_s=_PILOT.TN_s, step_s=_PILOT.step_s):
        a, b_old, b_new, m = loop_coefficients(Kp, TL_s, TI_s, tau_s, TN_s, step_s)
        self.Kp, self.TL_s, self.TI_s = float(Kp), float(TL_s), float(TI_s)
        self.tau_s, self.TN_s, self.step_s = float(tau_s), float(TN_s), float(step_s)
        # plain floats: the block is stepped thousands of times per simulation
        self._a, self._b_old, self._b_new = a.tolist(), b_old.tolist(), b_new.tolist()
        self._m = m
        self._n = m + 2
        self.reset()

    @property
    def coefficients(self):
        """What a compiled loop needs: ``Ad`` (row-major), ``B_old``, ``B_new`` and the taps ``m``."""
        return {"a": list(self._a), "b_old": list(self._b_old), "b_new": list(self._b_new), "m": self._m}

    def reset(self):
        """Back to rest: zero error history, zero states."""
        self._buf = [0.0] * self._n
        self._head = 0  # index of the newest sample
        self._x1 = 0.0
        self._x2 = 0.0

    def step(self, error):
        """Take the error sample at ``t_k``, return the pilot output at ``t_k``."""
        n = self._n
        head = (self._head + 1) % n
        buf = self._buf
        buf[head] = error
        self._head = head
        e_new = buf[(head - self._m) % n]
        e_old = buf[(head - self._m - 1) % n]
        a, bo, bn = self._a, self._b_old, self._b_new
        x1, x2 = self._x1, self._x2
        self._x1 = a[0] * x1 + a[1] * x2 + bo[0] * e_old + bn[0] * e_new
        self._x2 = a[2] * x1 + a[3] * x2 + bo[1] * e_old + bn[1] * e_new
        return x1

    def run(self, errors):
        """Step through an open-loop error sequence from rest; returns the outputs (array)."""
        self.reset()
        return np.array([self.step(float(e)) for e in errors])

    def frequency_response(self, omega_rad_s):
        """The continuous model's response at ``omega_rad_s`` (see :func:`precision_pilot_response`)."""
        return precision_pilot_response(omega_rad_s, self.Kp, self.TL_s, self.TI_s, self.tau_s, self.TN_s)

    def discrete_frequency_response(self, omega_rad_s):
        """Frequency response of the discrete block itself, from error samples to output samples."""
        w = np.asarray(omega_rad_s, dtype=float)
        z = np.exp(1j * w * self.step_s)
        Ad = np.array(self._a).reshape(2, 2)
        out = np.empty(w.shape, dtype=complex)
        for i, zi in enumerate(z.ravel()):
            # e[k-m-1] and e[k-m] are z^-(m+1) and z^-m of the input
            b = (np.array(self._b_old) / zi + np.array(self._b_new)) * zi ** (-self._m)
            out.ravel()[i] = np.linalg.solve(zi * np.eye(2) - Ad, b)[0]
        return out
