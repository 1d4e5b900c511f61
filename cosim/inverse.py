"""Integration-based inverse simulation of the flight model along an MTE's flight path.

Method (HELINV class; Thomson and Bradley 1990, 2006; design section 4). Time is cut into
steps ``t_k = k h``. At each step the four controls ``u_k`` are held over ``[t_k, t_k+1]``
and found by Newton iteration so that the model, integrated by RK4 from the previous step's
end state, meets the desired path at ``t_k+1``:

    r(u_k) = [ v_E(t_k+1) - v_d(t_k+1) + (p_E(t_k+1) - p_d(t_k+1)) / tau_p ,
               psidot(t_k+1) - psidot_d(t_k+1) + (psi(t_k+1) - psi_d(t_k+1)) / tau_psi ] = 0

with ``v_E = L_EB (u, v, w)`` the earth-axis velocity (3-2-1 Euler rotation, z down),
``p_E`` its integral (integrated with the state), and ``psidot = (q sin phi + r cos phi) /
cos theta``. The Jacobian ``dr/du`` (4 x 4) comes from forward differences; it is carried
from step to step with Broyden rank-one updates and recomputed whenever an iteration
contracts the residual by less than half. The previous step's controls start the
iteration. The first step starts from the trim at the MTE's initial condition (hover, or
forward flight at the slalom speed).

Why velocities and heading rate, and not positions and heading: position and heading are
two integrations away from the controls, and holding the controls over a step makes the
discrete inverse of such an output have a pole at z = -1, i.e. a control that alternates
sign every step (the "high-frequency oscillation" trap; Astrom, Hagander and Sternby 1984
on the sampling zeros of a double integrator; Lin, Lu and Smith 1993). Velocity
and heading rate are one integration away (the rotor's quasi-steady disc tilt and thrust
act at once). The position and heading terms, weighted ``1/tau``, stop the slow drift that
integrating velocity alone would leave, and place the discrete zero at about ``exp(-h/tau)``,
well inside the unit circle.

References: Thomson, D. G. and Bradley, R., "Development and verification of an algorithm
for helicopter inverse simulation", Vertica 14(2), 1990; Thomson, D. G. and Bradley, R.,
"Inverse simulation as a tool for flight dynamics research - principles and applications",
Progress in Aerospace Sciences 42, 2006; Lin, K.-C., Lu, P. and Smith, M., "The numerical
errors in inverse simulation", AIAA-93-3588, 1993; Astrom, K. J., Hagander, P. and
Sternby, J., "Zeros of sampled systems", Automatica 20(1), 1984.

What remains is the inverse's zero dynamics: holding the earth-axis position and heading
exactly leaves the fuselage free to swing about the rotor at the transmission zeros of
(x, y, z, psi): a pitch pair near 5.1 rad/s (damping ratio 0.08 in the hover, about 0 in the
level 1 quick-hop's nose-up deceleration) and a roll pair near 8.5 rad/s. This is a property
of the exact inverse, not of the step or the correction: the ripple's frequency and size are
the same at 0.025, 0.05 and 0.1 s and for tau_p from 0.5 to 4 s; it shows as a +/-2-3 deg
ripple on the level 1 quick-hop's pitch. :mod:`cosim.ripple` computes the zeros, measures the
ripple (inverse.json ``ripple``) and gives the pilot-like smoothed path
(``fly(..., smoothing_s=0.4)``) that does not excite it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from cosim import mte
from cosim.axes import AXES, CONTROLS
from cosim.errors import CosimError
from cosim.reference import Reference, from_arrays
from cosim.units import KT_TO_M_S

#: Default inverse step (s). All 12 presets converge at 0.01-0.1 s with the same attitudes;
#: 0.05 s keeps the controls' step-to-step change smooth (about a fifth of what 0.1 s gives
#: for the level 1 side-step) at under 2 s per preset.
DEFAULT_STEP_S = 0.05
#: Newton tolerance on the residual's largest component (m/s and rad/s).
TOL = 1e-7
MAX_ITER = 25
#: Time constants of the position and heading corrections (s).
TAU_POS_S = 1.0
TAU_PSI_S = 1.0
#: Forward-difference perturbation of the controls (rad).
FD_RAD = 1e-6



def earth_from_body(phi, theta, psi):
    """Direction cosine matrix L_EB taking body-axis vectors to earth axes (x north, y east,
    z down) for 3-2-1 Euler angles (Padfield 1996, eq. 3.17 transposed)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    # built flat and reshaped: the same (3, 3) array as from nested rows, at less cost
    return np.array([
        ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,
        ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,
        -st, sf * ct, cf * ct,
    ]).reshape(3, 3)


def heading_rate(x):
    """Euler heading rate psidot = (q sin phi + r cos phi) / cos theta (rad/s)."""
    return (x[4] * math.sin(x[6]) + x[5] * math.cos(x[6])) / math.cos(x[7])


def augmented_derivative(model, X, u):
    """Derivative of the 14-vector [model state (11), earth position (3)] with the controls
    ``u`` (4,): the model's ``f`` and the earth-axis velocity ``L_EB (u, v, w)``."""
    fast = getattr(model, "augmented_f", None)
    if fast is not None:  # the flight model's own form of this (cosim.heli: the same doubles)
        return fast(X, u)
    x = X[:11]
    f = model.f(x, u)
    # ndarray.dot is @ here (the same dgemv call), with less overhead
    return np.concatenate((f, earth_from_body(x[6], x[7], x[8]).dot(x[:3])))


def rk4_step(model, X, u, h, substeps=1):
    """Classical fourth-order Runge-Kutta over ``h`` (s) with the controls ``u`` held, in
    ``substeps`` equal parts; ``X`` is [state (11), earth position (3)]."""
    dt = h / substeps
    for _ in range(substeps):
        # array * scalar is scalar * array (IEEE products commute), at less cost
        k1 = augmented_derivative(model, X, u)
        k2 = augmented_derivative(model, X + k1 * (0.5 * dt), u)
        k3 = augmented_derivative(model, X + k2 * (0.5 * dt), u)
        k4 = augmented_derivative(model, X + k3 * dt, u)
        X = X + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
    return X


@dataclass(frozen=True, eq=False)
class InverseResult:
    """Inverse simulation of one manoeuvre: per-step arrays at ``time_s`` (n,).

    ``controls_rad`` (n, 4) ``[theta_0 theta_1s theta_1c theta_0tr]``; row k is the control
    held over the step that ends at ``time_s[k]`` (row 0 is the initial trim). ``states``
    (n, 11) in the order of :data:`STATES`; ``phi``, ``theta``, ``psi`` (rad), ``p``, ``q``,
    ``r`` (rad/s), ``u``, ``v``, ``w`` (m/s) are its columns; ``x``, ``y``, ``z`` (m) the
    earth-axis position (z down). ``iterations`` (n,) Newton iterations per step,
    ``residual`` (n,) the largest residual component at convergence (m/s or rad/s).
    ``path_error_m`` and ``heading_error_rad`` compare with the desired path.
    """

    name: str
    level: int | None
    axis: str
    step_s: float
    path: mte.FlightPath = field(repr=False)
    trim: object = field(repr=False)
    time_s: np.ndarray = field(repr=False)
    controls_rad: np.ndarray = field(repr=False)
    states: np.ndarray = field(repr=False)
    position_m: np.ndarray = field(repr=False)
    iterations: np.ndarray = field(repr=False)
    residual: np.ndarray = field(repr=False)
    jacobians: int = 0

    u = property(lambda self: self.states[:, 0], doc="body velocity u (m/s)")
    v = property(lambda self: self.states[:, 1], doc="body velocity v (m/s)")
    w = property(lambda self: self.states[:, 2], doc="body velocity w (m/s)")
    p = property(lambda self: self.states[:, 3], doc="roll rate (rad/s)")
    q = property(lambda self: self.states[:, 4], doc="pitch rate (rad/s)")
    r = property(lambda self: self.states[:, 5], doc="yaw rate (rad/s)")
    phi = property(lambda self: self.states[:, 6], doc="roll attitude (rad)")
    theta = property(lambda self: self.states[:, 7], doc="pitch attitude (rad)")
    psi = property(lambda self: self.states[:, 8], doc="heading (rad)")
    Omega = property(lambda self: self.states[:, 9], doc="rotor speed (rad/s)")
    Q_E = property(lambda self: self.states[:, 10], doc="engine torque (N m)")
    x = property(lambda self: self.position_m[:, 0], doc="earth x, north (m)")
    y = property(lambda self: self.position_m[:, 1], doc="earth y, east (m)")
    z = property(lambda self: self.position_m[:, 2], doc="earth z, down (m)")

    @property
    def duration_s(self):
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def path_error_m(self):
        """Distance between flown and desired position at each step (m)."""
        return np.linalg.norm(self.position_m - self.path.at(self.time_s).pos, axis=1)

    @property
    def heading_error_rad(self):
        """Flown minus desired heading at each step (rad)."""
        return self.states[:, 8] - self.path.at(self.time_s).psi

    def attitude_change(self, axis=None):
        """The axis' attitude (pitch theta, roll phi, yaw psi) minus its initial trim value
        (rad): the reference r(t) of design section 1."""
        axis = axis or self.axis
        if axis not in AXES:
            raise CosimError(f"axis must be pitch, roll or yaw, got {axis!r}")
        col = self.states[:, AXES[axis].state_index]
        return col - col[0]

    def reference(self, axis=None) -> Reference:
        """The pilot's command from this inverse simulation: the axis' attitude change
        (:meth:`attitude_change`) against ``time_s``, as a validated
        :class:`cosim.reference.Reference` named ``"<mte> level <n> (<axis>)"``.

        The span of ``time_s`` is the manoeuvre duration t_m; the angle starts at 0 because
        the plant is linearised about the trim the manoeuvre starts from.

        Example
        -------
        >>> fly("quick-hop", 1).reference().name
        'quick-hop level 1 (pitch)'
        """
        axis = axis or self.axis
        label = self.name + (f" level {self.level}" if self.level is not None else "")
        return from_arrays(self.time_s, self.attitude_change(axis), name=f"{label} ({axis})")

    def frame(self):
        """The time histories as a pandas DataFrame with the columns of ``inverse.csv``:
        time (s); theta_0, theta_1s, theta_1c, theta_0tr, phi, theta, psi (deg); p, q, r
        (deg/s); u, v, w (m/s); x, y, z (m, earth axes, z down); iterations; residual."""
        import pandas as pd

        cols = {"time": self.time_s}
        for i, c in enumerate(CONTROLS):
            cols[c] = np.degrees(self.controls_rad[:, i])
        for c in ("phi", "theta", "psi"):
            cols[c] = np.degrees(getattr(self, c))
        for c in ("p", "q", "r"):
            cols[c] = np.degrees(getattr(self, c))
        for c in ("u", "v", "w", "x", "y", "z"):
            cols[c] = getattr(self, c)
        cols["iterations"] = self.iterations
        cols["residual"] = self.residual
        return pd.DataFrame(cols)


def aircraft_key(aircraft):
    """A hashable, absolute form of an aircraft data file (None: the packaged Lynx data set)."""
    if aircraft is None:
        return None
    from pathlib import Path

    return str(Path(aircraft).resolve())


@lru_cache(maxsize=4)
def _model(altitude_m, aircraft):
    from cosim.heli import Helicopter

    return Helicopter(aircraft=aircraft, altitude_m=altitude_m)


def default_model(altitude_m=0.0, aircraft=None):
    """The project's flight model (cosim.heli) for the aircraft data file ``aircraft`` (None:
    the Lynx data set, cosim/data/lynx.json), built once per process."""
    return _model(float(altitude_m), aircraft_key(aircraft))


def initial_trim(model, fp: mte.FlightPath):
    """Trim at the MTE's initial condition: hover, or straight and level flight at the
    path's initial ground speed along its initial track (no wind, so airspeed = ground
    speed)."""
    speed_kt = fp.initial_speed_m_s / KT_TO_M_S
    trim = model.trim(speed_kt, sideslip_deg=0.0, climb_deg=0.0,
                      track_deg=math.degrees(fp.initial_track_rad))
    if not getattr(trim, "converged", True):
        raise CosimError(f"no trim for the initial condition of {fp.name} ({speed_kt:.1f} kt): "
                         f"residual {trim.residual}")
    return trim


def solve(fp: mte.FlightPath, model=None, step_s=DEFAULT_STEP_S, *, substeps=1,
             tau_pos_s=TAU_POS_S, tau_psi_s=TAU_PSI_S, tol=TOL, max_iter=MAX_ITER,
             trim=None) -> InverseResult:
    """Inverse simulation of the flight path ``fp`` on ``model`` (default: cosim.heli's
    Helicopter; anything with ``f(x, u)`` and ``trim(speed_kt, ...)`` will do).

    ``step_s`` is the largest step (s); the steps used are equal and end exactly at the
    path's duration. ``substeps`` RK4 sub-steps per step (the controls are held over the
    whole step either way). ``tau_pos_s``, ``tau_psi_s``: time constants of the position and
    heading corrections in the residual (module docstring). ``tol``: Newton tolerance on the
    residual's largest component (m/s, rad/s); ``max_iter`` iterations per step before the
    run stops with a CosimError naming the time. ``trim``: a start other than the trim at
    the path's initial condition."""
    if model is None:
        model = default_model()
    if not step_s > 0.0:
        raise CosimError(f"inverse step must be positive, got {step_s}")
    n = max(1, math.ceil(fp.duration_s / step_s - 1e-9))
    h = fp.duration_s / n
    t = np.arange(n + 1) * h
    t[-1] = fp.duration_s
    want = fp.at(t)
    if trim is None:
        trim = initial_trim(model, fp)
    x0 = np.asarray(trim.x, dtype=float).copy()
    u = np.asarray(trim.u, dtype=float).copy()
    X = np.concatenate([x0, want.pos[0]])

    controls = np.empty((n + 1, 4))
    states = np.empty((n + 1, 11))
    pos = np.empty((n + 1, 3))
    iters = np.zeros(n + 1, dtype=int)
    resid = np.zeros(n + 1)
    controls[0], states[0], pos[0] = u, X[:11], X[11:]
    resid[0] = float(np.abs(_residual(X, want, 0, tau_pos_s, tau_psi_s)).max())
    if resid[0] > 1e-3:
        raise CosimError(f"the trim does not match the start of {fp.name}: earth velocity or "
                         f"heading rate off by {resid[0]:.3g} (m/s, rad/s)")

    J = None
    n_jac = 0
    label = f"{fp.name}" + (f" level {fp.level}" if fp.level is not None else "")

    def integrate(uu):
        return rk4_step(model, X, uu, h, substeps)

    def jacobian(uu, r1, k_end):
        """Forward differences of the end-of-step residual in each control."""
        Jn = np.empty((4, 4))
        for j in range(4):
            up = uu.copy()
            up[j] += FD_RAD
            Jn[:, j] = (_residual(integrate(up), want, k_end, tau_pos_s, tau_psi_s) - r1) / FD_RAD
        return Jn

    for k in range(n):
        X1 = integrate(u)
        r = _residual(X1, want, k + 1, tau_pos_s, tau_psi_s)
        err = float(np.abs(r).max())
        it = 0
        fresh = False
        while not err <= tol:
            if it >= max_iter or not np.isfinite(err):
                raise CosimError(
                    f"inverse simulation of {label} diverged at t = {t[k + 1]:.3f} s "
                    f"(residual {err:.3g} after {it} iterations, step {h:.4g} s)")
            if J is None:
                J, fresh = jacobian(u, r, k + 1), True
                n_jac += 1
            try:
                du = -np.linalg.solve(J, r)
            except np.linalg.LinAlgError:
                J, fresh = jacobian(u, r, k + 1), True
                n_jac += 1
                du = -np.linalg.lstsq(J, r, rcond=None)[0]
            u_new = u + du
            X1_new = integrate(u_new)
            r_new = _residual(X1_new, want, k + 1, tau_pos_s, tau_psi_s)
            err_new = float(np.abs(r_new).max())
            it += 1
            if not err_new <= 0.5 * err and not fresh:
                # poor contraction with an old Jacobian: rebuild it at the current point
                J, fresh = jacobian(u, r, k + 1), True
                n_jac += 1
                continue
            # Broyden's rank-one update keeps J close to the truth between rebuilds
            J = J + np.outer(r_new - r - J @ du, du) / float(du @ du)
            fresh = False
            u, X1, r, err = u_new, X1_new, r_new, err_new
        X = X1
        controls[k + 1], states[k + 1], pos[k + 1] = u, X[:11], X[11:]
        iters[k + 1], resid[k + 1] = it, err

    return _result(fp, h, trim, t, controls, states, pos, iters, resid, n_jac)


def _result(fp, h, trim, t, controls, states, pos, iters, resid, n_jac):
    for a in (t, controls, states, pos, iters, resid):
        a.setflags(write=False)  # results are cached and shared: keep them intact
    return InverseResult(fp.name, fp.level, fp.axis, h, fp, trim, t, controls, states, pos,
                         iters, resid, n_jac)


def solved(result):
    """What :func:`solve` computed for ``result`` without its path (which holds functions): plain
    values and arrays that pickle, for :func:`give` in another process."""
    return (result.step_s, result.trim, result.time_s, result.controls_rad, result.states, result.position_m,
            result.iterations, result.residual, result.jacobians)


def give(data, name, level, step_s=None, *, smoothing_s=0.0, aircraft=None, **overrides):
    """Let this process's next :func:`fly` of these arguments take ``data`` (:func:`solved` of that
    flight, flown in another process: :mod:`cosim.preflight`) instead of flying it; the path is
    made here, as :func:`fly` makes it, so the result is the one :func:`fly` would return."""
    _given[_key(name, level, step_s, smoothing_s, aircraft, overrides)] = data


#: flights given by give(), by fly()'s cache key, each taken once
_given = {}


def _key(name, level, step_s, smoothing_s, aircraft, overrides):
    key = mte.canonical_name(name)
    params = mte.parameters(key, level, **overrides)
    step = DEFAULT_STEP_S if step_s is None else float(step_s)
    return key, int(level), step, tuple(sorted(params.items())), float(smoothing_s), aircraft_key(aircraft)


def _residual(X, want, k, tau_pos_s, tau_psi_s):
    x = X[:11]
    vE = earth_from_body(x[6], x[7], x[8]).dot(x[:3])
    r = np.empty(4)
    r[:3] = vE - want.vel[k] + (X[11:] - want.pos[k]) / tau_pos_s
    r[3] = heading_rate(x) - want.psi_dot[k] + (x[8] - want.psi[k]) / tau_psi_s
    return r


def fly(name: str, level: int, step_s: float | None = None, *, smoothing_s: float = 0.0,
        aircraft=None, **overrides) -> InverseResult:
    """Inverse simulation of MTE ``name`` at HQ ``level`` with preset ``overrides`` on the
    flight model of ``aircraft`` (a data file; None: the Lynx) (cached in-process: the same
    arguments return the same result).

    ``smoothing_s`` > 0 flies the pilot-like path instead of the exact one: the MTE's path
    smoothed by a Gaussian of that standard deviation (s), with a lead-in and run-out of
    4 ``smoothing_s`` (:func:`cosim.ripple.smoothed_path`; it keeps the inverse off the
    lightly damped zero dynamics that make the exact path's attitude ripple). 0: the exact
    path (the published method)."""
    return _fly_cached(*_key(name, level, step_s, smoothing_s, aircraft, overrides))


@lru_cache(maxsize=32)
def _fly_cached(key, level, step, items, smoothing_s=0.0, aircraft=None):
    fp = mte.path(key, level, **dict(items))
    if smoothing_s:
        from cosim.ripple import smoothed_path

        fp = smoothed_path(fp, smoothing_s)
    given = _given.pop((key, level, step, items, smoothing_s, aircraft), None)
    if given is not None:
        return _result(fp, *given[:2], *map(np.array, given[2:8]), given[8])
    return solve(fp, model=default_model(aircraft=aircraft), step_s=step)


def clear_cache():
    """Forget the inverse simulations :func:`fly` keeps in this process (the next call flies
    again; a long-running process frees their memory this way)."""
    _fly_cached.cache_clear()


def command(name: str, level: int, step_s: float | None = None, *, smoothing_s: float = 0.0,
            aircraft=None, **overrides) -> Reference:
    """The pilot's command for MTE ``name`` at HQ ``level``: the attitude change of the
    MTE's axis, pitch (quick-hop), roll (side-step, slalom) or yaw (hover-turn), from the
    (cached) inverse simulation :func:`fly` (``smoothing_s``, ``aircraft`` as there); see
    :meth:`InverseResult.reference`."""
    return fly(name, level, step_s, smoothing_s=smoothing_s, aircraft=aircraft, **overrides).reference()


def attitude_reference(name: str, level: int, step_s: float | None = None, **overrides):
    """:func:`command` as arrays: ``(time_s, angle_rad, axis)`` (s, rad; for bench/run.py)."""
    res = fly(name, level, step_s, **overrides)
    ref = res.reference()
    return ref.time_s.copy(), ref.angle_rad.copy(), res.axis
