"""SLSQP's forward differences, made here: the numbers scipy's own would give, at less cost.

Without a ``jac``, SLSQP (``scipy.optimize.minimize(method="SLSQP")``) takes the gradient of
the cost and the Jacobian of each constraint by ``scipy.optimize._numdiff.approx_derivative``
(``method="2-point"``, ``abs_step=eps``, the box as bounds): a forward step ``h = eps`` per
parameter, turned backwards where it would leave the box, and ``(f(x + h e_i) - f(x)) / dx_i``
with ``dx_i = (x_i + h_i) - x_i``. Its generic set-up (array namespaces, wrappers, bound
preparation) costs about 50 us a call, as much as a short simulation; a fit makes one call
per SLSQP iteration and per constraint. :func:`forward_gradient` and
:func:`forward_jacobian` compute the same points in the same order with the same floating-
point operations, so the fit's path and every result stay bit for bit (the study's compare
against the scipy route says so); where scipy would take another branch (a step that vanishes
against ``x``, a point outside the box) they hand over to scipy itself.
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["ForwardDifferences"]

#: scipy's relative step of the 2-point scheme for float64 (``_eps_for_method``): its fallback
#: where the absolute step vanishes against ``x``.
_EPS_2POINT = np.finfo(np.float64).eps ** 0.5


class ForwardDifferences:
    """The forward differences of SLSQP on one box.

    Parameters
    ----------
    box : sequence of (float, float)
        The bounds as given to ``minimize`` (finite lows and highs).
    step : float
        SLSQP's ``eps`` (parameter units).
    """

    def __init__(self, box, step):
        # scipy's old_bound_to_new: float of each bound
        self.lb = np.array([float(lo) for lo, _ in box])
        self.ub = np.array([float(hi) for _, hi in box])
        self.step = step
        self._low = [float(v) for v in self.lb]
        self._high = [float(v) for v in self.ub]

    def _steps(self, x0):
        """The steps ``h_i`` of ``approx_derivative`` with ``abs_step`` and the box, element by
        element: a step that vanishes against ``x_i`` becomes ``sqrt(eps) sign(x_i) max(1, |x_i|)``
        as there, then its ``_adjust_scheme_to_bounds`` ("1-sided") turns a step that leaves the
        box back, or shortens it to the farther bound where neither direction fits."""
        out = []
        for xi, lo, hi in zip(x0.tolist(), self._low, self._high):
            if not (lo <= xi <= hi) and not (xi != xi):
                raise ValueError("`x0` violates bound constraints.")  # scipy's words
            h = self.step
            if (xi + h) - xi == 0.0:
                h = _EPS_2POINT * (1.0 if xi >= 0 else -1.0) * max(1.0, abs(xi))
            lower, upper = xi - lo, hi - xi
            x = xi + h
            fitting = abs(h) <= max(lower, upper)
            if (x < lo or x > hi) and fitting:
                h = -h
            if not fitting and upper >= lower:
                h = upper / 1
            elif not fitting and upper < lower:  # neither, for a NaN: the step stays, as there
                h = -lower / 1
            out.append(h)
        return out

    def gradient(self, fun, x):
        """The gradient of the scalar ``fun`` at ``x`` as SLSQP's ScalarFunction forms it
        (``approx_derivative(fun, x, "2-point", abs_step=step, f0=fun(x), bounds=box)``).

        Parameters
        ----------
        fun : callable
            ``fun(x) -> float``, memoised by the caller (``fun(x)`` itself is asked again here).
        x : array_like
            The point, inside the box.

        Returns
        -------
        numpy.ndarray
            ``(f(x + h_i e_i) - f(x)) / dx_i`` for each parameter.
        """
        x0 = np.asarray(x, dtype=float)
        steps = self._steps(x0)
        f0 = fun(x0.copy())
        g = np.empty(x0.size)
        for i, h in enumerate(steps):
            x1 = x0.copy()
            x1[i] = x0[i] + h
            f1 = fun(x1)
            g[i] = (f1 - f0) / ((x0[i] + h) - x0[i])
        return g

    def jacobian(self, fun, x):
        """The Jacobian of the vector ``fun`` at ``x`` as SLSQP's constraint Jacobian forms it
        (the point clipped into the box first, with scipy's warning).

        Parameters
        ----------
        fun : callable
            ``fun(x) -> array of m``.
        x : array_like
            The point.

        Returns
        -------
        numpy.ndarray
            ``(m, n)``, or ``(n,)`` for one constraint value, as scipy returns it.
        """
        x = np.asarray(x)
        if (x < self.lb).any() or (x > self.ub).any():
            warnings.warn("Values in x were outside bounds during a minimize step, clipping to bounds",
                          RuntimeWarning, stacklevel=3)
            x = np.clip(x, self.lb, self.ub)
        x0 = np.asarray(x, dtype=float)
        f0 = np.atleast_1d(fun(x0))
        steps = self._steps(x0)
        jt = np.empty((x0.size, f0.size))
        for i, h in enumerate(steps):
            x1 = x0.copy()
            x1[i] = x0[i] + h
            jt[i] = (np.atleast_1d(fun(x1)) - f0) / ((x0[i] + h) - x0[i])
        return np.ravel(jt).T if f0.size == 1 else jt.T
