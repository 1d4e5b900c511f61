"""The compiled lockstep loop: pilot and FMU calls in one numba-compiled function.

fmpy's high-level ``setReal`` + ``doStep`` + ``getReal`` cost a few microseconds per step in
Python; the same three C calls from compiled code cost well under a tenth of a microsecond
(design section 7). This engine keeps fmpy for everything but the loop: the FMU is loaded,
instantiated and initialised by :class:`cosim.plant.Plant` exactly as before, and only the
per-step calls (``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` or the FMI 3 equivalents) go
straight from the compiled loop to the FMU's own functions.

The compiled pilot repeats :meth:`cosim.pilot.PrecisionPilot.step` operation for operation,
so the two engines give the same history (to rounding; a test checks 1e-12).

FMUs that run Python inside (pythonfmu) gain nothing from this and take the fmpy loop.

:class:`CompiledLoop` is a :class:`cosim.protocol.SteppedPlant` itself (stepping goes to its
plant), and :meth:`CompiledLoop.run` flies the whole closed loop: it returns a
:class:`cosim.protocol.LoopRun` or raises :class:`cosim.protocol.FMUError` with the same
one-line messages as the plant's own calls. One loop body serves FMI 2 and FMI 3: the calls
whose arguments differ go through ``fmi_transfer`` and ``fmi_step``, resolved when numba
compiles the loop; the loop's compiled pieces live in :mod:`cosim.lockstep`.
"""

from __future__ import annotations

import ctypes

import numpy as np

from cosim.errors import CosimError
from cosim.lockstep import DONE, fmi_step, fmi_transfer, lockstep, loop_failure, pilot_step
from cosim.pilot import loop_coefficients
from cosim.protocol import LoopRun

__all__ = ["can_compile", "CompiledLoop", "ENGINES", "loop_kind", "preload", "pilot_step", "fmi_transfer", "fmi_step",
           "lockstep", "loop_failure", "DONE"]

ENGINES = ("auto", "fmpy", "compiled")

# Pointers travel as integers (same register class on every 64-bit ABI we build for), so that
# one compiled loop serves every FMU: the function pointers are arguments, not constants.
_P = ctypes.c_size_t
_FMI2_SET = ctypes.CFUNCTYPE(ctypes.c_int, _P, _P, _P, _P)
_FMI2_GET = _FMI2_SET
_FMI2_STEP = ctypes.CFUNCTYPE(ctypes.c_int, _P, ctypes.c_double, ctypes.c_double, ctypes.c_int)
_FMI3_SET = ctypes.CFUNCTYPE(ctypes.c_int, _P, _P, _P, _P, _P)
_FMI3_GET = _FMI3_SET
_FMI3_STEP = ctypes.CFUNCTYPE(ctypes.c_int, _P, ctypes.c_double, ctypes.c_double, _P, _P, _P, _P, _P)

_PYTHON_TOOLS = ("pythonfmu",)
_loop = lockstep  # the compiled loop (cosim.lockstep)


def can_compile(plant):
    """``(ok, reason)``: whether the compiled loop can drive this plant (a
    :class:`cosim.protocol.NativePlant` whose FMU is native code on a 64-bit platform)."""
    # a NativePlant is known by its compiled_loop(); isinstance() on a runtime protocol costs
    # tens of microseconds, and this runs before every simulation
    if not callable(getattr(plant, "compiled_loop", None)):
        return False, f"{plant.path} is not stepped through fmpy's FMI calls; using the fmpy loop"
    tool = plant.generation_tool.lower()
    if any(t in tool for t in _PYTHON_TOOLS):
        return False, f"{plant.path} runs Python inside ({plant.generation_tool}); using the fmpy loop"
    if ctypes.sizeof(ctypes.c_void_p) != 8:
        return False, "the compiled loop needs a 64-bit platform; using the fmpy loop"
    return True, ""


def loop_kind(plant):
    """What :func:`preload` needs to know of a plant to ready its loop: ``(fmi_major,
    input_type, output_type, driven)``; plain values, so a probe in a worker can send it back."""
    return (int(plant.fmi_major), _fmi3_float(plant.input_element.type), _fmi3_float(plant.output_element.type),
            bool(plant.drives))


def _fmi_ok(*_):
    return 0


def preload(fmi_major=2, input_type="Float64", output_type="Float64", driven=False):
    """Ready the compiled loop for a kind of plant (see :func:`loop_kind`) in this process.

    numba compiles a function (or loads it from its cache, a few tenths of a second) on the
    first call with each set of argument types. Called before worker processes are forked,
    every worker starts with the loop ready instead of loading it each. The loop is called
    with no steps, so no FMU is touched; its function pointers are Python callbacks of the
    FMI signatures that answer OK, were they ever called.
    """
    set_p, step_p, get_p = (_FMI2_SET, _FMI2_STEP, _FMI2_GET) if fmi_major == 2 else (_FMI3_SET, _FMI3_STEP, _FMI3_GET)
    null = [proto(_fmi_ok) for proto in (set_p, step_p, get_p)]
    vin, vout = np.zeros(1, dtype=_dtype(input_type)), np.zeros(1, dtype=_dtype(output_type))
    flags, last = np.zeros(8, dtype=np.uint8), np.zeros(1)
    fmi3 = None if fmi_major == 2 else (flags, flags.ctypes.data, last.ctypes.data)
    drives = None
    if driven:
        setter = null[0]
        drives = (setter, 0, 0, 0, setter, 0, 0, 0)
    empty = np.zeros(0)
    coef = np.zeros(1)
    _loop(*null, 0, 0, 0, 0, 0, vin, vout, 1, 0, 1, 0, empty, empty, 0.01, coef, coef, coef, 0, 1.0, 1.0,
          np.zeros(0), np.zeros(0), fmi3, drives, np.zeros(3), 0.0, 0.0)
    from cosim.compiled_cost import tracking_cost
    from cosim.compiled_margins import margin_scan
    from cosim.compiled_run import preload as preload_run

    if fmi_major == 2 and not driven:
        preload_run()  # a fit's runs (cosim.compiled_run.fly_cost)

    # the fit's cost (cosim.master.TrackingCost) and its margins' scans (cosim.margins)
    tracking_cost(coef, np.zeros(2), np.zeros(2), coef)
    margin_scan(np.zeros(2), np.zeros(2))


def _fmi3_float(type_name):
    return "Float32" if type_name == "Float32" else "Float64"


def _dtype(type_name):
    return np.float32 if type_name == "Float32" else np.float64


class CompiledLoop:
    """The lockstep loop of :func:`cosim.master.simulate`, compiled, bound to one opened plant.

    Get one from :meth:`cosim.plant.Plant.compiled_loop`, which keeps it for as long as the
    FMU's library stays loaded.

    Parameters
    ----------
    plant : cosim.protocol.NativePlant
        An opened plant whose FMU is native code (see :func:`can_compile`).
    """

    def __init__(self, plant):
        ok, reason = can_compile(plant)
        if not ok:
            raise CosimError(reason)
        self.plant = plant
        dll = plant.fmu.dll
        self._dll = dll
        inp, out = plant.input_element, plant.output_element
        if plant.fmi_major == 2:
            names = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")
            protos = (_FMI2_SET, _FMI2_STEP, _FMI2_GET)
        else:
            names = (f"fmi3Set{_fmi3_float(inp.type)}", "fmi3DoStep", f"fmi3Get{_fmi3_float(out.type)}")
            protos = (_FMI3_SET, _FMI3_STEP, _FMI3_GET)
        self._set, self._step, self._get = (proto((name, dll)) for name, proto in zip(names, protos))
        vr_in, vr_out = plant.value_references
        self._vr_in = np.array([vr_in], dtype=np.uint32)
        self._vr_out = np.array([vr_out], dtype=np.uint32)
        self._vin = np.array(plant.input_values, dtype=_dtype(inp.type))
        self._vout = np.zeros(out.size, dtype=_dtype(out.type))
        self._off_in, self._off_out = inp.offset or 0, out.offset or 0
        self._flags = np.zeros(8, dtype=np.uint8)  # three fmi3Boolean (C bool) outputs
        self._last = np.zeros(1)
        self._board = np.zeros(3)  # written by the loop when no watchdog board is given
        self._in_scale = plant.sign / plant.input_factor
        self._out_scale = plant.output_factor
        self._drive_setters = None
        # what every run passes that does not change: the arrays' addresses (they live as long
        # as this object) and the FMI 3 flags
        self._addresses = (self._vr_in.ctypes.data, self._vr_out.ctypes.data, self._vin.ctypes.data,
                           self._vout.ctypes.data)
        self._fmi3 = None if plant.fmi_major == 2 else (self._flags, self._flags.ctypes.data, self._last.ctypes.data)

    def _drive_calls(self):
        """The Float64 (FMI 2 Real) and Float32 setters for driven inputs, made once: a new
        ctypes function object per run would cost numba a dispatch lookup every run."""
        if self._drive_setters is None:
            if self.plant.fmi_major == 2:
                real = _FMI2_SET(("fmi2SetReal", self._dll))
                self._drive_setters = (real, real)  # FMI 2 has no Float32: never called
            else:
                self._drive_setters = (_FMI3_SET(("fmi3SetFloat64", self._dll)),
                                       _FMI3_SET(("fmi3SetFloat32", self._dll)))
        return self._drive_setters

    def _drives(self, time_s):
        """The driven inputs' tables for the loop: ``(set, vrs, values, count)`` for Float64
        (FMI 2 Real) and for Float32 drives, each a C-contiguous ``(points, drives)`` array;
        None without driven inputs."""
        if not self.plant.drives:
            return None
        set64, set32 = self._drive_calls()
        table = self.plant.drive_table(time_s)
        out, keep = [], []
        for call, kind in ((set64, "64"), (set32, "32")):
            rows = [(vr, vals) for vr, typ, vals in table if (typ == "Float32") == (kind == "32")]
            dtype = np.float32 if kind == "32" else np.float64
            vrs = np.array([vr for vr, _ in rows] or [0], dtype=np.uint32)
            vals = np.ascontiguousarray(np.array([v for _, v in rows], dtype=dtype).T if rows
                                        else np.zeros((1, 1), dtype=dtype))
            keep += [vrs, vals]
            out += [call, vrs.ctypes.data, vals.ctypes.data, len(rows)]
        self._keep_run = keep  # the loop reads through raw pointers: keep the arrays alive
        return tuple(out)

    # -- the plant protocol: one step at a time, through the plant --------------------------
    @property
    def path(self):
        return self.plant.path

    @property
    def spec(self):
        return self.plant.spec

    @property
    def output_unit(self):
        return self.plant.output_unit

    @property
    def drives(self):
        return self.plant.drives

    def check_drives(self, t_first, t_last):
        self.plant.check_drives(t_first, t_last)

    def reset(self, start_time=0.0):
        self.plant.reset(start_time)

    def set_input(self, value_rad):
        self.plant.set_input(value_rad)

    def do_step(self, t_s, h_s):
        self.plant.do_step(t_s, h_s)

    def get_output(self):
        return self.plant.get_output()

    def close(self):
        self.plant.close()

    # -- the whole loop --------------------------------------------------------------------
    def run(self, time_s, r_rad, Kp, TL_s, TI_s, tau_s, TN_s, step_s, board=None):
        """Fly the closed loop from the plant's current (freshly reset) state.

        Parameters
        ----------
        time_s : numpy.ndarray
            The communication points ``t_0 + k h`` (s): the FMU's times (``doStep(t_k, h)``),
            the driven inputs' sample points, and quoted in error messages.
        r_rad : numpy.ndarray
            The reference at those points (rad).
        Kp, TL_s, TI_s, tau_s, TN_s : float
            Pilot parameters (see :class:`cosim.pilot.PrecisionPilot`).
        step_s : float
            Communication step ``h`` (s).

        Returns
        -------
        cosim.protocol.LoopRun

        Raises
        ------
        cosim.protocol.FMUError
            When an FMU call fails (the plant is told, so its next reset starts afresh), the
            output is NaN, infinite or runs away, or the FMU asks to terminate.
        """
        a, b_old, b_new, m = loop_coefficients(Kp, TL_s, TI_s, tau_s=tau_s, TN_s=TN_s, step_s=step_s)
        r = np.ascontiguousarray(r_rad, dtype=float)
        y = np.zeros(r.size)
        u = np.zeros(r.size)
        comp = self.plant.fmu.component
        comp = comp.value if hasattr(comp, "value") else comp
        t = np.ascontiguousarray(time_s, dtype=float)
        drives = self._drives(t)
        # a plant run about its trim (cosim.operating) says so; others run about zero
        in_base, out_base = getattr(self.plant, "operating_point", (0.0, 0.0))
        code, k, status = _loop(self._set, self._step, self._get, comp, *self._addresses, self._vin, self._vout,
                                self._vin.size, self._off_in, self._vout.size, self._off_out, t, r,
                                float(step_s), a, b_old, b_new, int(m), float(self._in_scale), float(self._out_scale),
                                y, u, self._fmi3, drives, self._board if board is None else board, float(in_base),
                                float(out_base))
        if code != DONE:
            raise loop_failure(self.plant, code, k, status, t, y)
        return LoopRun(y, u)
