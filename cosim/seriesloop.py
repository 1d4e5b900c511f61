"""Closed-loop poles of a chain of SISO transfer functions under unity feedback, in numpy alone.

:func:`cosim.crossover.closed_loop_poles` needs the poles of pilot x actuator x plant with
the delay's Pade approximant. python-control computes them in a few milliseconds, but
importing it costs about a second (it imports ``scipy.signal`` and ``scipy.stats``), longer
than a 64-box fit of a 30 s command; this module takes the same steps with numpy, operation
for operation, so that the poles are the same to the last bit (a test holds them against
python-control 0.10 on the study's plants and random pilots):

1. each transfer function ``num/den`` (descending powers of s) to state space in controller
   canonical form, as ``scipy.signal.tf2ss`` does after ``scipy.signal.normalize`` (leading
   zero coefficients trimmed, both polynomials divided by ``den[0]``) and python-control's
   ``TransferFunction`` (exact leading zeros trimmed first; a constant is a system with no
   state);
2. the series connection ``sys * other`` (``other`` first) of python-control's
   ``StateSpace.__mul__``;
3. unity negative feedback, python-control's ``StateSpace.feedback(1, -1)``;
4. the eigenvalues of the closed loop's ``A`` (``numpy.linalg.eigvals``).

The Pade approximant is python-control's ``pade`` (Golub and van Loan, *Matrix
Computations*, 3rd ed., algorithm 11.3.1), also repeated here.

Example
-------
>>> poles = feedback_poles([([1.0], [1.0, 1.0]), ([2.0], [1.0, 0.0])])  # 2 / (s (s + 1)), unity feedback
>>> sorted(round(p.imag, 6) for p in poles)   # s^2 + s + 2: -0.5 +- 1.322876j
[-1.322876, 1.322876]
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["pade", "state_space", "series", "feedback_poles"]


def pade(T, n=1):
    """Numerator and denominator (lists, descending powers of s) of the order-``n`` Pade
    approximant of ``exp(-T s)``, numerator degree ``n`` (python-control's ``pade(T, n)``)."""
    if not T >= 0:
        raise ValueError("require T >= 0")
    if not n >= 0:
        raise ValueError("require n >= 0")
    if T == 0:
        return [1], [1]
    numdeg = n
    num = [0.0 for _ in range(numdeg + 1)]
    num[-1] = 1.0
    cn = 1.0
    for k in range(1, numdeg + 1):
        cn *= -T * (numdeg - k + 1) / (numdeg + n - k + 1) / k
        num[numdeg - k] = cn
    den = [0.0 for _ in range(n + 1)]
    den[-1] = 1.0
    cd = 1.0
    for k in range(1, n + 1):
        cd *= T * (n - k + 1) / (numdeg + n - k + 1) / k
        den[n - k] = cd
    num = [coeff / den[0] for coeff in num]
    den = [coeff / den[0] for coeff in den]
    return num, den


def _trimmed(coefficients):
    """The polynomial as a float array without its exact leading zeros (``[0.]`` if all are)."""
    p = np.array([float(c) for c in np.atleast_1d(coefficients)])
    nonzero = np.flatnonzero(p)
    return p[nonzero[0]:] if nonzero.size else np.zeros(1)


def state_space(num, den):
    """``(A, B, C, D)`` of ``num/den`` in controller canonical form (2-D arrays; a constant has
    no state: ``A`` is 0 x 0)."""
    num, den = _trimmed(num), _trimmed(den)
    if not den.any():
        raise ValueError("the denominator is zero")
    if not num.any():
        den = np.ones(1)
    if num.size > den.size:
        raise ValueError("transfer function is non-proper; can't convert to StateSpace system")
    if num.size == 1 and den.size == 1:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[num[0] / den[0]]])
    # scipy.signal.normalize: divided by den[0], leading numerator zeros (to 1e-14) trimmed
    num, den = np.atleast_2d(num) / den[0], den / den[0]
    leading = 0
    for j in range(num.shape[-1]):
        if np.all(np.abs(num[:, j]) <= 1e-14):
            leading += 1
        else:
            break
    if leading > 0:
        warnings.warn("Badly conditioned filter coefficients (numerator): the results may be meaningless",
                      stacklevel=2)
        if leading == num.shape[1]:
            leading -= 1
        num = num[:, leading:]
    # scipy.signal.tf2ss
    M, K = num.shape[1], len(den)
    num = np.hstack((np.zeros((num.shape[0], K - M), dtype=num.dtype), num))
    D = np.atleast_2d(num[:, 0])
    A = np.r_[-np.array([den[1:]]), np.eye(K - 2, K - 1)]
    B = np.eye(K - 1, 1)
    C = num[:, 1:] - np.outer(num[:, 0], den[1:])
    return A, B, C, D.reshape((C.shape[0], B.shape[1]))


def series(first, then):
    """``then * first`` of python-control: ``first``'s output drives ``then`` (each ``(A, B, C, D)``)."""
    A1, B1, C1, D1 = then
    A2, B2, C2, D2 = first
    A = np.concatenate((np.concatenate((A2, np.zeros((A2.shape[0], A1.shape[1]))), axis=1),
                        np.concatenate((B1 @ C2, A1), axis=1)), axis=0)
    B = np.concatenate((B2, B1 @ D2), axis=0)
    C = np.concatenate((D1 @ C2, C1), axis=1)
    return A, B, C, D1 @ D2


def _unity_feedback(system, sign=-1):
    """python-control's ``StateSpace.feedback(1, sign)`` of a SISO ``(A, B, C, D)``."""
    A1, B1, C1, D1 = system
    A2, B2, C2, D2 = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[1.0]])
    F = np.eye(1) - sign * D2 @ D1
    if np.linalg.matrix_rank(F) != 1:
        raise ValueError("I - sign * D2 * D1 is singular to working precision.")
    E_D2_C2 = np.linalg.solve(F, np.concatenate((D2, C2), axis=1))
    E_D2, E_C2 = E_D2_C2[:, :1], E_D2_C2[:, 1:]
    T1 = np.eye(1) + sign * D1 @ E_D2
    A = np.concatenate((np.concatenate((A1 + sign * B1 @ E_D2 @ C1, sign * B1 @ E_C2), axis=1),
                        np.concatenate((B2 @ T1 @ C1, A2 + sign * B2 @ D1 @ E_C2), axis=1)), axis=0)
    return A


def feedback_poles(chain):
    """Poles (1/s, complex) of the unity negative feedback around the series ``chain`` of
    transfer functions ``[(num, den), ...]``, multiplied as python-control's
    ``ss(chain[0]) * ss(chain[1]) * ...`` (each block drives the product of those before it;
    the order decides the last bits, not the poles)."""
    loop = state_space(*chain[0])
    for num, den in chain[1:]:
        loop = series(state_space(num, den), loop)
    A = _unity_feedback(loop)
    return np.linalg.eigvals(A).astype(complex) if A.shape[0] else np.array([])
