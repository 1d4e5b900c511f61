"""The compiled lockstep loop itself (numba): pilot step, FMI calls and the loop of
:class:`cosim.compiled.CompiledLoop` (whose module docstring tells the design), and the
error of a loop that ended short (:func:`loop_failure`).

Kept apart from :mod:`cosim.compiled` so that :mod:`cosim.compiled_run`, which calls the
same loop from its own compiled function, and :mod:`cosim.compiled` (which readies both) do
not import each other. An FMI function is a ctypes function object or, for FMI 2, an integer
address (:mod:`cosim.fmi_address`); numba picks the call when it compiles the loop.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import overload

from cosim.fmi_address import fmi_call
from cosim.protocol import RUNAWAY_RAD, FMUError, bad_output

__all__ = ["lockstep", "loop_failure", "pilot_step", "fmi_transfer", "fmi_step", "DONE", "GET", "BAD_OUTPUT",
           "TERMINATED", "SET", "STEP"]


@numba.njit(cache=True, nogil=True, inline="always")
def _pilot_step(buf, head, m, x, a, bo, bn, error):
    """:meth:`cosim.pilot.PrecisionPilot.step`, operation for operation; returns
    ``(new head, output)`` and updates the two states in ``x``."""
    nbuf = m + 2
    head = (head + 1) % nbuf
    buf[head] = error
    e_new = buf[(head - m) % nbuf]
    e_old = buf[(head - m - 1) % nbuf]
    x1, x2 = x[0], x[1]
    x[0] = a[0] * x1 + a[1] * x2 + bo[0] * e_old + bn[0] * e_new
    x[1] = a[2] * x1 + a[3] * x2 + bo[1] * e_old + bn[1] * e_new
    return head, x1


def _transfer(call, comp, vr, nvr, values, nvalues, fmi3):
    """``fmi2SetReal``/``fmi2GetReal(comp, vr, nvr, values)``, or their FMI 3 twins with the
    value count, e.g. ``fmi3SetFloat32(comp, vr, nvr, values, nvalues)`` (an array variable has
    more values than value references); the status.

    ``fmi3`` is None for an FMI 2 FMU. In compiled code the overload below picks the call when
    the loop is compiled for one FMI version (no branch at run time).
    """
    if fmi3 is None:
        return call(comp, vr, nvr, values)
    return call(comp, vr, nvr, values, nvalues)


@overload(_transfer, inline="always")
def _transfer_compiled(call, comp, vr, nvr, values, nvalues, fmi3):
    if isinstance(call, types.Integer):  # an FMI 2 function's address (cosim.fmi_address)
        return lambda call, comp, vr, nvr, values, nvalues, fmi3: fmi_call(call, (comp, vr, nvr, values))
    if isinstance(fmi3, types.NoneType):
        return lambda call, comp, vr, nvr, values, nvalues, fmi3: call(comp, vr, nvr, values)
    return lambda call, comp, vr, nvr, values, nvalues, fmi3: call(comp, vr, nvr, values, nvalues)


def _step(call, comp, t_s, h_s, fmi3):
    """``fmi2DoStep(comp, t, h, 1)`` or ``fmi3DoStep`` with its three flag outputs and last
    time; ``(status, terminated)``. For FMI 3 ``fmi3`` is ``(flags, flags pointer, last-time
    pointer)``; the second flag is ``terminateSimulation``."""
    if fmi3 is None:
        return call(comp, t_s, h_s, 1), False
    flags, ptr, last = fmi3
    return call(comp, t_s, h_s, 1, ptr, ptr + 1, ptr + 2, last), flags[1] != 0


@overload(_step, inline="always")
def _step_compiled(call, comp, t_s, h_s, fmi3):
    if isinstance(call, types.Integer):
        return lambda call, comp, t_s, h_s, fmi3: (fmi_call(call, (comp, t_s, h_s, np.int32(1))), False)
    if isinstance(fmi3, types.NoneType):
        return lambda call, comp, t_s, h_s, fmi3: (call(comp, t_s, h_s, 1), False)

    def fmi3_step(call, comp, t_s, h_s, fmi3):
        flags, ptr, last = fmi3
        return call(comp, t_s, h_s, 1, ptr, ptr + 1, ptr + 2, last), flags[1] != 0

    return fmi3_step


# the pilot step and the FMI calls, for the other compiled loop (cosim.fly_loop)
pilot_step, fmi_transfer, fmi_step = _pilot_step, _transfer, _step

# What the loop met: (DONE, n, 0); (GET, k, status), (SET, k, status), (STEP, k, status): that
# FMU call failed at step k; (BAD_OUTPUT, k, 0): a non-finite or runaway output at step k;
# (TERMINATED, k, 0): the FMU asked to terminate. CompiledLoop.run turns them into FMUError.
DONE, GET, BAD_OUTPUT, TERMINATED, SET, STEP = range(6)
_CALLS = {GET: "get output", SET: "set input", STEP: "doStep"}
_STATUS = {2: "discard", 3: "error", 4: "fatal"}


@numba.njit(cache=True, nogil=True, inline="always")
def _set_drives(drives, comp, k, fmi3):
    """Row ``k`` of each driven-input table, one call per type (Float64, Float32); the worst status."""
    set64, vr64, d64, n64, set32, vr32, d32, n32 = drives
    st = 0
    if n64 > 0:
        st = _transfer(set64, comp, vr64, n64, d64 + k * n64 * 8, n64, fmi3)
    if n32 > 0 and st <= 1:
        st = max(st, _transfer(set32, comp, vr32, n32, d32 + k * n32 * 4, n32, fmi3))
    return st


@numba.njit(cache=True, nogil=True)
def _loop(set_in, do_step, get_out, comp, vr_in, vr_out, val_in, val_out, vin, vout, n_in, off_in, n_out, off_out,
          t, r, h, a, bo, bn, m, in_scale, out_scale, y, u, fmi3, drives, board, in_base, out_base):
    n = r.shape[0]
    buf = np.zeros(m + 2)
    x = np.zeros(2)
    head = 0
    for k in range(n):
        st = _transfer(get_out, comp, vr_out, 1, val_out, n_out, fmi3)
        if st > 1:
            return GET, k, st
        # about an operating point (cosim.operating) when the bases are not zero
        yk = vout[off_out] * out_scale if out_base == 0.0 else (vout[off_out] - out_base) * out_scale
        y[k] = yk
        if not (abs(yk) < RUNAWAY_RAD):
            return BAD_OUTPUT, k, 0
        head, uk = _pilot_step(buf, head, m, x, a, bo, bn, r[k] - yk)
        u[k] = uk
        if k < n - 1:
            vin[off_in] = uk * in_scale if in_base == 0.0 else uk * in_scale + in_base
            st = _transfer(set_in, comp, vr_in, 1, val_in, n_in, fmi3)
            if st > 1:
                return SET, k, st
            # driven inputs (None when there are none: numba prunes the branch)
            if drives is not None:
                st = _set_drives(drives, comp, k, fmi3)
                if st > 1:
                    return SET, k, st
            board[1] = t[k]  # cosim.watchdog.T_S and STEP: where a hanging doStep is stuck
            board[2] = k + 1
            st, terminated = _step(do_step, comp, t[k], h, fmi3)
            if st > 1:
                return STEP, k, st
            if terminated:
                return TERMINATED, k, 0
    return DONE, n, 0


#: the loop, for :class:`cosim.compiled.CompiledLoop` and for a compiled caller that starts the
#: run itself (cosim.compiled_run)
lockstep = _loop


def loop_failure(plant, code, k, status, time_s, y):
    """The :class:`cosim.protocol.FMUError` of a loop that ended with ``(code, k, status)``
    short of DONE, the plant told of a failed FMU call (so that its next reset starts afresh)."""
    t = time_s
    if code in _CALLS:
        plant.mark_failed(status)
        label = _STATUS.get(status, f"status {status}")
        return FMUError(f"{plant.path}: {_CALLS[code]} at t = {t[k] - t[0]:g} s failed with status {status} "
                        f"({label}){plant.fmu_said()}")
    if code == BAD_OUTPUT:
        return bad_output(plant.path, y[k], t[k])
    return FMUError(f"{plant.path}: the FMU asked to terminate at t = {t[k] - t[0]:g} s")
