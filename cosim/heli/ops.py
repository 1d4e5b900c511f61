"""The flight model's arithmetic backend: floats and numpy for runs, CasADi symbols for tracing.

The model's modules (model, rotor, airframe, trim) take their elementary functions, array
construction and branches from the module-level namespace :data:`ops`. Normally it holds
``math``/numpy functions that are exactly the calls the model made before (so every number
stays bit for bit); inside :func:`tracing` it holds their CasADi counterparts, so that
``Helicopter.f`` evaluated on ``casadi.SX`` symbols returns the model's expression graph,
from which the nonlinear FMU's C code is generated (``cosim.fmubuild.nonlinear``).

A scalar function that the model calls many times can be called as ``ops.call(name, fn,
*args)``: traced, it becomes one CasADi Function called from the graph (its C is generated
once); ``ops.branch(name, cond, if_true, if_false, *args)`` likewise, evaluating only the
branch taken, and ``ops.unless(name, done, body, state, consts)`` runs ``body(*state, *consts)``
(a few iterations of a fixed solve, returning the new state) only while not ``done``. Branches are written ``ops.where(cond, lambda: a, lambda: b)``: a Python ``if`` when numeric
(only the branch taken is evaluated), ``casadi.if_else`` when traced (both are evaluated and
the other one masked, so a division by zero in the branch not taken is harmless). Iterative
solves have a traced form with a fixed number of iterations that freezes once the numeric
loop would have stopped (``ops.traced`` selects it), so that the traced root is the numeric
one (tests/test_nonlinear_fmu.py holds them equal).

Example
-------
>>> import casadi
>>> with tracing():
...     x = casadi.SX.sym("x")
...     y = ops.where(x > 0, lambda: ops.sqrt(x), lambda: 0.0)
>>> float(casadi.Function("f", [x], [y])(4.0))
2.0
>>> ops.traced
False
"""

from __future__ import annotations

import contextlib
import math
import operator

import numpy as np

__all__ = ["ops", "tracing"]


def _where_numeric(cond, if_true, if_false):
    return if_true() if cond else if_false()


def _clip_numeric(x, lo, hi):
    return max(lo, min(hi, x))


def _call_numeric(name, fn, *args):
    return fn(*args)


def _branch_numeric(name, cond, if_true, if_false, *args):
    return if_true(*args) if cond else if_false(*args)


def _unless_numeric(name, done, body, state, consts):
    return tuple(state) if done else body(*state, *consts)


_NUMERIC = {
    "traced": False,
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "sqrt": math.sqrt, "atan2": math.atan2,
    "asin": math.asin, "tanh": math.tanh, "hypot": math.hypot, "fabs": abs,
    "copysign": math.copysign, "max2": max, "clip": _clip_numeric,
    "where": _where_numeric,
    "call": _call_numeric,
    "branch": _branch_numeric,
    "unless": _unless_numeric,
    "scalar": float,
    "const": None,  # constants are used as they are (see rotor.MainRotor.loads)
    "mm": operator.matmul,
    "dot": operator.matmul,
    "rows": np.array,  # a list of equal rows (n,) -> (k, n), as np.vstack gives, with less overhead
    "bmul": operator.mul,
    "vecmat": operator.matmul,
    "solve": np.linalg.solve,
    "empty": lambda n, m: np.empty((n, m)),
    "vector": np.array,
    "logical_and": lambda a, b: a and b,
    "logical_or": lambda a, b: a or b,
}


def _casadi_namespace():
    import casadi as ca

    def where(cond, if_true, if_false):
        a, b = if_true(), if_false()
        if isinstance(a, tuple):
            return tuple(ca.if_else(cond, x, y) for x, y in zip(a, b))
        return ca.if_else(cond, a, b)

    def const(a):
        a = np.asarray(a, dtype=float)
        return ca.DM(a.reshape(-1, 1)) if a.ndim == 1 else ca.DM(a)

    def dot(a, b):
        # numpy's a @ b for (n,) @ (n,) and (m, n) @ (n,): vectors are columns here
        if a.size2() == 1 and b.size2() == 1:
            return ca.dot(a, b)
        return ca.mtimes(a, b)

    def mm(a, b):
        return ca.mtimes(a, b)

    def bmul(v, m):
        # numpy broadcasting of a vector (n,) along the rows of m (k, n)
        return m * ca.repmat(v.T, m.size1(), 1)

    functions = {}

    def call(name, fn, *args):
        # a scalar function traced once into its own CasADi Function and called (not
        # inlined): the generated C has it once, however often the model calls it
        if name not in functions:
            syms = [ca.SX.sym(f"a{i}") for i in range(len(args))]
            out = fn(*syms)
            outs = list(out) if isinstance(out, tuple) else [out]
            functions[name] = (ca.Function(name, syms, outs), isinstance(out, tuple))
        f, several = functions[name]
        res = f.call([ca.SX(a) for a in args], False, True)
        return tuple(res) if several else res[0]

    def branch(name, cond, if_true, if_false, *args):
        # a costly branch evaluated only when taken (a CasADi conditional Function)
        if name not in functions:
            syms = [ca.SX.sym(f"a{i}") for i in range(len(args))]
            f_true = ca.Function(f"{name}_true", syms, [if_true(*syms)])
            f_false = ca.Function(f"{name}_false", syms, [if_false(*syms)])
            switch = ca.Function.conditional(f"{name}_switch", [f_false], f_true)
            # called from an SX graph, a conditional is expanded into both branches masked by
            # if_else; wrapped in an MX Function it stays a switch in the generated C
            mx = [ca.MX.sym(f"m{i}") for i in range(len(args) + 1)]
            functions[name] = (ca.Function(name, mx, [switch(*mx)]), False)
        f = functions[name][0]
        return f.call([ca.if_else(cond, 1, 0)] + [ca.SX(a) for a in args], False, True)[0]

    def unless(name, done, body, state, consts):
        # iterations of a fixed solve that run only until it is done: a switch in the C
        # between body(*state, *consts) -> new state and the state itself
        if name not in functions:
            syms = [ca.SX.sym(f"a{i}") for i in range(len(state) + len(consts))]
            f_run = ca.Function(f"{name}_run", syms, [ca.SX(v) for v in body(*syms)])
            f_keep = ca.Function(f"{name}_keep", syms, syms[:len(state)])
            switch = ca.Function.conditional(f"{name}_switch", [f_run], f_keep)
            mx = [ca.MX.sym(f"m{i}") for i in range(len(syms) + 1)]
            functions[name] = (ca.Function(name, mx, switch(*mx)), True)
        f = functions[name][0]
        return tuple(f.call([ca.if_else(done, 1, 0)] + [ca.SX(a) for a in (*state, *consts)], False, True))

    return {
        "traced": True,
        "call": call,
        "branch": branch,
        "unless": unless,
        "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "sqrt": ca.sqrt, "atan2": ca.atan2,
        "asin": ca.asin, "tanh": ca.tanh, "hypot": ca.hypot, "fabs": ca.fabs,
        "copysign": ca.copysign, "max2": ca.fmax,
        "clip": lambda x, lo, hi: ca.fmax(lo, ca.fmin(hi, x)),
        "where": where,
        "scalar": lambda x: x,
        "const": const,
        "mm": mm,
        "dot": dot,
        "rows": lambda vs: ca.horzcat(*vs).T,
        "bmul": bmul,
        "vecmat": lambda v, m: ca.mtimes(v.T, m).T,
        "solve": ca.solve,
        "empty": lambda n, m: ca.SX.zeros(n, m),
        "vector": lambda vs: ca.vertcat(*vs),
        "logical_and": ca.logic_and,
        "logical_or": ca.logic_or,
    }


class _Ops:
    """A namespace whose contents are swapped between the numeric and the traced backend."""

    def __init__(self):
        self.__dict__.update(_NUMERIC)

    def use(self, table):
        """Replace the namespace's functions by those of ``table``."""
        self.__dict__.clear()
        self.__dict__.update(table)


#: The backend the flight model calls (numeric unless inside :func:`tracing`).
ops = _Ops()


@contextlib.contextmanager
def tracing():
    """Within the block, the flight model computes on CasADi symbols (``casadi.SX``)."""
    ops.use(_casadi_namespace())
    try:
        yield ops
    finally:
        ops.use(_NUMERIC)
