"""The nonlinear helicopter as a co-simulation FMU: cosim.heli traced by CasADi -> C -> FMI wrapper.

One source of truth: the FMU's equations are the Python flight model itself
(:class:`cosim.heli.Helicopter`), evaluated on CasADi symbols (:func:`cosim.heli.ops.tracing`)
and written out as C by CasADi's code generator; the generic FMI 2.0/3.0 wrappers of
``wrapper/`` step it. The FMU's state (22) is the flight model's 11 states, the four
actuator positions (first-order lags, time constant ``actuator_tau_s``), the earth-axis
position (x north, y east, z down) and the four trim controls (held constant). Inputs are
the four controls (rad) before the actuators; outputs the 11 states (``phi``, ``theta``,
``psi`` among them), the earth-axis position and velocity, the actuator positions and the
trim controls ``trim_<control>`` of the parameters' condition. Parameters: ``speed_kt``,
``track_deg``, ``sideslip_deg``, ``climb_deg`` (the trim, solved in C when initialisation
ends: ``wrapper/heli_init.c``) and ``actuator_tau_s``. The inputs start at the hover trim,
so a freshly initialised FMU with no input holds its hover.

doStep: classical RK4 in fixed substeps. The substep is chosen at build time from the
linearisation: ``SUBSTEP_LAMBDA_H / |lambda|_max`` with ``|lambda|_max`` the fastest
eigenvalue of the flight model over hover and forward flight (the rotor-speed/engine mode,
about 14 rad/s; the inflow is quasi-steady, so not a state), and no longer than
``SUBSTEP_LAMBDA_H`` actuator time constants (the actuator, 20 rad/s, is the fastest mode of
the FMU): one substep per 0.01 s step. At ``|lambda| h <= 0.2`` RK4's relative error per
substep on the fastest mode is below (0.2)^5 / 120, about 3e-6; along the level 1 quick-hop,
side-step and hover-turn the FMU stays within 0.002 deg and 0.001 m of the Python model
integrated eight times finer (tests/test_nonlinear_fmu.py).

    fmus/heli_nonlinear.fmu        FMI 2.0
    fmus/heli_nonlinear_fmi3.fmu   FMI 3.0
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
import uuid
from pathlib import Path

import numpy as np

from cosim.axes import CONTROLS, STATE_UNITS, STATES
from cosim.errors import CosimError
from cosim.fmubuild.codegen import OdeModel, Var
from cosim.fmubuild.native import FMI_HEADERS, WRAPPER_DIR, WRAPPER_HEADERS, c_array, fmi_headers_dir, model_config_h, package
from cosim.units import KT_TO_M_S, RAD_PER_DEG

#: Largest abs(lambda) h of an RK4 substep (fastest eigenvalue of the linearisation).
SUBSTEP_LAMBDA_H = 0.2
#: Conditions whose linearisation sets the substep (speed kt; hover to fast forward flight).
SUBSTEP_SPEEDS_KT = (0.0, 30.0, 60.0, 100.0)
PARAMETERS = (("speed_kt", 0.0, "kt", "trim speed (flight-path speed, still air)"),
              ("track_deg", 0.0, "deg", "trim flight direction relative to the nose"),
              ("sideslip_deg", 0.0, "deg", "trim sideslip asin(v/V) (give this or track)"),
              ("climb_deg", 0.0, "deg", "trim flight-path angle, positive climbing"),
              ("actuator_tau_s", None, "s", "actuator time constant, every channel"))
POSITION = ("x_e", "y_e", "z_e")
VELOCITY = ("vx_e", "vy_e", "vz_e")
MODEL_NAME = "HeliNonlinear"


def earth_velocity(phi, theta, psi, uvw):
    """Earth-axis velocity L_EB (u, v, w) for 3-2-1 Euler angles (Padfield 1996 eq. 3.17
    transposed; the same matrix as :func:`cosim.inverse.earth_from_body`), on CasADi symbols."""
    import casadi as ca

    cf, sf, ct, st, cp, sp = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta), ca.cos(psi), ca.sin(psi)
    L = ca.vertcat(ca.horzcat(ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
                   ca.horzcat(ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
                   ca.horzcat(-st, sf * ct, cf * ct))
    return ca.mtimes(L, uvw)


def traced_functions(heli=None):
    """The FMU's CasADi functions, traced from the Python flight model.

    Returns ``(ode, trim_res, trim_x)``: ``ode(x[22], u[4], p[5]) -> (dx[22], y)``,
    ``trim_res(z[9], p[5]) -> r[9]`` the scaled trim equations and ``trim_x(z[9], p[5]) ->
    x[22]`` the FMU state of a trim (see the module docstring and wrapper/heli_init.c).
    """
    import casadi as ca

    from cosim.heli import Helicopter
    from cosim.heli.ops import tracing
    from cosim.heli.trim import trim_residual, trim_state

    heli = heli or Helicopter()
    x = ca.SX.sym("x", 22)
    u = ca.SX.sym("u", 4)
    p = ca.SX.sym("p", len(PARAMETERS))
    z = ca.SX.sym("z", 9)
    speed, track, sideslip, climb, tau = (p[i] for i in range(5))
    V, gam = speed * KT_TO_M_S, climb * RAD_PER_DEG
    with tracing():
        hx, act, trim_u = x[:11], x[11:15], x[18:22]
        dh = heli.f(hx, act)
        r8 = trim_residual(heli, z, V, None, gam, ca.sin(sideslip * RAD_PER_DEG))
        xs = trim_state(z, V, z[8], gam)
    vel = earth_velocity(hx[6], hx[7], hx[8], hx[:3])
    dx = ca.vertcat(dh, (u - act) / tau, vel, ca.SX.zeros(4))
    y = ca.vertcat(hx, x[15:18], vel, act, trim_u)
    ode = ca.Function("ode", [x, u, p], [ca.densify(dx), ca.densify(y)],
                      ["x", "u", "p"], ["dx", "y"])
    free = ca.logic_and(sideslip != 0.0, V > 0.0)
    r = ca.vertcat(r8[:8], ca.if_else(free, r8[8], z[8] - track * RAD_PER_DEG))
    trim_res = ca.Function("trim_res", [z, p], [ca.densify(r)], ["z", "p"], ["r"])
    trim_x = ca.Function("trim_x", [z, p], [ca.densify(ca.vertcat(xs, z[:4], ca.SX.zeros(3), z[:4]))],
                         ["z", "p"], ["x"])
    return ode, trim_res, trim_x


def output_function(ode):
    """``out(x, u, p) -> y``: the outputs of ``ode`` alone (states, earth velocity, actuators,
    trim controls: a few dozen operations), so that reading them after a step does not evaluate
    the flight model (cosim_core.h, MODEL_OUT)."""
    import casadi as ca

    x, u, p = (ode.sx_in(i) for i in range(3))
    y = ode.call([x, u, p])[1]
    return ca.Function("out", [x, u, p], [ca.densify(ca.cse(y))], ["x", "u", "p"], ["y"])


def substep_s(heli=None, speeds_kt=SUBSTEP_SPEEDS_KT):
    """RK4 substep (s): SUBSTEP_LAMBDA_H over the fastest eigenvalue of the flight model's
    linearisation at ``speeds_kt``, and that eigenvalue's modulus (rad/s)."""
    from cosim.heli import Helicopter

    heli = heli or Helicopter()
    fastest = 0.0
    for s in speeds_kt:
        A, _ = heli.linearise(heli.trim(s))
        fastest = max(fastest, float(np.max(np.abs(np.linalg.eigvals(A)))))
    return SUBSTEP_LAMBDA_H / fastest, fastest


def ode_model(ode, hover) -> OdeModel:
    """The variables of the FMU (names, start values, units) around the traced ``ode``."""
    from cosim.heli.plants import ACTUATOR_TAU_S

    units = dict(zip(STATES, STATE_UNITS))
    x0 = list(hover.x) + list(hover.u) + [0.0, 0.0, 0.0] + list(hover.u)
    state_names = ([f"state_{s}" for s in STATES] + [f"state_{c}_act" for c in CONTROLS]
                   + [f"state_{n}" for n in POSITION] + [f"state_trim_{c}" for c in CONTROLS])
    state_units = list(STATE_UNITS) + ["rad"] * 4 + ["m"] * 3 + ["rad"] * 4
    states = [Var(n, float(v), un) for n, v, un in zip(state_names, x0, state_units)]
    inputs = [Var(c, float(v), "rad", f"{c} demanded (before its actuator lag)") for c, v in zip(CONTROLS, hover.u)]
    outputs = ([Var(s, 0.0, units[s]) for s in STATES] + [Var(n, 0.0, "m") for n in POSITION]
               + [Var(n, 0.0, "m/s") for n in VELOCITY] + [Var(f"{c}_act", 0.0, "rad") for c in CONTROLS]
               + [Var(f"trim_{c}", 0.0, "rad") for c in CONTROLS])
    params = [Var(n, ACTUATOR_TAU_S if v is None else v, un, d) for n, v, un, d in PARAMETERS]
    if ode.size1_out(1) != len(outputs):
        raise CosimError(f"traced outputs ({ode.size1_out(1)}) do not match the variables ({len(outputs)})")
    return OdeModel(name=MODEL_NAME, states=states, inputs=inputs, outputs=outputs, parameters=params,
                    function=ode, output_depends_on_input=[[] for _ in outputs])


def _config_h(model, ident, guid, guess, h_sub):
    base = model_config_h(model, ident, ident, guid, "rk4").rstrip().removesuffix("#endif")
    names = [v.name for v in model.parameters]
    extra = [f"#define MODEL_INIT {ident}_init",
             "int MODEL_INIT(double *x, const double *u, const double *p, double *h_sub);",
             f"#define MODEL_SUBSTEP_S {h_sub!r}", f"#define MODEL_ACT_LAMBDA_H {SUBSTEP_LAMBDA_H!r}",
             '#define CORE_INIT_ERROR "no trim at the parameters\' flight condition (speed 0..250 kt, '
             'sideslip or track, not both; actuator_tau_s > 0)"']
    for key, name in (("SPEED", "speed_kt"), ("TRACK", "track_deg"), ("SIDESLIP", "sideslip_deg"),
                      ("CLIMB", "climb_deg"), ("TAU", "actuator_tau_s")):
        extra.append(f"#define MODEL_P_{key} {names.index(name)}")
    for fn in ("trim_res", "trim_x", "out"):
        m = f"MODEL_{fn.upper()}"
        extra.append(f"#define {m} {ident}_{fn}")
        extra += [f"#define {m}_SZ_{k} {ident}_{fn}_SZ_{k}" for k in ("ARG", "RES", "IW", "W")]
    extra.append(f"static const double model_trim_guess[] = {c_array(guess)};")
    return base + "\n".join(extra) + "\n#endif\n"


def _sources(src, ident, fmi_version, heli):
    """Write the FMU's C sources into ``src``; ``(model, description, guid, h_sub, c_files)``
    with the GUID a hash of the sources and the build's settings."""
    import casadi as ca

    from cosim.heli.trim import default_guess

    ode, trim_res, trim_x = traced_functions(heli)
    hover = heli.trim(0.0)
    model = ode_model(ode, hover)
    h_sub, fastest = substep_s(heli)
    desc = (f"Nonlinear Lynx-class helicopter (cosim.heli, traced by CasADi {ca.__version__}), actuators and"
            " earth-axis path; trimmed at initialisation from the parameters (Newton in C on the traced trim"
            f" equations). doStep: classical RK4 in fixed substeps of at most {h_sub:.4g} s, that is"
            f" {SUBSTEP_LAMBDA_H:g} / |lambda|_max with |lambda|_max = {fastest:.3g} rad/s the fastest eigenvalue of"
            f" the flight model's linearisation at {', '.join(f'{s:g}' for s in SUBSTEP_SPEEDS_KT)} kt (the"
            f" rotor-speed and engine mode; the inflow is quasi-steady), and at most {SUBSTEP_LAMBDA_H:g}"
            " actuator time constants")
    gen = ca.CodeGenerator(f"{ident}_ode.c", {"with_header": True, "casadi_real": "double",
                                               "casadi_int": "long long int"})
    for f in (ode, trim_res, trim_x, output_function(ode)):
        ins = [f.sx_in(i) for i in range(f.n_in())]
        gen.add(ca.Function(f"{ident}_{f.name()}", ins, f.call(ins), f.name_in(), f.name_out()))
    gen.generate(str(src) + "/")
    wrapper = f"fmi{fmi_version}_cs.c"
    for f in (wrapper, *WRAPPER_HEADERS, "heli_init.c"):
        shutil.copy(WRAPPER_DIR / f, src / f)
    for h in FMI_HEADERS[fmi_version]:
        shutil.copy(fmi_headers_dir() / h, src / h)
    c_files = [wrapper, f"{ident}_ode.c", "heli_init.c"]
    digest = hashlib.sha256()
    for f in c_files + [f"{ident}_ode.h", *WRAPPER_HEADERS]:
        digest.update((src / f).read_bytes())
    digest.update(repr((fmi_version, ident, h_sub, [(v.name, v.start) for v in model.parameters])).encode())
    guid = "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"
    (src / "model_config.h").write_text(_config_h(model, ident, guid, default_guess(heli), h_sub))
    return model, desc, guid, h_sub, c_files


def current_guid(ident="heli_nonlinear", fmi_version="2", heli=None):
    """The GUID that :func:`build_nonlinear_fmu` would give the FMU now (sources generated,
    nothing compiled): an FMU with it is the current flight model's build."""
    from cosim.heli import Helicopter

    with tempfile.TemporaryDirectory(prefix="cosim_fmu_") as tmp:
        return _sources(Path(tmp), ident, str(fmi_version), heli or Helicopter())[2]


def build_nonlinear_fmu(out: str | Path, fmi_version: str = "2", heli=None) -> Path:
    """Build the nonlinear helicopter FMU (FMI 2.0 or 3.0) at ``out``; returns its path."""
    import casadi as ca

    from cosim.heli import Helicopter

    out = Path(out)
    fmi_version = str(fmi_version).split(".")[0]
    if fmi_version not in ("2", "3"):
        raise CosimError(f"FMI version must be 2 or 3, got {fmi_version}")
    ident = out.stem
    if not ident.isidentifier():
        raise CosimError(f"model identifier {ident!r} must be a C identifier")
    heli = heli or Helicopter()
    with tempfile.TemporaryDirectory(prefix="cosim_fmu_") as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        model, desc, guid, h_sub, c_files = _sources(src, ident, fmi_version, heli)
        package(root, out, model, ident, guid, desc, c_files, f"cosim.fmubuild.nonlinear (CasADi {ca.__version__})",
                fmi_version)
    return out
