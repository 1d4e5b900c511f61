"""The lockstep co-simulation master: pilot and plant FMU, one communication step at a time.

At each communication point ``t_k = t_0 + k h`` (design section 1) the master reads the plant
output ``y_k``, forms the error ``e_k = r(t_k) - y_k``, steps the pilot to get its output
``eta_k``, sets it as the plant input, held over the step, and calls ``doStep(t_k, h)``.

The run covers the reference's span ``t_m`` on a uniform grid of ``N = round(t_m / h)`` steps
from the reference's first time ``t_0``, which is also the FMU's start time (``startTime`` of
its initialisation); the reference is interpolated onto that grid (:func:`grid_notice` says when
``h`` does not divide ``t_m``). Everything is in radians, except the response of a plant whose
output is not an angle (``output_unit``), which is in the FMU's unit.

Example
-------
>>> from cosim.plant import Plant                    # doctest: +SKIP
>>> from cosim.reference import builtin
>>> with Plant("fmus/heli_pitch.fmu") as plant:
...     hist = simulate(plant, builtin(), Kp=0.2, TL_s=0.35, TI_s=0.5)
>>> hist.response_rad.shape == hist.time_s.shape
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.errors import CosimError
from cosim.pilot import PrecisionPilot
from cosim.protocol import RUNAWAY_RAD, LoopRun, bad_output
from cosim.settings import PilotSettings
from cosim.units import DEG_PER_RAD
from cosim import watchdog

_PILOT = PilotSettings()

__all__ = ["History", "Course", "simulate", "Flight", "resolve_engine", "grid", "grid_notice", "cost", "cost_weights",
           "cost_on", "TrackingCost", "vaf", "RUNAWAY_RAD"]


@dataclass(frozen=True)
class History:
    """One closed-loop run; all arrays have one entry per communication point (rad, s).

    ``output_unit`` is ``""`` for an attitude; for a plant whose output is not an angle it is
    the FMU's unit, and reference and response are in that unit instead of radians.
    """

    time_s: np.ndarray
    reference_rad: np.ndarray
    response_rad: np.ndarray
    pilot_output_rad: np.ndarray
    output_unit: str = ""

    def to_frame(self):
        """A DataFrame with columns time, reference, response, pilot_output (angles in deg);
        with a non-angle output, ``reference [UNIT]`` and ``response [UNIT]`` as the FMU gives
        them and ``pilot_output [FMU input unit]``."""
        import pandas as pd  # here: a simulation needs no pandas, only its files do

        if self.output_unit:
            u = self.output_unit
            return pd.DataFrame({"time": self.time_s, f"reference [{u}]": self.reference_rad,
                                 f"response [{u}]": self.response_rad,
                                 "pilot_output [FMU input unit]": self.pilot_output_rad})
        deg = DEG_PER_RAD
        return pd.DataFrame(
            {
                "time": self.time_s,
                "reference": self.reference_rad * deg,
                "response": self.response_rad * deg,
                "pilot_output": self.pilot_output_rad * deg,
            }
        )


def grid(reference, step_s):
    """The communication points for a reference: ``t_0 + k h`` for ``k = 0..N`` (s)."""
    if not (step_s > 0 and math.isfinite(step_s)):
        raise CosimError(f"communication step must be a positive number of seconds, got {step_s!r}")
    n = int(round(reference.duration_s / step_s))
    if n < 2:
        raise CosimError(
            f"reference lasts {reference.duration_s:g} s, less than two communication steps of {step_s:g} s"
        )
    return reference.time_s[0] + step_s * np.arange(n + 1)


def grid_notice(reference, step_s):
    """A one-line notice when ``step_s`` does not divide the reference's span (the run then
    ends on the nearest whole step, before or after the reference's last time); ``""`` when it
    does."""
    t = grid(reference, step_s)
    end, last = float(t[-1]), float(reference.time_s[-1])
    if abs(end - last) <= 1e-9 * max(1.0, abs(last)):
        return ""
    how = "past" if end > last else "short of"
    return (f"the step {step_s:g} s does not divide the reference's {reference.duration_s:g} s: the run has "
            f"{t.size - 1} steps and ends at {end:.6g} s, {abs(end - last):.3g} s {how} the reference's end "
            f"({last:.6g} s)")


def cost(time_s, target_rad, response_rad):
    """Design section 2: ``J = int_0^1 (r - y)^2 dt*``, ``t* = t / t_m``, angles in degrees.

    Trapezoidal rule over the communication points; ``t_m`` is the span of ``time_s``.
    """
    return cost_on(cost_weights(time_s), target_rad, response_rad)


def cost_weights(time_s):
    """The steps ``dt*`` of the normalised time ``t* = (t - t_0) / t_m`` between the points of
    ``time_s``: what :func:`cost` computes of the time alone, for :func:`cost_on`."""
    t = np.asarray(time_s, dtype=float)
    t_star = (t - t[0]) / (t[-1] - t[0])
    return np.diff(t_star)


def cost_on(weights, target_rad, response_rad):
    """:func:`cost` with the time's part already made (``weights`` of :func:`cost_weights`): the
    same operations, so the same value to the last bit; a fit computes the weights once."""
    err_deg = np.degrees(np.asarray(target_rad) - np.asarray(response_rad))
    sq = err_deg * err_deg
    return float(np.sum(0.5 * (sq[1:] + sq[:-1]) * weights))


class TrackingCost:
    """:func:`cost_on` of many responses against one target on one grid, in one compiled pass
    (:func:`cosim.compiled_cost.tracking_cost`: cost_on's operations on the same numbers in the
    same order, numpy's pairwise sum included, so the same value to the last bit; a fit scores
    tens of thousands of responses, and cost_on's six numpy passes cost five times more).

    Parameters
    ----------
    weights : numpy.ndarray
        :func:`cost_weights` of the grid.
    target_rad : numpy.ndarray
        The target at the grid's points (rad).
    """

    def __init__(self, weights, target_rad):
        self.weights = np.asarray(weights)
        self.target_rad = np.asarray(target_rad)
        n = self.target_rad.size
        # the compiled pass takes contiguous float64 arrays (what a fit has); others go to cost_on
        self._fast = (n >= 2 and _contiguous64(self.target_rad) and _contiguous64(self.weights)
                      and self.target_rad.ndim == 1 and self.weights.shape == (n - 1,))
        self._trap = np.empty(max(n - 1, 0))
        self._kernel = None
        if self._fast:
            from cosim.compiled_cost import tracking_cost  # numba: on first use, not with cosim.master

            self._kernel = tracking_cost

    def __call__(self, response_rad):
        """The cost of ``response_rad`` (deg^2), as ``cost_on(weights, target_rad, response_rad)``."""
        response = np.asarray(response_rad)
        if not (self._fast and _contiguous64(response) and response.shape == self.target_rad.shape):
            return cost_on(self.weights, self.target_rad, response)  # other types: cost_on's own promotion
        return float(self._kernel(self.weights, self.target_rad, response, self._trap))


def _contiguous64(a):
    return a.dtype == np.float64 and a.flags.c_contiguous


@dataclass(frozen=True)
class Course:
    """What every simulation of one reference at one step flies: the communication points
    (:func:`grid`, s) and the reference there (rad). Made once by a caller that runs many
    (:class:`cosim.fit.objective.Objective`) and given to :func:`simulate`."""

    time_s: np.ndarray
    reference_rad: np.ndarray

    @classmethod
    def of(cls, reference, step_s):
        t = grid(reference, step_s)
        return cls(t, reference.sample(t))


def vaf(target_rad, response_rad):
    """Variance accounted for, percent: ``100 (1 - var(r - y) / var(r))``."""
    r = np.asarray(target_rad, dtype=float)
    v = np.var(r)
    if v == 0:
        return float("nan")
    return float(100.0 * (1.0 - np.var(r - np.asarray(response_rad)) / v))


def simulate(plant, reference, Kp, TL_s, TI_s, tau_s=_PILOT.tau_s, TN_s=_PILOT.TN_s, step_s=_PILOT.step_s,
             engine="auto", course=None):
    """Fly the closed loop once from rest; returns a :class:`History`.

    Parameters
    ----------
    plant : cosim.protocol.SteppedPlant
        An opened plant (reset here, before the run): :class:`cosim.plant.Plant`,
        :class:`cosim.libcosim.LibcosimPlant`, ...; the compiled engine needs a
        :class:`cosim.protocol.NativePlant`.
    reference : cosim.reference.Reference
        The command (rad).
    Kp, TL_s, TI_s, tau_s, TN_s : float
        Pilot parameters (see :class:`cosim.pilot.PrecisionPilot`).
    step_s : float
        Communication step ``h`` (s).
    engine : {"fmpy", "compiled", "auto"}
        The plain fmpy loop, the compiled loop of :mod:`cosim.compiled` (same history), or
        the compiled one where the FMU allows it (see :func:`resolve_engine`).
    course : Course, optional
        ``Course.of(reference, step_s)`` made once by the caller (the same arrays, not copied:
        the history shares them); made here without it.

    Raises
    ------
    cosim.protocol.FMUError
        When the FMU fails, or returns NaN or infinity, or the loop runs away.
    """
    if course is None:
        course = Course.of(reference, step_s)
    return Flight(plant, course, engine).fly(Kp, TL_s, TI_s, tau_s, TN_s, step_s)


class Flight:
    """:func:`simulate` on one plant and one :class:`Course` for many pilots: what does not
    change between the runs (the engine, the plant's drive check and output unit) looked up
    once, on the first run (a fit flies tens of thousands; :func:`resolve_engine` alone costs
    a microsecond a run).

    Parameters
    ----------
    plant : cosim.protocol.SteppedPlant
        An opened plant (see :func:`simulate`).
    course : Course
        The grid and the reference every run flies (shared with the histories, not copied).
    engine : {"fmpy", "compiled", "auto"}
        As for :func:`simulate`; resolved on the first :meth:`fly`, so that an engine the plant
        cannot run raises there, as :func:`simulate` does, and again on each later call.
    """

    def __init__(self, plant, course, engine="auto"):
        self.plant = plant
        self.course = course
        self.engine = engine
        self._resolved = None
        self._fast = None  # (tracking cost, its LoopCost or None), on the first cost()

    def fly(self, Kp, TL_s, TI_s, tau_s, TN_s, step_s):
        """One closed-loop run from rest with these pilot parameters (see :func:`simulate`);
        a :class:`History`.

        Raises
        ------
        cosim.protocol.FMUError
            When the FMU fails, or returns NaN or infinity, or the loop runs away.
        """
        plant = self.plant
        engine, check, unit = self._resolved or self._resolve()
        t, r = self.course.time_s, self.course.reference_rad
        if check is not None:
            check(t[0], t[-1])
        # the board tells a watching parent (cosim.watchdog) that a simulation runs, and where
        with watchdog.simulation() as board:
            plant.reset(t[0])
            if engine == "compiled":
                run = plant.compiled_loop().run(t, r, Kp, TL_s, TI_s, tau_s, TN_s, step_s, board=board)
            else:
                run = _run_fmpy(plant, r, t, Kp, TL_s, TI_s, tau_s, TN_s, step_s, board)
        return History(t, r, run.response_rad, run.pilot_output_rad, unit)

    def _resolve(self):
        plant = self.plant
        engine, _ = resolve_engine(plant, self.engine)
        self._resolved = (engine, getattr(plant, "check_drives", None), getattr(plant, "output_unit", ""))
        return self._resolved

    def cost(self, tracking, Kp, TL_s, TI_s, tau_s, TN_s, step_s):
        """``tracking(self.fly(Kp, ...).response_rad)``, the same number: on the compiled engine
        one compiled call starts, flies and scores the run where the plant allows it
        (:class:`cosim.compiled_run.LoopCost`; a fit's run costs a third less CPU).

        Parameters
        ----------
        tracking : TrackingCost
            The cost of a response; the same object on every call.
        """
        fast = self._fast
        if fast is None or fast[0] is not tracking:
            fast = self._fast = (tracking, self._loop_cost(tracking))
        if fast[1] is not None:
            return fast[1](Kp, TL_s, TI_s, tau_s, TN_s, step_s)
        return tracking(self.fly(Kp, TL_s, TI_s, tau_s, TN_s, step_s).response_rad)

    def _loop_cost(self, tracking):
        if (self._resolved or self._resolve())[0] != "compiled" or not isinstance(tracking, TrackingCost):
            return None
        from cosim.compiled_run import LoopCost

        return LoopCost(self.plant, self.course, tracking) if LoopCost.usable(self.plant, self.course, tracking) \
            else None


def resolve_engine(plant, engine):
    """``(engine, notice)``: "auto" becomes "compiled" where :func:`cosim.compiled.can_compile`
    allows it and "fmpy" otherwise (with a one-line notice saying why)."""
    if engine not in ("auto", "fmpy", "compiled"):
        raise CosimError(f"engine must be auto, fmpy or compiled, got {engine!r}")
    if engine == "fmpy":
        return "fmpy", ""
    from cosim.compiled import can_compile

    ok, reason = can_compile(plant)
    if ok:
        return "compiled", ""
    if engine == "compiled":
        raise CosimError(f"the compiled engine cannot run this FMU: {reason}")
    return "fmpy", reason


def _run_fmpy(plant, r, t, Kp, TL_s, TI_s, tau_s, TN_s, step_s, board):
    """The plain Python loop over the plant protocol's calls; a :class:`cosim.protocol.LoopRun`."""
    n = t.size
    pilot = PrecisionPilot(Kp, TL_s, TI_s, tau_s=tau_s, TN_s=TN_s, step_s=step_s)
    y = np.empty(n)
    u = np.empty(n)
    get, put, step = plant.get_output, plant.set_input, plant.do_step
    for k in range(n):
        yk = get()
        if not (abs(yk) < RUNAWAY_RAD):
            raise bad_output(plant.path, yk, t[k])
        uk = pilot.step(r[k] - yk)
        y[k] = yk
        u[k] = uk
        if k < n - 1:
            put(uk)
            board[watchdog.T_S] = t[k]
            board[watchdog.STEP] = k + 1
            step(t[k], step_s)
    return LoopRun(y, u)
