"""A fit's run in one compiled call: start the FMU, fly the closed loop, score the response.

A fit makes tens of thousands of closed-loop runs, and each went through five layers of
Python around the compiled loop (:mod:`cosim.compiled`): the plant's reset and
initialisation, five fmpy calls each through fmpy's wrappers, the loop's set-up, the flight's
and the cost's. :class:`LoopCost` does the run of :meth:`cosim.master.Flight.fly` and the
cost of :class:`cosim.master.TrackingCost` in one call of :func:`fly_cost`, which makes the
FMU calls of :meth:`cosim.plant.Plant.reset` itself, through the FMU's own functions, in the
same order with the same arguments, as fmpy makes them (FMI 2.0 sec. 2.1, 4.2.4)::

    fmi2Reset(c)                                      # after the first run
    fmi2SetReal(c, &vr, 1, &value)                   # each Real parameter
    fmi2SetupExperiment(c, fmi2False, 0.0, startTime, fmi2False, 0.0)
    fmi2EnterInitializationMode(c)
    fmi2SetReal(c, &vr, 1, &value)                   # each held input
    fmi2SetReal(c, &vr_input, 1, &start)              # the input's start value
    fmi2ExitInitializationMode(c)

then the loop (:func:`cosim.lockstep.lockstep`, the same compiled function) and the cost
(:func:`cosim.compiled_cost.tracking_cost`). A failing call ends as it does in fmpy's path: a
refused fmi2Reset makes a fresh instance (:meth:`cosim.plant.Plant.reset` with ``refused``),
another failing call raises the same one-line FMUError (fmpy's own words for the call,
:class:`fmpy.fmi1.FMICallException`) and marks the plant. The watchdog's board is kept as in
:meth:`cosim.master.Flight.fly`. Only an FMI 2 plant that writes Real parameters and holds only,
with no drives and no operating point, starts here (:meth:`cosim.plant.Plant.start_steps`); any other,
and a plant after a failure, is reset by the plant, and the call flies and scores it.
"""

from __future__ import annotations

import numba
import numpy as np
from fmpy.fmi1 import FMICallException

from cosim import watchdog
from cosim.lockstep import DONE, lockstep, loop_failure
from cosim.compiled_cost import tracking_cost
from cosim.fmi_address import address, fmi_call
from cosim.compiled_pilot import COEFFICIENTS, agrees, coefficients, numpy_gemv, ranges
from cosim.pilot import loop_coefficients

__all__ = ["LoopCost", "fly_cost", "preload"]

#: The FMI 2 functions of a run, in the order of :func:`fly_cost`'s ``calls``.
CALLS = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep", "fmi2Reset", "fmi2SetupExperiment",
         "fmi2EnterInitializationMode", "fmi2ExitInitializationMode")
_GET, _SET, _STEP, _RESET, _SETUP, _ENTER, _EXIT = range(len(CALLS))
#: How a run starts: the plant has started it (NOTHING), or the initialisation, or fmi2Reset first.
NOTHING, INITIALISE, RESET = 0, 1, 2
_MODES = {"initialise": INITIALISE, "reset": RESET}
#: The phases of a write (cosim.binding.Write.phase) in :meth:`LoopCost.writes`.
PARAMETER, HOLD = 0, 1
#: :func:`fly_cost`'s codes for a failed start, after the loop's own (cosim.compiled DONE ... STEP)
_FAILED = 100  # + the index of the call in CALLS
BAD_PILOT = 99


@numba.njit(cache=True, nogil=True, inline="always")
def _write(set_real, comp, writes, phase):
    """fmi2SetReal of each write of ``phase`` in turn (one value reference each, as fmpy's
    ``setReal([vr], [value])``); the first failing status, or 0."""
    vrs, values, phases = writes
    for i in range(phases.shape[0]):
        if phases[i] == phase:
            st = fmi_call(set_real, (comp, vrs.ctypes.data + 4 * i, 1, values.ctypes.data + 8 * i))
            if st > 1:
                return st
    return 0


@numba.njit(cache=True, nogil=True, inline="always")
def _start(calls, comp, mode, start_s, vr_in, val_in, writes):
    """The FMI 2 calls of :meth:`cosim.plant.Plant.reset` (its initialisation) for a plant that
    writes Real parameters and holds only, in fmpy's order with fmpy's arguments; ``(index of
    the failed call in CALLS or -1, its status)``."""
    if mode == RESET:
        st = fmi_call(calls[_RESET], (comp,))
        if st > 1:
            return _RESET, st
    st = _write(calls[_SET], comp, writes, PARAMETER)
    if st > 1:
        return _SET, st
    false = np.int32(0)
    st = fmi_call(calls[_SETUP], (comp, false, 0.0, start_s, false, 0.0))
    if st > 1:
        return _SETUP, st
    st = fmi_call(calls[_ENTER], (comp,))
    if st > 1:
        return _ENTER, st
    st = _write(calls[_SET], comp, writes, HOLD)
    if st > 1:
        return _SET, st
    st = fmi_call(calls[_SET], (comp, vr_in, 1, val_in))
    if st > 1:
        return _SET, st
    st = fmi_call(calls[_EXIT], (comp,))
    if st > 1:
        return _EXIT, st
    return -1, 0


@numba.njit(cache=True, nogil=True)
def fly_cost(calls, comp, mode, writes, vr_in, vr_out, val_in, val_out, vin, vout, n_in, off_in, n_out, off_out,
             in_start, t, r, Kp, TL_s, TI_s, tau_s, TN_s, h, lows, exclusive, highs, gemv, coef, in_scale, out_scale, y, u, board,
             weights, target, scratch):
    """The pilot's coefficients, then start (``mode``), fly and score one run; ``(code, k,
    status, cost)``.

    ``calls`` are the addresses of :data:`CALLS`, ``writes`` the plant's Real parameters and
    holds (:meth:`LoopCost.writes`); the coefficients' arguments are those of
    :func:`cosim.compiled_pilot.coefficients` (``coef`` its array), the loop's those of
    :func:`cosim.lockstep.lockstep`, the cost's those of
    :func:`cosim.compiled_cost.tracking_cost` (of ``y``). ``code`` is the loop's (DONE with
    the cost), :data:`BAD_PILOT` for a pilot parameter out of its range (nothing called), or
    ``100 + i`` when the start's call ``CALLS[i]`` returned ``status``.
    """
    m = coefficients(Kp, TL_s, TI_s, tau_s, TN_s, h, lows, exclusive, highs, gemv, coef)
    if m < 0:
        return BAD_PILOT, 0, 0, 0.0
    if mode != NOTHING:
        vin[off_in] = in_start
        failed, st = _start(calls, comp, mode, t[0], vr_in, val_in, writes)
        if failed >= 0:
            return _FAILED + failed, 0, st, 0.0
    code, k, st = lockstep(calls[_SET], calls[_STEP], calls[_GET], comp, vr_in, vr_out, val_in, val_out, vin, vout,
                           n_in, off_in, n_out, off_out, t, r, h, coef[0:4], coef[4:6], coef[6:8], m, in_scale,
                           out_scale, y, u, None, None, board, 0.0, 0.0)
    if code != DONE:
        return code, k, st, 0.0
    return code, k, st, tracking_cost(weights, target, y, scratch)


_RANGES = ranges()  # the pilot's range tests, as arrays (shared by every LoopCost: read only)
_AGREES = []  # whether cosim.compiled_pilot agrees with cosim.pilot here (once per process)


def preload():
    """Ready :func:`fly_cost` in this process (see :func:`cosim.compiled.preload`): a run of no
    steps that calls no FMU function."""
    if not _AGREES:
        _AGREES.append(agrees(numpy_gemv()))
    one, two, none = np.zeros(1), np.zeros(2), np.zeros(0)
    lows, exclusive, highs = ranges()
    # a pilot out of range (a negative Kp): the call ends before any FMU or BLAS call
    fly_cost(np.zeros(len(CALLS), dtype=np.uint64), 0, NOTHING, LoopCost.writes(()), 0, 0, 0, 0, one, one, 1, 0, 1, 0, 0.0, none, none,
             -1.0, 0.3, 0.5, 0.15, 0.1, 0.01, lows, exclusive, highs, 0, np.zeros(COEFFICIENTS), 1.0, 1.0, two, two,
             np.zeros(3), one, two, one)


def _contiguous64(a, n):
    return a.dtype == np.float64 and a.flags.c_contiguous and a.shape == (n,)


class LoopCost:
    """``tracking(flight.fly(...).response_rad)`` of a :class:`cosim.master.Flight` on the
    compiled engine, in one compiled call (:func:`fly_cost`).

    Parameters
    ----------
    plant : cosim.plant.Plant
        The flight's plant (see :meth:`usable`).
    course : cosim.master.Course
        The flight's grid and reference.
    tracking : cosim.master.TrackingCost
        The cost; its weights and target.
    """

    def __init__(self, plant, course, tracking):
        self.plant = plant
        self.time_s = np.ascontiguousarray(course.time_s, dtype=float)
        self.reference_rad = np.ascontiguousarray(course.reference_rad, dtype=float)
        self.weights, self.target_rad = tracking.weights, tracking.target_rad
        n = self.time_s.size
        self._y, self._u, self._scratch = np.zeros(n), np.zeros(n), np.empty(n - 1)
        inp, out = plant.input_element, plant.output_element
        self._vr_in = np.array([plant.value_references[0]], dtype=np.uint32)
        self._vr_out = np.array([plant.value_references[1]], dtype=np.uint32)
        self._vin = np.array(plant.input_values, dtype=np.float64)
        self._vout = np.zeros(out.size)
        self._off_in, self._off_out = inp.offset or 0, out.offset or 0
        self._in_start = float(self._vin[self._off_in])
        self._scales = (float(plant.sign / plant.input_factor), float(plant.output_factor))
        self._addresses = (self._vr_in.ctypes.data, self._vr_out.ctypes.data, self._vin.ctypes.data,
                           self._vout.ctypes.data)
        self._calls = self._loaded = None
        self._writes = self.writes(plant.binding.writes)
        self._ranges, self._gemv, self._coef = _RANGES, numpy_gemv(), np.zeros(COEFFICIENTS)

    @staticmethod
    def writes(writes):
        """``(value references, values, phases)`` of a plant's writes
        (:class:`cosim.binding.Write`, FMI 2 Real scalars: :meth:`cosim.plant.Plant.start_steps`)
        in their order, the phases :data:`PARAMETER` and :data:`HOLD`."""
        return (np.array([w.vr for w in writes], dtype=np.uint32),
                np.array([w.values[0] for w in writes], dtype=np.float64),
                np.array([PARAMETER if w.phase == "parameter" else HOLD for w in writes], dtype=np.int64))

    @staticmethod
    def usable(plant, course, tracking):
        """Whether this plant, course and cost can run here: an FMI 2 plant of
        :class:`cosim.plant.Plant`'s kind, Float64 in and out, no drives, contiguous float64
        arrays of the grid's length."""
        if not (callable(getattr(plant, "start_steps", None)) and callable(getattr(plant, "compiled_loop", None))):
            return False
        if plant.fmi_major != 2 or plant.drives or getattr(plant, "increments", None) is not None:
            return False
        if not _AGREES:
            _AGREES.append(agrees(numpy_gemv()))
        if not _AGREES[0]:
            return False  # numpy's @ is not the BLAS dgemv found: the pilot's coefficients stay Python's
        n = np.asarray(course.time_s).size
        return (n >= 2 and _contiguous64(np.asarray(tracking.weights), n - 1)
                and _contiguous64(np.asarray(tracking.target_rad), n))

    def _functions(self):
        """The addresses of :data:`CALLS` in the FMU's library as loaded now (a reload after
        Fatal makes a new compiled loop, and new addresses)."""
        loop = self.plant.compiled_loop()
        if loop is not self._loaded:
            dll = self.plant.fmu.dll
            self._calls = np.array([address(dll, name) for name in CALLS], dtype=np.uint64)
            self._loaded = loop
        return self._calls

    def __call__(self, Kp, TL_s, TI_s, tau_s, TN_s, step_s):
        """The cost of one run with these pilot parameters (deg^2), as
        ``tracking(Flight.fly(Kp, ...).response_rad)``.

        Raises
        ------
        cosim.protocol.FMUError
            As :meth:`cosim.master.Flight.fly`.
        cosim.errors.CosimError
            For a pilot parameter out of its range (after the plant's reset, as there).
        """
        plant, t = self.plant, self.time_s
        pilot = (float(Kp), float(TL_s), float(TI_s), float(tau_s), float(TN_s), float(step_s))
        with watchdog.simulation() as board:
            mode = _MODES.get(plant.start_steps(), NOTHING)
            if mode == NOTHING:
                plant.reset(t[0])
            code, k, status, cost = self._fly(mode, pilot, board)
            if code == BAD_PILOT:
                if mode != NOTHING:
                    plant.reset(t[0])  # the fmpy path's order: the reset, then the pilot's check
                loop_coefficients(Kp, TL_s, TI_s, tau_s=tau_s, TN_s=TN_s, step_s=step_s)  # raises CosimError
                raise AssertionError(f"the compiled range test refused a pilot loop_coefficients takes: {pilot}")
            if code == _FAILED + _RESET:
                plant.reset(t[0], refused=True)  # some FMUs do not support reset: a fresh instance
                code, k, status, cost = self._fly(NOTHING, pilot, board)
            elif code >= _FAILED:
                raise plant.start_failed(FMICallException(CALLS[code - _FAILED], status)) from None
            elif mode != NOTHING:
                plant.started()
        if code != DONE:
            raise loop_failure(plant, code, k, status, t, self._y)
        return cost

    def _fly(self, mode, pilot, board):
        calls = self._functions()
        comp = self.plant.fmu.component
        comp = comp.value if hasattr(comp, "value") else comp
        in_scale, out_scale = self._scales
        return fly_cost(calls, comp, mode, self._writes, *self._addresses, self._vin, self._vout, self._vin.size, self._off_in,
                        self._vout.size, self._off_out, self._in_start, self.time_s, self.reference_rad, *pilot,
                        *self._ranges, self._gemv, self._coef, in_scale, out_scale, self._y, self._u, board,
                        self.weights, self.target_rad, self._scratch)
