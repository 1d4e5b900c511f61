"""When no box meets the constraints: the pilot within the bounds that comes closest.

The margins and the pilot loop's poles are analytic in (Kp, TL, TI) once the plant's frequency
response (and, for the poles, its data) is known (:mod:`cosim.margins`), so the search costs no
simulation. The margins come first, stability second: a pilot who keeps his margins is what the
margin estimate is for, and a slow mode no pilot within the bounds stabilises should not make
the answer a loop at the edge of a pilot-induced oscillation.

- The margin slack ``min_i (margin_i - bound_i)`` (deg or dB) is maximised over the bounds,
  first on a grid of ``points ** 3`` pilots, then by Nelder-Mead from the grid's best, held
  inside the bounds.
- When the margins are reachable (some grid pilot meets them) but the constraints also ask for
  a stable pilot loop, the search is instead for the pilot with the least unstable pilot loop
  among those that keep the margins: ``stability slack + K min(0, margin slack)`` with a large
  ``K``, from the best of the grid's pilots that keep the margins, by Nelder-Mead. The least
  unstable pilot loop over the whole bounds, margins or not, is reported beside it
  (``best_stability``: every other grid point, then Nelder-Mead).

The point found is the fit's "feasible as possible" answer, reported with its margins and the
pilot loop's largest real part.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["best_reachable", "winner_margins"]

#: Weight of a margin shortfall (deg or dB) against the stability slack in the second search.
_MARGIN_WEIGHT = 1.0e3


def _maximise(fun, lims, x0):
    """Nelder-Mead in the unit cube from ``x0``, held inside ``lims``; ``x0`` when that is better."""
    from scipy.optimize import minimize

    lo, hi = np.array([b[0] for b in lims]), np.array([b[1] for b in lims])
    span = hi - lo
    res = minimize(lambda z: -fun(np.clip(lo + span * z, lo, hi)), (x0 - lo) / span, method="Nelder-Mead",
                   options={"xatol": 1e-6, "fatol": 1e-6, "maxiter": 2000})
    x = np.clip(lo + span * res.x, lo, hi)
    return x0 if fun(x) < fun(x0) else x


def _finite(v):
    return float(v) if math.isfinite(v) else None


#: How far (deg, dB, or units of the stability slack) a grid value computed for all pilots at
#: once may be from the point function's before the point function is asked: every value within
#: this of a decision (the grid's best, the sign of a slack) is recomputed one point at a time.
#: The margins of the whole grid equal the point function's bit for bit (measured) and the
#: largest real parts agree to about 1e-12 1/s, far inside it.
RECHECK = 1e-6


def _exact_best(fun, grid, approx, ceiling=math.inf):
    """``(index, value)`` of the largest of ``fun`` over ``grid`` (the first of equals, as
    ``argmax`` of ``fun`` at every point gives it), ``fun`` asked only where ``approx`` (its
    values for the whole grid at once) comes within :data:`RECHECK` of the largest; none of
    the grid is skipped when ``approx`` has a NaN. No point beats ``ceiling`` (a cap on ``fun``)."""
    if np.isnan(approx).any():
        candidates = np.arange(len(grid))
    else:
        candidates = np.flatnonzero(approx >= approx.max() - RECHECK)
    best, value = None, -math.inf
    for i in candidates:
        v = fun(grid[i])
        if best is None or v > value or (math.isnan(v) and not math.isnan(value)):
            best, value = int(i), v
        if value >= ceiling or math.isnan(value):
            break
    return best, value


def _exact_sign(fun, grid, approx):
    """``fun >= 0`` at each point of ``grid``, ``fun`` asked only where ``approx`` is within
    :data:`RECHECK` of zero (or NaN)."""
    out = approx >= 0.0
    for i in np.flatnonzero(~(np.abs(approx) > RECHECK)):
        out[i] = fun(grid[i]) >= 0.0
    return out


def _grid_margin_slack(constraints, grid, pilot):
    """The margin slack of every row of ``grid`` at once, as ``min`` over
    :meth:`cosim.fit.objective.MarginConstraints.margin_values` gives it one at a time, and the
    rows' crossovers (rad/s)."""
    from cosim.margins_grid import pilot_margins_grid

    m = pilot_margins_grid(constraints.plant, grid[:, 0], grid[:, 1], grid[:, 2], pilot.tau_s, pilot.TN_s)
    slack = np.full(len(grid), np.inf)
    # no crossover counts as 180 deg of phase margin, 60 dB of gain margin (margin_values)
    if constraints.min_phase_margin_deg is not None:
        pm = m["phase_margin_deg"]
        slack = np.minimum(slack, np.where(np.isnan(pm), 180.0, pm) - constraints.min_phase_margin_deg - 0.0)
    if constraints.min_gain_margin_dB is not None:
        gm = m["gain_margin_dB"]
        slack = np.minimum(slack, np.where(np.isnan(gm), 60.0, gm) - constraints.min_gain_margin_dB - 0.0)
    return np.where(np.isinf(slack), 0.0, slack), m["crossover_rad_s"]


def _grid_stability_slack(constraints, grid, pilot, crossover_rad_s):
    """:meth:`cosim.fit.objective.MarginConstraints.stability_value` of every row of ``grid`` at once."""
    from cosim.fit.objective import STABILITY_CAP, STABILITY_UNIT_1_PER_S
    from cosim.margins_grid import pilot_loop_max_real_grid

    worst = pilot_loop_max_real_grid(constraints.plant, grid[:, 0], grid[:, 1], grid[:, 2], pilot.tau_s, pilot.TN_s,
                                     crossover_rad_s)
    return np.minimum(-worst / STABILITY_UNIT_1_PER_S, STABILITY_CAP) - 0.0


def best_reachable(constraints, bounds, pilot, points=13):
    """The pilot within ``bounds`` that comes closest to ``constraints``.

    The grids are evaluated for all their pilots at once (:mod:`cosim.margins_grid`); every
    decision (the grid's best, whether a pilot keeps the margins) is taken on the point
    functions' values wherever the two could differ (:data:`RECHECK`), and Nelder-Mead runs on
    the point functions, so the answer is the one a point-by-point search gives.

    Parameters
    ----------
    constraints : cosim.fit.objective.MarginConstraints
    bounds : cosim.fit.bounds.Bounds
    pilot : cosim.settings.PilotSettings
        The fixed delay and neuromuscular lag (s).
    points : int
        Grid points per parameter of the first search.

    Returns
    -------
    dict
        ``Kp``, ``TL``, ``TI`` of the point, its ``phase_margin_deg``, ``gain_margin_dB``,
        ``pilot_loop_max_real_1_per_s`` (NaN without plant data), ``shortfall`` (the largest
        amount, deg, dB or units of 0.01 1/s, by which it misses a constraint; 0 if none) and
        ``limited_by`` (``"margins"`` or ``"stability"``); with a stability constraint also
        ``best_stability``: the least unstable pilot loop within the bounds (``Kp``, ``TL``,
        ``TI``, ``pilot_loop_max_real_1_per_s``, ``phase_margin_deg``, ``gain_margin_dB``).
    """
    from cosim.fit.objective import STABILITY_CAP
    from cosim.margins import pilot_loop_max_real, pilot_margins

    lims = bounds.as_list()

    def margin_slack(x):
        return min(constraints.margin_values(x, pilot)[0], default=0.0)

    def stability_slack(x):
        m = pilot_margins(constraints.plant, x[0], x[1], x[2], pilot.tau_s, pilot.TN_s)
        return constraints.stability_value(x, pilot, m["crossover_rad_s"])

    axes = [np.linspace(a, b, points) for a, b in lims]
    grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T
    approx, crossover = _grid_margin_slack(constraints, grid, pilot)
    i, top = _exact_best(margin_slack, grid, approx)
    x = _maximise(margin_slack, lims, grid[i])
    limited_by = "margins"
    best_stability = None
    if constraints.needs_stability:
        if top >= 0.0:
            # the margins are reachable: the least unstable pilot loop among the pilots that keep
            # them (the poles computed only where the grid keeps the margins)
            def held(z):
                return stability_slack(z) + _MARGIN_WEIGHT * min(0.0, margin_slack(z))

            keep = _exact_sign(margin_slack, grid, approx)
            stab = _grid_stability_slack(constraints, grid[keep], pilot, crossover[keep])
            j, _ = _exact_best(stability_slack, grid[keep], stab, STABILITY_CAP)
            x = _maximise(held, lims, grid[keep][j])
            limited_by = "stability"
        # the least unstable pilot loop, margins or not: a coarser grid (every other point) will do
        coarse = np.array(np.meshgrid(*[a[::2] for a in axes], indexing="ij")).reshape(3, -1).T
        stab = _grid_stability_slack(constraints, coarse, pilot, _grid_margin_slack(constraints, coarse, pilot)[1])
        j, most = _exact_best(stability_slack, coarse, stab, STABILITY_CAP)
        s = _maximise(stability_slack, lims, coarse[j]) if most < 0.0 else coarse[j]
        ms = pilot_margins(constraints.plant, s[0], s[1], s[2], pilot.tau_s, pilot.TN_s)
        worst = pilot_loop_max_real(constraints.plant, s[0], s[1], s[2], pilot.tau_s, pilot.TN_s, ms["crossover_rad_s"])
        best_stability = {"Kp": float(s[0]), "TL": float(s[1]), "TI": float(s[2]),
                          "pilot_loop_max_real_1_per_s": _finite(worst),
                          "phase_margin_deg": ms["phase_margin_deg"], "gain_margin_dB": ms["gain_margin_dB"]}
    m = pilot_margins(constraints.plant, x[0], x[1], x[2], pilot.tau_s, pilot.TN_s)
    worst = pilot_loop_max_real(constraints.plant, x[0], x[1], x[2], pilot.tau_s, pilot.TN_s, m["crossover_rad_s"])
    out = {"Kp": float(x[0]), "TL": float(x[1]), "TI": float(x[2]), "phase_margin_deg": m["phase_margin_deg"],
           "gain_margin_dB": m["gain_margin_dB"], "pilot_loop_max_real_1_per_s": _finite(worst),
           "shortfall": float(constraints.violation(x, pilot)), "limited_by": limited_by}
    if best_stability is not None:
        out["best_stability"] = best_stability
    return out


def winner_margins(parameters, plant_response):
    """fit.json's ``margins`` and ``loop_quality`` of the winner (see :func:`cosim.margins.loop_quality`)."""
    from cosim.margins import loop_quality

    q = loop_quality(parameters, plant_response)
    quality = q.pop("loop_quality")
    q["plant_response"] = plant_response.source
    return q, quality
