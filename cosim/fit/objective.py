"""The cost of one box as a function of the free pilot parameters, and SLSQP in that box.

Design section 2: ``J = int_0^1 (target - y)^2 dt*`` in degrees squared
(:func:`cosim.master.cost`), minimised by SLSQP (scipy) from the box's centre, bounded by the box.
One memoised objective per box: a box's outcome never depends on which boxes ran before it or
where it ran, so serial, parallel and distributed fits agree bit for bit.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field

import numpy as np

from cosim import master
from cosim.errors import CosimError
from cosim.fit.bounds import DEFAULT_FREE, LIMIT_NAME, PARAMS, box_centre, parse_splits, splits_of
from cosim.fit.fdiff import ForwardDifferences
from cosim.fit.result import BoxOutcome
from cosim.settings import PilotSettings, check_limit

__all__ = ["FitOptions", "MarginConstraints", "check_margins", "Objective", "run_box", "INFEASIBLE",
           "STABILITY_UNIT_1_PER_S"]

#: The message prefix of a box whose end point violates a margin constraint.
INFEASIBLE = "infeasible"


def check_margins(min_phase_margin_deg, min_gain_margin_dB):
    """CosimError unless each bound is None or a number in [0, 90) (deg, dB)."""
    for name, v in (("minimum phase margin", min_phase_margin_deg), ("minimum gain margin", min_gain_margin_dB)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v < 90.0):
            raise CosimError(f"{name} must be a number in [0, 90), got {v!r}")


#: One unit of the stability constraint's slack (1/s): the three slacks (deg, dB, and the
#: pilot loop's largest real part in these units) are then of one order for SLSQP and for
#: :func:`cosim.fit.constraints.best_reachable`.
STABILITY_UNIT_1_PER_S = 0.01
#: The stability slack is capped here (units above): a loop this well damped is stable enough,
#: and a flat cap keeps a pilot loop with no pole of its own finite.
STABILITY_CAP = 100.0


#: A box is not searched when no pilot on a ``SCREEN_POINTS ** 3`` grid over it (corners
#: included) comes within ``-SCREEN_SLACK`` deg (or dB) of the margins: SLSQP, held inside the
#: box, would end infeasible there, after spending most of a margin fit's simulations on a line
#: search that cannot succeed (measured on the default study: 46 of side-step L2's 64 boxes, 8366
#: of its 9846 simulations). A screen on a grid proves nothing between its points, so the guard
#: is wide: in the twelve study cases every box whose SLSQP ended meeting the margins had a grid
#: point within 0.05 deg of them, a hundred times inside the 5 deg kept here.
SCREEN_POINTS = 4
SCREEN_SLACK = -5.0
#: The screen's margins use every 4th frequency of the margin grid (300 of 1200), 4.5 times
#: cheaper (64 pilots at once, :func:`cosim.margins_screen.pilot_margins_batch`): measured within 0.07
#: deg and dB of the full grid's over 125 pilots on each study plant, about 1 deg for a pilot
#: with a crossover fast enough to be 150 deg unstable; inside the 5 deg guard either way.
SCREEN_STRIDE = 4


@dataclass(frozen=True)
class MarginConstraints:
    """Lower bounds on the open loop's margins (issue 12), SLSQP inequality constraints, and
    a stable pilot loop.

    Margins read off the open loop's frequency response do not by themselves say that the
    closed loop is stable: with unstable plant poles (the lateral and hover modes here) the
    Nyquist criterion needs the encirclements of -1 as well (Franklin, Powell and Emami-Naeini,
    *Feedback Control of Dynamic Systems*, section 6.3). The margins measure how far the
    frequency response stays from -1, that is, how much gain or phase the loop takes before it
    loses stability, only once the loop is known to be stable. So, with plant data, a box's end
    point is feasible only when the pilot loop's closed-loop poles (the exact-delay roots of
    :func:`cosim.margins.loop_poles`, the plant's own unstable modes left out by
    :func:`cosim.margins.classify_poles`) are in the left half plane as well (SLSQP itself holds
    the margins, see :meth:`values`). A measured response carries no poles: there the margins
    alone are constrained (``closed_loop_stable`` is then False in :meth:`as_dict`).

    Parameters
    ----------
    min_phase_margin_deg : float or None
        Phase margin the fitted loop must keep (deg); None: no constraint.
    min_gain_margin_dB : float or None
        Gain margin the fitted loop must keep (dB); None: no constraint.
    plant : cosim.margins.PlantResponse
        The plant's frequency response (plant data or measured through the FMU).
    aim_deg : float
        SLSQP aims this far inside each bound (deg, dB, or units of
        :data:`STABILITY_UNIT_1_PER_S`), because it stops on an active constraint only to
        within its tolerance; an end point counts as feasible when it meets the bounds themselves.
    stable : bool
        Require a stable pilot loop (with plant data; ignored for a measured response).
    """

    min_phase_margin_deg: float = None
    min_gain_margin_dB: float = None
    plant: object = field(default=None, compare=False, repr=False)
    aim_deg: float = 0.01
    stable: bool = True

    def __post_init__(self):
        check_margins(self.min_phase_margin_deg, self.min_gain_margin_dB)
        if self.plant is None:
            raise CosimError("margin constraints need the plant's frequency response")

    @property
    def needs_stability(self):
        """Whether the pilot loop's poles are constrained (asked for, and the plant data known)."""
        return bool(self.stable) and self.plant.record is not None

    def as_dict(self):
        """fit.json's ``constraints``: the two bounds, whether the pilot loop must be stable, and
        where the plant response came from."""
        return {"min_phase_margin_deg": self.min_phase_margin_deg, "min_gain_margin_dB": self.min_gain_margin_dB,
                "closed_loop_stable": self.needs_stability, "plant_response": self.plant.source}

    def margin_values(self, x, pilot, aim=0.0):
        """The margins' slacks at ``x`` = (Kp, TL, TI) (deg, dB), each >= 0 when met, with each
        bound raised by ``aim``, and the margins themselves (:func:`cosim.margins.pilot_margins`)."""
        m = self.plant.pilot_margins(x[0], x[1], x[2], pilot.tau_s, pilot.TN_s)
        out = []
        if self.min_phase_margin_deg is not None:
            pm = m["phase_margin_deg"]
            out.append((180.0 if math.isnan(pm) else pm) - self.min_phase_margin_deg - aim)
        if self.min_gain_margin_dB is not None:
            gm = m["gain_margin_dB"]
            out.append((60.0 if math.isnan(gm) else gm) - self.min_gain_margin_dB - aim)
        return out, m

    def stability_value(self, x, pilot, crossover_rad_s, aim=0.0):
        """The stability slack at ``x``: minus the pilot loop's largest real part, in units of
        :data:`STABILITY_UNIT_1_PER_S`, capped at :data:`STABILITY_CAP`, less ``aim``."""
        from cosim.margins import pilot_loop_max_real

        worst = pilot_loop_max_real(self.plant, x[0], x[1], x[2], pilot.tau_s, pilot.TN_s, crossover_rad_s)
        return min(-worst / STABILITY_UNIT_1_PER_S, STABILITY_CAP) - aim

    def values(self, x, pilot, aim=0.0):
        """SLSQP's inequality constraints at ``x`` = (Kp, TL, TI): the margins' slacks (deg, dB),
        each >= 0 when met (:meth:`margin_values`). The pilot loop's stability is not among them
        but checked at each box's end point (:meth:`violation`): which poles are the plant's own
        depends on the crossover, so the stability slack jumps where a slow pole changes sides,
        and as an SLSQP constraint it stalled the line search (measured on side-step level 3:
        the box that finds the stable optimum, J = 10.16 deg^2, stopped at "positive directional
        derivative", and the fit ended at 10.74)."""
        return self.margin_values(x, pilot, aim)[0]

    def box_best_slack(self, box, pilot):
        """The largest margin slack (deg, dB) on a :data:`SCREEN_POINTS` ^ 3 grid over ``box``
        ([[low, high]] of Kp, TL, TI), corners included, on the coarser frequency grid of
        :data:`SCREEN_STRIDE`: no simulation needed."""
        from cosim.margins_screen import pilot_margins_batch

        axes = [np.linspace(lo, hi, SCREEN_POINTS) for lo, hi in box]
        grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T
        pm, gm = pilot_margins_batch(self.plant, grid, pilot.tau_s, pilot.TN_s, stride=SCREEN_STRIDE)
        slack = np.full(len(grid), np.inf)
        # as margin_values: no crossover counts as 180 deg of phase margin, 60 dB of gain margin
        if self.min_phase_margin_deg is not None:
            slack = np.minimum(slack, np.where(np.isnan(pm), 180.0, pm) - self.min_phase_margin_deg)
        if self.min_gain_margin_dB is not None:
            slack = np.minimum(slack, np.where(np.isnan(gm), 60.0, gm) - self.min_gain_margin_dB)
        return float(np.max(np.where(np.isinf(slack), 0.0, slack)))

    def violation(self, x, pilot):
        """The largest shortfall at ``x`` (deg, dB, or units of :data:`STABILITY_UNIT_1_PER_S` for
        the pilot loop's stability when constrained; 0 when everything is met)."""
        slacks, m = self.margin_values(x, pilot)
        if self.needs_stability:
            slacks.append(self.stability_value(x, pilot, m["crossover_rad_s"]))
        return max(0.0, -min(slacks, default=0.0))


@dataclass(frozen=True)
class FitOptions:
    """Which pilot parameters are free, the fixed ones' values, and the optimiser's settings.

    Parameters
    ----------
    pilot : cosim.settings.PilotSettings
        The pilot's delay and neuromuscular lag (used where they are not free), and the
        communication step (s).
    splits : int or dict
        Sub-ranges per free parameter: one number for all (``splits ** n_free`` boxes) or
        ``{name: n}`` (names left out get 4).
    ftol, maxiter : float, int
        SLSQP settings (``ftol`` on the cost relative to the box's starting cost).
    fd_step : float
        The finite-difference step for SLSQP's gradient (parameter units).
    engine : str
        The loop (see :func:`cosim.master.simulate`), ``"auto"`` by default.
    free : tuple of str
        The estimated parameters, in the order of :data:`cosim.fit.bounds.PARAMS` (Kp, TL,
        TI by default); the boxes split these only.
    fixed : tuple of (str, float)
        Values of Kp, TL or TI where they are not free (tau and TN, when not free, are the
        ``pilot``'s: one home for each value).
    """

    pilot: PilotSettings = PilotSettings()
    splits: int = 4
    ftol: float = 1e-10
    maxiter: int = 100
    fd_step: float = 1e-7
    engine: str = "auto"
    constraints: MarginConstraints = None
    free: tuple = DEFAULT_FREE
    fixed: tuple = ()

    def __post_init__(self):
        if not isinstance(self.pilot, PilotSettings):
            raise CosimError(f"pilot must be a PilotSettings, got {self.pilot!r}")
        if isinstance(self.splits, dict):
            object.__setattr__(self, "splits", parse_splits(",".join(f"{k}={v}" for k, v in self.splits.items()),
                                                            self.free))
        elif not (isinstance(self.splits, int) and self.splits >= 1):
            raise CosimError(f"splits must be a whole number >= 1, got {self.splits!r}")
        free = tuple(self.free)
        bad = [n for n in free if n not in PARAMS]
        if bad or not free or len(set(free)) != len(free):
            raise CosimError(f"free parameters must be distinct names of {', '.join(PARAMS)}, got {free!r}")
        object.__setattr__(self, "free", tuple(n for n in PARAMS if n in free))
        fixed = dict(self.fixed)
        for name, value in fixed.items():
            if name in ("tau", "TN"):
                raise CosimError(f"a fixed {name} is the pilot settings' ({name}_s), not a fixed value")
            if name not in PARAMS or name in self.free:
                raise CosimError(f"fixed {name!r} is not a pilot parameter held fixed")
            check_limit(LIMIT_NAME[name], float(value), f"fixed {name}")
        for name in ("Kp", "TL", "TI"):
            if name not in self.free and name not in fixed:
                raise CosimError(f"{name} is neither free nor fixed: give its value (--fix {name}=VALUE)")
        object.__setattr__(self, "fixed", tuple((n, float(fixed[n])) for n in PARAMS if n in fixed))
        if self.constraints is not None and self.free != DEFAULT_FREE:
            raise CosimError("margin constraints are for the published free set Kp, TL, TI "
                             f"(free here: {', '.join(self.free)})")

    def as_dict(self):
        """Flat and JSON-ready: the pilot's settings, then the optimiser's (fit.json's
        ``options``); a free tau or TN shows as None here (the result's ``free`` and ``fixed``
        say which parameters were estimated)."""
        d = asdict(self)
        d.pop("free")
        d.pop("fixed")
        d.pop("constraints")  # the published method's options stay as they were
        pilot = d.pop("pilot")
        for name in ("tau", "TN"):
            if name in self.free:
                pilot[f"{name}_s"] = None
        if isinstance(self.splits, dict):
            d["splits"] = dict(self.splits)
        out = {**pilot, **d}
        if self.constraints is not None:
            out["constraints"] = self.constraints.as_dict()
        return out

    def splits_list(self):
        """Sub-ranges of each free parameter, in the order of :attr:`free`."""
        return splits_of(self.splits, self.free)

    def fixed_values(self):
        """``{name: value}`` of every parameter that is not free (tau and TN from the pilot)."""
        out = dict(self.fixed)
        for name in ("tau", "TN"):
            if name not in self.free:
                out[name] = getattr(self.pilot, f"{name}_s")
        return {n: out[n] for n in PARAMS if n in out}

    def parameters(self, x):
        """All five pilot parameters ``{Kp, TL, TI, tau, TN}`` for the free ones' values ``x``."""
        values = dict(zip(self.free, x))
        values.update(self.fixed_values())
        return {n: values[n] for n in PARAMS}


class Objective:
    """The cost as a function of the free parameters (:attr:`FitOptions.free`) on one plant, memoised so repeated points cost
    nothing; ``simulations`` counts the closed-loop runs. ``target`` is a measured response
    (identification) or None (tracking: the command itself)."""

    def __init__(self, plant, reference, target, options):
        self.plant = plant
        self.reference = reference
        self.target = target
        self.options = options
        self.cache = {}
        self.simulations = 0
        # what every simulation shares, made once (the same arrays and values as made each time):
        # the grid, the reference and the target on it, and the cost's time steps
        self._course = master.Course.of(reference, options.pilot.step_s)
        t = self._course.time_s
        self._target = self._course.reference_rad if target is None else target.sample(t)
        self._weights = master.cost_weights(t)
        # and for every run: the engine, decided on the first (master.Flight), the cost's
        # scratch arrays, and where each of the five pilot parameters comes from, as
        # FitOptions.parameters takes them (a free one from x, a fixed one its value)
        self._flight = master.Flight(plant, self._course, options.engine)
        self._cost = master.TrackingCost(self._weights, self._target)
        fixed = options.fixed_values()
        self._take = tuple((options.free.index(n), None) if n in options.free else (None, fixed[n]) for n in PARAMS)
        self._step_s = options.pilot.step_s

    def history(self, x):
        """The closed loop flown with pilot ``x`` (not counted, not memoised)."""
        Kp, TL, TI, tau, TN = (x[i] if i is not None else v for i, v in self._take)
        return self._flight.fly(Kp, TL, TI, tau, TN, self.options.pilot.step_s)

    def __call__(self, x):
        key = tuple(map(float, x))
        cost = self.cache.get(key)
        if cost is None:
            self.simulations += 1
            Kp, TL, TI, tau, TN = (key[i] if i is not None else v for i, v in self._take)
            cost = self.cache[key] = self._flight.cost(self._cost, Kp, TL, TI, tau, TN, self._step_s)
        return cost


def best_feasible_visited(objective, limits, pilot, box):
    """``(x, cost)`` of the lowest-cost point ``objective`` has simulated inside ``box`` that
    keeps every constraint of ``limits`` (:meth:`MarginConstraints.violation` is 0), or None.

    SLSQP linearises the margins at each iterate; where a new gain crossover appears the phase
    margin (the smallest over the crossovers) jumps by tens of degrees, the linearisation does
    not see it coming, and the iteration can end on the far side, infeasible, after passing
    feasible points of lower cost than any other box's end (side-step level 1: J 154.8 deg^2
    visited and feasible, against 253.8 at the best feasible end). The visited points cost no
    new simulation; their margins are analytic.
    """
    for x, cost in sorted(objective.cache.items(), key=lambda kv: (kv[1], kv[0])):
        if not (math.isfinite(cost) and all(lo <= v <= hi for v, (lo, hi) in zip(x, box))):
            continue
        # the margins first: most points fail them, and the closed-loop poles cost ten times more
        if min(limits.margin_values(list(x), pilot)[0], default=0.0) >= 0.0 and limits.violation(list(x), pilot) == 0.0:
            return [float(v) for v in x], float(cost)
    return None


def _snap(v, lo, hi, rel=1e-9):
    span = hi - lo
    if abs(v - lo) <= rel * span:
        return float(lo)
    if abs(hi - v) <= rel * span:
        return float(hi)
    return v


def preload_box():
    """Import what :func:`run_box` imports (SciPy's optimiser, threadpoolctl: about half a
    second), so that worker processes forked afterwards start with it."""
    import scipy.optimize  # noqa: F401
    import threadpoolctl  # noqa: F401


_BLAS = {}


def one_blas_thread():
    """A context in which BLAS runs on one thread (threadpoolctl).

    BLAS picks different kernels for different thread counts, and the last bits of SLSQP's
    steps with them: one thread everywhere makes a box's outcome independent of where it runs.
    The libraries are looked up once per process (``threadpool_limits`` looks them up on
    every call, 2 ms a box), after SciPy's optimiser has loaded its own.
    """
    controller = _BLAS.get(os.getpid())
    if controller is None:
        import scipy.optimize  # noqa: F401 - its BLAS is loaded before the libraries are listed
        from threadpoolctl import ThreadpoolController

        controller = _BLAS[os.getpid()] = ThreadpoolController()
    return controller.limit(limits=1, user_api="blas")


def run_box(plant, reference, measured, options, index, box):
    """SLSQP in one box, started at its centre; returns a :class:`BoxOutcome` (never raises
    for a failing simulation: the box is marked failed with the reason)."""
    with one_blas_thread():
        return _run_box(plant, reference, measured, options, index, box)


def _run_box(plant, reference, measured, options, index, box):
    from scipy.optimize import minimize

    objective = Objective(plant, reference, measured, options)
    start = box_centre(box)
    limits = options.constraints
    extra = {}
    # SLSQP's own forward differences, made without scipy's per-call set-up (cosim.fit.fdiff)
    differences = ForwardDifferences(box, options.fd_step)
    if limits is not None:
        # the margins are analytic in (Kp, TL, TI) (no simulation): scaled to tens of degrees
        def margins(x):
            return np.array(limits.values(x, options.pilot, limits.aim_deg)) / 10.0

        extra["constraints"] = [{"type": "ineq", "fun": margins, "jac": lambda x: differences.jacobian(margins, x)}]
    try:
        scale = objective(start)
        if limits is not None:
            best = limits.box_best_slack(box, options.pilot)
            if best < SCREEN_SLACK:
                message = (f"{INFEASIBLE}: no pilot on a {SCREEN_POINTS}^3 grid of this box comes within "
                           f"{-SCREEN_SLACK:g} deg/dB of the margins (the closest misses by {-best:.3g}); SLSQP not run")
                return BoxOutcome(index, [list(b) for b in box], start, list(start), scale, False, message,
                                  objective.simulations)
        scale = scale if scale > 0 else 1.0

        def scaled(x):
            return objective(x) / scale

        res = minimize(
            scaled,
            np.array(start),
            method="SLSQP",
            jac=lambda x: differences.gradient(scaled, x),
            bounds=box,
            options={"ftol": options.ftol, "maxiter": options.maxiter, "eps": options.fd_step},
            **extra,
        )
        end = [float(min(max(v, lo), hi)) for v, (lo, hi) in zip(res.x, box)]
        cost = objective(end)
        # SLSQP stops a rounding error short of an active bound; on the bound itself the cost
        # is the bound's, so that a corner optimum is reported exactly (and never above it)
        snapped = [_snap(v, lo, hi) for v, (lo, hi) in zip(end, box)]
        if snapped != end and objective(snapped) <= cost and (limits is None
                                                              or limits.violation(snapped, options.pilot) == 0.0):
            end, cost = snapped, objective(snapped)
        message, success = str(res.message), bool(res.success)
        if limits is not None and limits.violation(end, options.pilot) > 0.0:
            kept = best_feasible_visited(objective, limits, options.pilot, box)
            if kept is not None:
                # SLSQP stepped over a jump of the phase margin (a new gain crossover) and
                # could not come back: the box's answer is the best pilot it found that keeps them
                return BoxOutcome(index, [list(b) for b in box], start, kept[0], kept[1], False,
                                  f"{message}; its end missed the margins: the best point it visited that keeps "
                                  f"them", objective.simulations)
            short = max(0.0, -min(limits.values(end, options.pilot), default=0.0))
            if short > 0.0:
                message = f"{INFEASIBLE}: a margin falls {short:.3g} deg/dB short ({message})"
            else:
                worst = limits.violation(end, options.pilot) * STABILITY_UNIT_1_PER_S
                message = (f"{INFEASIBLE}: the pilot loop keeps the margins but has a pole at a real part of "
                           f"{worst:+.3g} 1/s ({message})")
            success = False
        return BoxOutcome(index, [list(b) for b in box], start, end, cost, success, message, objective.simulations)
    except CosimError as exc:
        return BoxOutcome.failed(index, box, f"failed: {exc}", objective.simulations)
