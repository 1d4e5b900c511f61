"""Roots of a grid of polynomials that vary smoothly along its rows, by continuation, each certified.

A landscape's slice (:func:`cosim.landscape.stability_grid`) asks for the closed-loop poles of
``50 x 50`` pilots (:func:`cosim.margins_grid.loop_poles_grid`): the roots of as many Pade
characteristic polynomials, about 17 each, found as the eigenvalues of their companion matrices
(most of a landscape's CPU time, issue 11). Along a row of the grid only the gain changes, by
a fiftieth of its range, and every root moves a little: from the roots of the pilot before,
Newton's iteration on the polynomial finds the next pilot's in three or four steps, for all the
rows of the grid at once.

Newton's iteration may lose a root (two starts drawn to one root, a real pair that meets and
leaves the real axis), so a pilot's roots are taken only when they are certified: a polynomial
of degree ``n`` has a root within ``n |p(z) / p'(z)|`` of any ``z`` (``p'/p`` is the sum of
``1 / (z - r_i)``), so when the ``n`` discs of these radii round the ``n`` approximations
(widened by the rounding of ``p(z)``) do not meet, each holds exactly one root and all are
found, each within its disc; they are taken when every disc is within :data:`ACCURACY` of its
root's size. A pilot whose roots are not certified, and the first of each row, get the
eigenvalues. The roots agree with the eigenvalues to about 1e-13 (relative, measured on the
study's plants; proved to within :data:`ACCURACY`), not bit for bit; those that
:func:`cosim.margins_grid.loop_poles_grid` then refines on the exact-delay equation, the ones
that decide stability, end where they end from the eigenvalues, to rounding.
"""

from __future__ import annotations

import numpy as np

__all__ = ["companion_roots", "tracked_roots", "NEWTON_STEPS", "ACCURACY"]

#: Newton steps at most from the pilot before (three or four reach the rounding from a fiftieth
#: of the range; the certificate, not the count, decides whether the roots are taken).
NEWTON_STEPS = 8

#: A pilot's roots are taken when every disc's radius is at most this, relative to the root's
#: size (absolute below 1): the proved radius is about 4e-10 on the study's plants (the factor
#: ``n`` and the rounding bound are pessimistic), the roots themselves far nearer.
ACCURACY = 1e-9


def companion_roots(char):
    """The roots of each row of ``char`` (n, d + 1; highest power first, the leading coefficient
    not zero): :func:`numpy.roots` for a stack, the eigenvalues of the companion matrices."""
    n, m = char.shape
    deg = m - 1
    comp = np.zeros((n, deg, deg))
    comp[:, 0, :] = -char[:, 1:] / char[:, :1]
    comp[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
    return np.linalg.eigvals(comp).astype(complex)


def _newton(c, z):
    """Newton's iteration on the polynomials ``c`` (rows, highest power first) from ``z`` (rows
    of starts), until the steps reach the rounding; returns the roots and the certificate
    radii (inf where none)."""
    deg = c.shape[1] - 1
    eps = np.finfo(float).eps
    z = z.copy()
    for _ in range(NEWTON_STEPS):
        p, dp = _value_and_slope(c, z)
        step = p / dp
        z -= step
        # converging quadratically: a step this small leaves an error of the order of its square
        if np.all(np.abs(step) <= 1e-12 * np.abs(z)):
            break
    p, dp = _value_and_slope(c, z)
    scale = np.abs(c[:, :1]) * np.ones(z.shape)  # sum |c_k| |z|^k, what bounds the rounding of p(z)
    az = np.abs(z)
    for k in range(1, deg + 1):
        scale *= az
        scale += np.abs(c[:, k:k + 1])
    # the disc round z that holds a root: n |p / p'|, p taken up to its rounding
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = deg * (np.abs(p) + 8.0 * deg * eps * scale) / np.abs(dp)
    return z, np.where(np.isfinite(radius), radius, np.inf)


def _value_and_slope(c, z):
    """``p(z)`` and ``p'(z)`` of each row's polynomial at its points, by Horner's rule."""
    v = np.empty(z.shape, dtype=complex)
    v[...] = c[:, :1]
    dv = np.zeros(z.shape, dtype=complex)
    for k in range(1, c.shape[1]):
        dv *= z
        dv += v
        v *= z
        v += c[:, k:k + 1]
    return v, dv


def _certified(z, radius):
    """Per row: every disc ``|s - z_i| <= radius_i`` apart from the others (so each holds one root)."""
    gap = np.abs(z[:, :, None] - z[:, None, :])
    apart = gap > radius[:, :, None] + radius[:, None, :]
    idx = np.arange(z.shape[1])
    apart[:, idx, idx] = True
    # and each root that close: the discs say where a root is, not yet that it is found
    close = radius <= ACCURACY * np.maximum(np.abs(z), 1.0)
    return apart.all(axis=(1, 2)) & close.all(axis=1) & np.isfinite(z).all(axis=1)


def tracked_roots(char, columns):
    """The roots of each row of ``char`` (n, d + 1), the rows a grid of ``n / columns`` rows of
    ``columns`` polynomials that change smoothly along a row (see the module docstring).

    Parameters
    ----------
    char : numpy.ndarray
        The polynomials (highest power first), row-major over the grid (a ``meshgrid`` raveled).
    columns : int
        Polynomials a row of the grid.

    Returns
    -------
    numpy.ndarray of complex, shape (n, d)
        Each polynomial's roots, in no particular order (as :func:`companion_roots`').
    """
    n, m = char.shape
    if columns < 2 or n % columns:
        return companion_roots(char)
    grid = char.reshape(n // columns, columns, m)
    out = np.empty((n // columns, columns, m - 1), dtype=complex)
    out[:, 0] = companion_roots(grid[:, 0])
    for k in range(1, columns):
        z, radius = _newton(grid[:, k], out[:, k - 1])
        ok = _certified(z, radius)
        out[ok, k] = z[ok]
        if not ok.all():
            out[~ok, k] = companion_roots(grid[~ok, k])
    return out.reshape(n, m - 1)
