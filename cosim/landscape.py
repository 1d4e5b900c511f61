"""The cost landscape of a case over Kp and TL, with the stability boundary and both optima.

A reader sees why the tracking optimum sits where it does: the cost ``J`` (design section 2)
falls towards high gain and lead until the loop runs out of phase margin, so the lowest cost
lies on (or just inside) the stability ridge, while the margin-constrained optimum sits on the
contour of the required phase margin. ``J`` is simulated on a ``points x points`` grid over the
Kp and TL bounds with TI held at the tracking optimum's value (a slice through it); the
phase-margin contours (0 deg and the required margin) come from the exact-delay frequency
response (:mod:`cosim.margins`) on a finer grid, no simulation needed. With an unstable plant
a phase margin of 0 deg is not the stability boundary (the Nyquist criterion counts
encirclements), so with plant data the boundary drawn is where the pilot loop's rightmost
closed-loop pole (exact delay, :func:`cosim.pilot_poles.pilot_loop_max_real`, for the whole grid at once
by :func:`cosim.margins_grid.pilot_loop_max_real_grid`) crosses the
imaginary axis; a slice with no stable pilot loop says so in its legend.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["cost_grid", "stability_grid", "write"]


def cost_grid(plant_spec, reference, options, bounds, TI_s, points=11, plant=None):
    """``(Kp, TL, J)``: the cost (deg^2) on a ``points x points`` grid at lag ``TI_s`` (s),
    flown on ``plant`` (``plant_spec`` opened already, left open) or on a plant opened here."""
    from cosim.fit.objective import Objective

    (k0, k1), (l0, l1) = bounds.as_list()[:2]
    kp, tl = np.linspace(k0, k1, points), np.linspace(l0, l1, points)
    opened = plant_spec.open() if plant is None else plant
    try:
        objective = Objective(opened, reference, None, options)
        J = np.array([[objective((k, t, TI_s)) for k in kp] for t in tl])
    except Exception:  # noqa: BLE001 - a loop that runs away has no cost: left blank
        J = np.full((points, points), math.nan)
    finally:
        if plant is None:
            opened.close()
    return kp, tl, J


def stability_grid(plant_response, bounds, TI_s, pilot, points=50):
    """The phase margin and the pilot loop's largest real part over a ``points x points`` grid of
    Kp and TL at lag ``TI_s`` (s), all pilots at once (:mod:`cosim.margins_grid`).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray, numpy.ndarray or None)
        ``Kp``, ``TL`` (the axes), the phase margin (deg) and the largest real part (1/s; None
        without plant data), the last two of shape ``(points, points)``, TL along the first axis.
    """
    from functools import partial

    from cosim.margins_grid import pilot_loop_max_real_grid, slice_phase_margins
    from cosim.slice_roots import tracked_roots

    (k0, k1), (l0, l1) = bounds.as_list()[:2]
    fk, fl = np.linspace(k0, k1, points), np.linspace(l0, l1, points)
    # the figure draws phase margins only: no gain margins, and the slice's shared lag factored out
    pm, crossover = slice_phase_margins(plant_response, fk, fl, TI_s, pilot.tau_s, pilot.TN_s)
    worst = None
    if plant_response.record is not None:
        # the whole grid in one block, its poles followed along each row of gains (cosim.slice_roots)
        K, T = np.meshgrid(fk, fl)
        worst = pilot_loop_max_real_grid(plant_response, K, T, TI_s, pilot.tau_s, pilot.TN_s, crossover, chunk=K.size,
                                         roots_of=partial(tracked_roots, columns=points))
    return fk, fl, pm, worst


def write(plant_spec, reference, options, bounds, plant_response, tracking, margin, path, title="", points=11,
          plant=None):
    """landscape.png of one case: ``tracking`` and ``margin`` are the two :class:`cosim.fit.FitResult`
    (``plant`` as for :func:`cost_grid`)."""
    from cosim.figlayout import layout
    from cosim.figures import KINDS, figure, release, save_png, subplots

    ti = tracking.parameters["TI"]
    kp, tl, J = cost_grid(plant_spec, reference, options, bounds, ti, points, plant)
    fk, fl, pm, worst = stability_grid(plant_response, bounds, ti, options.pilot)
    levels = np.quantile(J[np.isfinite(J)], np.linspace(0, 1, 15)) if np.isfinite(J).any() else None
    if levels is not None:
        fig, ax, cax, colorbar_kw = figure("landscape")
        cs = ax.contourf(kp, tl, np.log10(J), levels=np.log10(np.unique(levels)), cmap="viridis")
        fig.colorbar(cs, cax=cax, label="log10 cost J (deg^2)", **colorbar_kw)
    else:  # no cost anywhere: no colorbar, the axes its full width
        fig, ax = subplots(**KINDS["landscape"]["args"])
    need = (margin.constraints or {}).get("min_phase_margin_deg") or 30.0
    pm_clean = np.nan_to_num(pm, nan=180.0)
    if worst is not None:
        worst = np.clip(np.nan_to_num(worst, nan=0.0, neginf=-10.0), -10.0, 10.0)
        if (worst < 0).any() and (worst >= 0).any():
            c0 = ax.contour(fk, fl, worst, levels=[0.0], colors="r", linewidths=2)
            ax.clabel(c0, fmt={0.0: "pilot loop stable | unstable"}, fontsize=8)
        else:
            label = "pilot loop stable everywhere here" if (worst < 0).all() else "no stable pilot loop on this slice"
            ax.plot([], [], "r-", lw=2, label=label)
    else:
        c0 = ax.contour(fk, fl, pm_clean, levels=[0.0], colors="r", linewidths=2)
        ax.clabel(c0, fmt={0.0: "PM 0 (stability)"}, fontsize=8)
    c1 = ax.contour(fk, fl, pm_clean, levels=[need], colors="w", linewidths=1.5, linestyles="--")
    ax.clabel(c1, fmt={need: f"PM {need:g} deg"}, fontsize=8)
    t, m = tracking.parameters, margin.parameters
    ax.plot(t["Kp"], t["TL"], "rx", ms=12, mew=3, label=f"tracking optimum (J {tracking.cost:.3g}, {tracking.loop_quality})")
    ax.plot(m["Kp"], m["TL"], "wo", ms=9, mec="k", label=f"margin optimum (J {margin.cost:.3g}, {margin.loop_quality}, "
                                                        f"TI {m['TI']:.2f} s)")
    ax.set_xlabel("Kp (-)")
    ax.set_ylabel("TL (s)")
    ax.set_title(f"{title}: cost over Kp, TL at TI = {ti:.3f} s".strip(": "))
    ax.legend(loc="lower left", fontsize=8)
    layout(fig)  # tight_layout's margins, from text metrics (cosim.figlayout)
    save_png(fig, path)
    release(fig)  # for the next landscape in this process (a figure not of figure() is let go)
