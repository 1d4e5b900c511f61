"""FMI functions called from compiled code by their address.

:mod:`cosim.compiled` hands the FMU's functions to numba as ctypes function objects; numba
unboxes each such argument through its generic path, about a microsecond a call, and a fit
makes tens of thousands of runs, each with seven FMI functions (the start of a run and its
loop). Here a function is a plain integer, its address in the FMU's library
(:func:`address`), and :func:`fmi_call` calls it with the C types of its arguments: an
``int64``/``uint64`` for every pointer, ``size_t`` and ``fmi2ValueReference*``, a
``float64`` for an ``fmi2Real``, an ``int32`` for an ``fmi2Boolean`` or ``int``; the
result is the ``int`` status (``fmi2Status``), as every FMI 2 function but instantiate returns.
"""

from __future__ import annotations

import ctypes

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["address", "fmi_call", "c_call"]


def address(dll, name):
    """The address (an int) of the function ``name`` in a loaded library (a ``ctypes.CDLL``)."""
    return ctypes.cast(getattr(dll, name), ctypes.c_void_p).value


def _typed(function, args):
    """Whether ``function`` is an integer address and ``args`` a tuple of integers and floats."""
    return (isinstance(function, types.Integer) and isinstance(args, types.BaseTuple)
            and all(isinstance(t, (types.Integer, types.Float)) for t in args.types))


def _call_at(context, builder, signature, llargs, returns):
    """The call of the C function at the address in ``llargs`` with the tuple's values, its
    LLVM type made from the tuple's numba types and ``returns``."""
    address_value, packed = llargs
    arg_types = signature.args[1].types
    values = cgutils.unpack_tuple(builder, packed, len(arg_types))
    fnty = ir.FunctionType(returns, [context.get_value_type(t) for t in arg_types])
    return builder.call(builder.inttoptr(address_value, fnty.as_pointer()), values)


@intrinsic
def fmi_call(typingctx, function, args):
    """``function(*args)`` in compiled code: ``function`` an integer address, ``args`` a tuple
    of integers and floats whose numba types are the C function's argument types (see the
    module); returns the ``int32`` status."""
    if not _typed(function, args):
        return None

    def codegen(context, builder, signature, llargs):
        return _call_at(context, builder, signature, llargs, ir.IntType(32))

    return types.int32(function, args), codegen


@intrinsic
def c_call(typingctx, function, args):
    """:func:`fmi_call` of a C function that returns nothing (``void``), e.g. a BLAS routine."""
    if not _typed(function, args):
        return None

    def codegen(context, builder, signature, llargs):
        _call_at(context, builder, signature, llargs, ir.VoidType())
        return context.get_dummy_value()

    return types.none(function, args), codegen
