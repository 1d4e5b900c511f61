"""Modelica -> pymoca -> CasADi: an explicit ODE function and its generated C code.

pymoca flattens the Modelica model into residual equations F(w, x, u, p) = 0 in the unknowns
w = [der(states); algebraic variables]. The models here are linear in w, so the equations
are sorted by repeatedly solving an equation that has one unknown left (block lower
triangular form with scalar blocks; Cellier & Kofman, *Continuous System Simulation*, 2006,
ch. 7); an algebraic loop, an equation nonlinear in its unknown, initial equations and
discrete-time constructs are refused with a clear message. The result is the CasADi function

    ode(x[nx], u[nu], p[np]) -> (dx[nx], y[ny])

its Jacobians, which CasADi writes as self-contained C (``casadi.CodeGenerator``), called by
the generic FMI wrappers in ``wrapper/``. :func:`is_lti` decides symbolically whether the model
is linear time-invariant, which selects the wrappers' exact zero-order-hold step
(``wrapper/cosim_core.h``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

from cosim.errors import CosimError

PYMOCA_OPTIONS = {
    "replace_parameter_expressions": True,
    "replace_constant_expressions": True,
    "expand_vectors": True,
    "cache": False,
}


@dataclass
class Var:
    """One FMU variable: name, start value, unit (may be '') and description."""

    name: str
    start: float
    unit: str = ""
    description: str = ""


@dataclass
class OdeModel:
    """A causalised model: variables in FMU order and the CasADi ``ode`` function."""

    name: str
    states: list[Var]
    inputs: list[Var]
    outputs: list[Var]
    parameters: list[Var]
    function: ca.Function
    output_depends_on_input: list[list[int]] = field(default_factory=list)
    source_files: list[Path] = field(default_factory=list)


def _unit(v) -> str:
    u = getattr(v, "unit", "")
    return u if isinstance(u, str) else ""


def _float(value, what: str) -> float:
    try:
        f = float(value)
    except (TypeError, ValueError, RuntimeError):
        raise CosimError(f"{what} has no numeric value ({value!r}); give it a literal value") from None
    if not math.isfinite(f):
        raise CosimError(f"{what} has no finite value; give it a literal value")
    return f


def flatten(model_dir: str | Path, model_name: str) -> OdeModel:
    """Flatten ``model_name`` from the Modelica files in ``model_dir`` into an :class:`OdeModel`."""
    import pymoca.backends.casadi.api as api

    model_dir = Path(model_dir)
    files = sorted(model_dir.glob("*.mo"))
    if not files:
        raise CosimError(f"no Modelica files (*.mo) in {model_dir}")
    try:
        m = api.transfer_model(str(model_dir), model_name, dict(PYMOCA_OPTIONS))
    except Exception as exc:  # pymoca raises bare exceptions of many types
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CosimError(f"pymoca cannot flatten {model_name} from {model_dir}: {msg}") from None

    xs = [v.symbol for v in m.states]
    dxs = [v.symbol for v in m.der_states]
    algs = [v.symbol for v in m.alg_states]
    us = [v.symbol for v in m.inputs]
    ps = [v.symbol for v in m.parameters]
    for group in (xs, dxs, algs, us, ps):
        for s in group:
            if s.numel() != 1:
                raise CosimError(f"{model_name}: variable {s.name()} is not scalar after flattening")
    if getattr(m, "delay_states", None):
        raise CosimError(f"{model_name}: delay() is not supported")
    if m.initial_equations:
        raise CosimError(f"{model_name}: initial equations are not supported; give states start values")

    unknowns = dxs + algs
    w = ca.vertcat(*unknowns) if unknowns else ca.MX(0, 1)
    x = ca.vertcat(*xs) if xs else ca.MX(0, 1)
    u = ca.vertcat(*us) if us else ca.MX(0, 1)
    p = ca.vertcat(*ps) if ps else ca.MX(0, 1)
    residual = ca.vertcat(*m.equations) if m.equations else ca.MX(0, 1)
    if residual.numel() != len(unknowns):
        raise CosimError(
            f"{model_name}: {residual.numel()} equations for {len(unknowns)} unknowns"
            " (initial equations, when-clauses and discrete variables are not supported)")
    free = ca.symvar(residual)
    known = {s.name() for s in unknowns + xs + us + ps}
    stray = sorted({s.name() for s in free} - known)
    if stray:
        raise CosimError(f"{model_name}: unresolved symbols after flattening: {', '.join(stray)}")

    # Work on SX so that the sorted, solved expressions stay scalar and compact.
    F = ca.Function("F", [w, x, u, p], [residual]).expand()
    wS, xS, uS, pS = (ca.SX.sym(n, s.numel()) for n, s in (("w", w), ("x", x), ("u", u), ("p", p)))
    eqs = ca.vertsplit(F(wS, xS, uS, pS)) if len(unknowns) else []
    wsyms = ca.vertsplit(wS) if len(unknowns) else []
    solved: dict[int, ca.SX] = {}
    remaining = list(range(len(eqs)))
    while remaining:
        progress = False
        for k in list(remaining):
            deps = [j for j in range(len(wsyms)) if j not in solved and ca.depends_on(eqs[k], wsyms[j])]
            if len(deps) != 1:
                continue
            j = deps[0]
            coeff = ca.jacobian(eqs[k], wsyms[j])
            if ca.depends_on(coeff, wsyms[j]):
                raise CosimError(f"{model_name}: equation {k + 1} is nonlinear in {unknowns[j].name()}")
            rest = ca.substitute(eqs[k], wsyms[j], ca.SX(0))
            value = ca.simplify(-rest / coeff)
            solved[j] = value
            eqs = [ca.substitute(e, wsyms[j], value) for e in eqs]
            remaining.remove(k)
            progress = True
        if not progress:
            names = ", ".join(unknowns[j].name() for j in range(len(wsyms)) if j not in solved)
            raise CosimError(f"{model_name}: algebraic loop or underdetermined equations in {names}")
    w_solved = [solved[j] for j in range(len(wsyms))]
    index = {s.name(): i for i, s in enumerate(unknowns)}
    dx_expr = [w_solved[index[s.name()]] for s in dxs]
    out_names = list(m.outputs)
    y_expr = []
    for name in out_names:
        if name in index:
            y_expr.append(w_solved[index[name]])
        elif name in [s.name() for s in xs]:
            y_expr.append(xS[[s.name() for s in xs].index(name)])
        else:
            raise CosimError(f"{model_name}: output {name} is neither a state nor solved for")
    if not us:
        raise CosimError(f"{model_name}: the model has no input")
    if not out_names:
        raise CosimError(f"{model_name}: the model has no output")
    func = ca.Function(
        "ode", [xS, uS, pS],
        # Dense outputs: the C wrappers index dx and y by position.
        [ca.densify(ca.vertcat(*dx_expr)) if dx_expr else ca.SX(0, 1), ca.densify(ca.vertcat(*y_expr))],
        ["x", "u", "p"], ["dx", "y"],
    )
    deps = [[i for i in range(len(us)) if ca.depends_on(y, uS[i])] for y in y_expr]

    by_name = {v.symbol.name(): v for v in list(m.alg_states) + list(m.states) + list(m.inputs) + list(m.parameters)}

    def var(v, start_from="start"):
        name = v.symbol.name()
        val = v.value if start_from == "value" else v.start
        return Var(name=name, start=_float(val, f"{model_name}: {name}"), unit=_unit(v))

    states = [var(v) for v in m.states]
    inputs = [var(v) for v in m.inputs]
    params = [var(v, "value") for v in m.parameters]
    outputs = [Var(name=n, start=0.0, unit=_unit(by_name[n]) if n in by_name else "") for n in out_names]
    return OdeModel(
        name=model_name, states=states, inputs=inputs, outputs=outputs, parameters=params,
        function=func, output_depends_on_input=deps, source_files=files,
    )


def is_lti(model: OdeModel) -> bool:
    """Whether ``dx = f(x, u, p)`` is linear time-invariant: ``f = A(p) x + B(p) u + c(p)``.

    Decided symbolically (CasADi ``depends_on``, a structural test on the expression graph):
    the Jacobian of ``f`` with respect to ``[x; u]`` depends on neither ``x`` nor ``u``. Time
    cannot enter: :func:`flatten` refuses any symbol other than states, inputs and parameters,
    so ``time`` in a model is refused before this point. Parameters may enter ``A``, ``B`` and
    ``c`` in any way; they are constant from the end of initialisation on.
    """
    f = model.function
    x, u, p = (f.sx_in(i) for i in range(3))
    dx = f.call([x, u, p])[0]
    if dx.numel() == 0:
        return True
    xu = ca.vertcat(x, u)
    jac = ca.jacobian(dx, xu)
    return not ca.depends_on(jac, xu)


def has_affine_output(model: OdeModel) -> bool:
    """Whether ``y = g(x, u, p)`` is affine in ``x`` and ``u`` (same symbolic test as :func:`is_lti`)."""
    f = model.function
    x, u, p = (f.sx_in(i) for i in range(3))
    y = f.call([x, u, p])[1]
    xu = ca.vertcat(x, u)
    return not ca.depends_on(ca.jacobian(y, xu), xu)


#: Put before CasADi's code by :func:`generate_c` with ``internal=True``: its functions are then
#: hidden in the shared library (GCC and Clang visibility; a DLL exports nothing undeclared).
INTERNAL_PREAMBLE = """\
/* cosim.fmubuild: these functions are internal to the FMU's shared library. Every native FMU
 * names them alike (so that their object is the same for every model of one structure); hidden,
 * they neither clash with nor bind to another FMU's in one process. */
#if defined(_WIN32) || defined(__CYGWIN__)
#define CASADI_SYMBOL_EXPORT
#elif defined(__GNUC__)
#define CASADI_SYMBOL_EXPORT __attribute__ ((visibility ("hidden")))
#endif
"""


def generate_c(model: OdeModel, prefix: str, out_dir: str | Path, internal: bool = False) -> Path:
    """Write ``<prefix>_ode.c`` and ``.h`` (CasADi code generation) into ``out_dir``.

    The function is renamed ``<prefix>_ode``;
    ``<prefix>_ode_jac(x, u, p) -> J`` (dense d(dx)/dx, column-major) sizes the RK4 substep;
    ``<prefix>_ode_lin(x, u, p) -> (A, B)`` (dense d(dx)/dx and d(dx)/du, column-major) gives
    the matrices of the exact step of a linear time-invariant model, and
    ``<prefix>_ode_ylin(x, u, p) -> (C, D)`` (dense dy/dx, dy/du) those of an affine output.
    Several FMUs live in one process either by a prefix of their own, or with ``internal``:
    the functions are not exported from the shared library (:data:`INTERNAL_PREAMBLE`), so the
    same names in several FMUs are safe. The C text depends only on the model's equations and
    ``prefix``, not on parameter values (they are the ``p`` argument).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    f = model.function
    ins = [f.sx_in(i) for i in range(f.n_in())]
    named = ca.Function(f"{prefix}_ode", ins, f.call(ins), f.name_in(), f.name_out())
    gen = ca.CodeGenerator(f"{prefix}_ode.c", {"with_header": True, "casadi_real": "double",
                                                "casadi_int": "long long int"})
    gen.add(named)
    dx = named.call(ins)[0]
    jac = ca.Function(f"{prefix}_ode_jac", ins, [ca.densify(ca.jacobian(dx, ins[0]))], f.name_in(), ["J"])
    gen.add(jac)
    lin = ca.Function(f"{prefix}_ode_lin", ins,
                      [ca.densify(ca.jacobian(dx, ins[0])), ca.densify(ca.jacobian(dx, ins[1]))],
                      f.name_in(), ["A", "B"])
    gen.add(lin)
    y = named.call(ins)[1]
    ylin = ca.Function(f"{prefix}_ode_ylin", ins,
                       [ca.densify(ca.jacobian(y, ins[0])), ca.densify(ca.jacobian(y, ins[1]))],
                       f.name_in(), ["C", "D"])
    gen.add(ylin)
    gen.generate(str(out_dir) + "/")
    c_file = out_dir / f"{prefix}_ode.c"
    if internal:
        c_file.write_text(INTERNAL_PREAMBLE + c_file.read_text())
    return c_file
