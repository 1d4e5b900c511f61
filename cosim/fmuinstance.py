"""Instantiating an FMU with a logger that keeps its messages (fmpy's slave classes).

fmpy's default callbacks print the FMU's log on stdout; :func:`instantiate` hands the FMU a
logger that keeps them in a :class:`cosim.fmulog.FMULog` (the last few go into error
messages) instead, through fmpy's own callback types (FMI 2.0 sec. 2.1.5, FMI 3.0 sec. 2.3.1).
"""

from __future__ import annotations

import ctypes

__all__ = ["instantiate"]

_LABELS = ["ok", "warning", "discard", "error", "fatal", "pending"]


def instantiate(fmu, fmi_major, log):
    """``fmu.instantiate(...)`` (an fmpy ``FMU2Slave`` or ``FMU3Slave``) with a logger that adds
    ``[status] message`` to ``log``; returns the callbacks, to be kept alive as long as the
    instance."""
    def keep(status, message):
        label = _LABELS[status] if 0 <= status <= 5 else str(status)
        log.add(f"[{label}] {message}")

    if fmi_major == 2:
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        def logger(component, instance, status, category, message):
            keep(status, (message or b"").decode("utf-8", "replace"))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # the FMI 2 logger is variadic in C: fmpy's proxy formats the message first
        addLoggerProxy(ctypes.byref(cb))
        fmu.instantiate(callbacks=cb)
        return cb

    def log_message(env, status, category, message):
        keep(status, (message or b"").decode("utf-8", "replace"))

    fmu.instantiate(logMessage=log_message)
    return log_message
