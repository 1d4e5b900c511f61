"""Main and tail rotor loads: rigid blades, quasi-steady first-harmonic flapping, uniform inflow.

Main rotor (Padfield 1996, sections 3.2.1-3.2.2, "level 1" rotor). In hub-wind axes
(x along the hub's in-plane velocity, z down the shaft) a blade at azimuth psi (from the
rear, in the direction of rotation: anticlockwise from above, psi = 90 deg on the starboard,
advancing side) with centre-spring flapping beta obeys (Padfield 1996 section 3.2.1, accelerations of
the hub and blade-flap inertia cross terms left out)

    beta'' + lambda_beta^2 beta = (gamma/2) int_0^1 (u_T^2 theta - u_P u_T) rbar drbar
                                  + 2 (pbar cos psi - qbar sin psi),

with u_T = rbar + mu sin psi, u_P = Lambda + rbar (beta' - pbar sin psi - qbar cos psi)
+ mu beta cos psi and Lambda = lambda_0 - mu_z the downward flow through the disc
(non-dimensional on Omega R, rates on Omega). The first-harmonic quasi-steady solution
beta = beta_0 + beta_1c cos psi + beta_1s sin psi comes from the harmonic balance of this
equation, which is linear in beta; thrust, in-plane forces and torque are the blade element
integrals (the integral form of Padfield's hub-wind force and torque expressions):

    C_T = (sigma a/2) < l >,  l = u_T^2 theta - u_P u_T,  d = (u_P/u_T) l + (delta/a) u_T^2
    C_X = (sigma a/2) < beta l cos psi - d sin psi >,  C_Y = (sigma a/2) < -beta l sin psi - d cos psi >
    C_Q = (sigma a/2) < rbar d >

where < > is the azimuth average and span integral. They are evaluated exactly by quadrature:
the integrands are trigonometric polynomials of degree <= 5 in psi (exact with 8 equally
spaced azimuths) and polynomials of degree <= 4 in rbar (exact with 3 Gauss points), so
this is the closed-form result without hand-expanded algebra. Hub moments are the centre
spring's: L = -(N_b/2) K_beta beta_1s, M = -(N_b/2) K_beta beta_1c (Padfield section 3.2.1).
Inflow lambda_0 (1 + k_x rbar cos psi): the mean by momentum theory with Glauert's
forward-flight form (Padfield section 3.2.1), lambda_0 = nu, nu = C_T / (2 sqrt(mu^2 + (nu -
mu_z)^2)), solved by Newton from a start that depends on the current state only (so that
f(x, u) is a pure function: a warm start from the previous call made the root found, near the
vortex-ring region, depend on the call history); C_T is linear in Lambda for given controls, so
each Newton step costs a few flops. The fore-aft gradient is Coleman's wake skew,
k_x = tan(chi/2) (``skew_gradient``): the flapping and loads are linear in lambda_1c as in
lambda_0 (a third right-hand side of the harmonic balance); lambda_1c is taken from a first
momentum solve and the second solve carries its effect on C_T. The induced-power factor kappa
(Johnson 1980 sec. 4.1: P_i = kappa T v for non-uniform inflow and tip losses) multiplies the
induced power only, C_Q += (kappa - 1) C_T nu: a non-uniform inflow with the momentum mean
costs more power, but the thrust and its derivatives (Z_w, Z_theta0) follow the mean.
Profile torque gets the radial-flow factor sigma delta/8 (1 + K mu^2) (Johnson 1980
ch. 5 correction; the blade-element integral alone gives K = 1).

Vortex-ring / turbulent-wake region (tail rotor; optional for the main rotor). With mu_z > 0
(flow against the induced flow: descent for the main rotor, sideward flight towards port for
the tail rotor, whose wake goes to port) the momentum solution stops being physical, and at
low edgewise speed Glauert's equation has three roots (its fold lies in X > 1.77, M < 0.61,
with X = mu_z/nu_h, M = mu/nu_h and ``nu_h = sqrt(|C_T|/2)`` the hover inflow), so that a
Newton iteration may jump between branches. There the inflow is ``inflow(C_T, mu, mu_z)``,
a smooth (C1), single-valued function built as follows.

* Axial flow (M = 0): Leishman's empirical curve for the measured induced velocity in the
  vortex-ring and turbulent-wake states (Leishman, Principles of Helicopter Aerodynamics,
  2nd ed., 2006, sec. 2.14): v_i/v_h = k + k1 x + k2 x^2 + k3 x^3 + k4 x^4,
  -2 <= x = V_c/v_h = -X <= 0, k = 1.15, k1 = -1.125, k2 = -1.372, k3 = -1.718,
  k4 = -0.655, taken relative to its hover value k (kappa is applied separately, as for
  momentum theory), so 1 in hover. Past X = 2 a cubic Hermite bridge (value and slope at
  both ends) joins it to momentum theory's windmill brake state
  nu/nu_h = X/2 - sqrt(X^2/4 - 1) at X = 2.5 (its axial momentum solution, Leishman ch. 2),
  used beyond.
* Edgewise flow, by an effective axial velocity: the axial curve G_ax(X) is the inflow
  momentum theory would give with an effective flow through the disc
  lambda_eff = nu_h / G_ax(X) (in the normal working and windmill states lambda_eff is the
  actual ``|nu - mu_z|``), and the edgewise velocity is added to it as in Glauert's form:
  nu_VRS = C_T / (2 sqrt(mu^2 + lambda_eff^2)), i.e. nu_VRS/nu_h = G_ax / sqrt(1 + (M G_ax)^2).
* Blend with Glauert's root g_G (of g^2 ((g - X)^2 + M^2) = 1): nu/nu_h = (1 - w) g_G + w
  nu_VRS/nu_h, w = S((X - 0.1)/0.4) (1 - S((M - 0.7)/0.5)), S the C2 quintic smoothstep.
  So momentum theory holds exactly for descent below 0.1 v_h (hover and its linearisation,
  climb, and the tail rotor in hover and right sideward flight) and for M >= 1.2 (a
  choice: edgewise flow of the order of v_h carries the wake away from the disc, and the
  measured vortex-ring boundaries close at edgewise speeds of that order); Leishman's curve
  holds fully for X >= 0.5, M <= 0.7. The region w > 0 contains the whole fold of Glauert's
  equation, so g_G is unique wherever it is used.

``inflow`` increases with C_T and the rotor's C_T falls with the inflow, so the coupled
equation nu = inflow(C_T(nu), ...) has one root: where the Glauert Newton's root lies
outside the region (w = 0) it is that root; otherwise a bracketed (Illinois regula falsi)
solve finds it. No state is carried between calls.

Tail rotor (Padfield section 3.2.3): thrust only, uniform inflow, no twist,
C_T = (a sigma/2) [theta* (1/3 + mu^2/2) - Lambda/2], with the pitch-flap coupling
theta* = theta_0tr + k3 beta_0 and quasi-steady coning beta_0 = (gamma/lambda_beta^2)
[theta* (1 + mu^2)/8 - Lambda/6].
"""

import math

import numpy as np

from cosim.heli import rotor_kernels as K, shell_kernels, solvers
from cosim.heli.ops import ops
# the vortex-ring axial curve and blend (cosim/heli/vrs.py); the constants are read as rotor's too
from cosim.heli.vrs import VRS_K, VRS_M_FULL, VRS_M_OFF, VRS_X_FULL, VRS_X_ON, VRS_X_WM  # noqa: F401
# the blended inflow of the vortex-ring region and its bracketed root (cosim/heli/vrs.py)
from cosim.heli.vrs import inflow, vrs_inflow as _vrs_inflow, vrs_weight as _vrs_weight  # noqa: F401

def _newton_inflow(ct_a, ct_l, mu, mu_z, kappa, nu, vortex_ring=True):
    """Solve nu = inflow(C_T, mu, mu_z) with C_T = ct_a + ct_l (kappa nu - mu_z).

    First by Newton on Glauert's form nu = C_T / (2 sqrt(mu^2 + (nu - mu_z)^2)); where that
    root lies outside the vortex-ring region it is the answer (Glauert's root is unique
    there, and ``inflow`` is Glauert's form). Otherwise the bracketed solve of the blended
    inflow (``_vrs_inflow``) gives it. With ``vortex_ring=False``, Glauert's root alone."""
    if ops.traced:
        return ops.call(f"newton_inflow_{'vrs' if vortex_ring else 'glauert'}",
                        lambda *a: _newton_inflow_traced(*a, vortex_ring), ct_a, ct_l, mu, mu_z, kappa, nu)
    nu0 = nu
    # _newton_step's loop, compiled (cosim/heli/rotor_kernels.py): the same float operations
    nu, step = K.glauert_root(ct_a, ct_l, mu, mu_z, kappa, nu)
    if not vortex_ring:
        return nu
    ct = ct_a + ct_l * (kappa * nu - mu_z)
    nh = math.sqrt(0.5 * abs(ct))
    if nh > 1e-12 and abs(step) < 1e-12:
        X = (1.0 if ct >= 0.0 else -1.0) * mu_z / nh
        # below VRS_X_ON the weight is 0 without its smoothsteps (their first branch)
        if (X - VRS_X_ON) / (VRS_X_FULL - VRS_X_ON) <= 0.0 or _vrs_weight(X, mu / nh) == 0.0:
            return nu
    # start from Glauert's iterate when it converged (close to the root at the region's
    # edge), else from the state-only start
    return _vrs_inflow(ct_a, ct_l, mu, mu_z, kappa, nu if abs(step) < 1e-12 else nu0)


def _newton_step(ct_a, ct_l, mu, mu_z, kappa, nu):
    """One Newton step on Glauert's form, limited to 0.05 (beyond the hover value a step
    would cross the singular point)."""
    lam = kappa * nu - mu_z
    ct = ct_a + ct_l * lam
    dm = nu - mu_z
    s2 = mu * mu + dm * dm
    if ops.traced:
        w = ops.where
        s = w(s2 > 1e-12, lambda: ops.sqrt(s2), lambda: 1e-6)
        g = nu - ct / (2.0 * s)
        dg = 1.0 - kappa * ct_l / (2.0 * s) + ct * dm / w(s2 > 1e-12, lambda: 2.0 * s * s2, lambda: 2e-18)
        step = g / dg
        return w(ops.fabs(step) > 0.05, lambda: ops.copysign(0.05, step), lambda: step)
    # the same with Python branches: this runs some 40 times per f(x, u)
    s = math.sqrt(s2) if s2 > 1e-12 else 1e-6
    g = nu - ct / (2.0 * s)
    dg = 1.0 - kappa * ct_l / (2.0 * s) + ct * dm / (2.0 * s * s2 if s2 > 1e-12 else 2e-18)
    step = g / dg
    return math.copysign(0.05, step) if abs(step) > 0.05 else step


def _newton_inflow_traced(ct_a, ct_l, mu, mu_z, kappa, nu, vortex_ring):
    """:func:`_newton_inflow` with the Newton loop frozen once it would have stopped."""
    w = ops.where
    nu0 = nu
    nu, step = solvers.newton_fixed(_newton_step, nu, (ct_a, ct_l, mu, mu_z, kappa))
    if not vortex_ring:
        return nu
    ct = ct_a + ct_l * (kappa * nu - mu_z)
    nh = ops.sqrt(0.5 * ops.fabs(ct))
    converged = ops.fabs(step) < 1e-12
    sg = w(ct >= 0.0, lambda: 1.0, lambda: -1.0)
    outside = w(ops.logical_and(nh > 1e-12, converged),
                lambda: _vrs_weight(sg * mu_z / nh, mu / nh) == 0.0, lambda: 0)
    start = w(converged, lambda: nu, lambda: nu0)
    # the bracketed solve costs some 20 inflow evaluations: only where it is needed
    return ops.branch("vrs_inflow", outside, lambda *a: a[5], _vrs_inflow, ct_a, ct_l, mu, mu_z, kappa,
                      w(outside, lambda: nu, lambda: start))


def skew_gradient(lam_i, lam, mu):
    """Fore-aft gradient lambda_1c of the induced inflow lambda_i (1 + k_x rbar cos psi) in
    hub-wind axes (psi from downwind), Coleman's wake-skew form k_x = tan(chi / 2) with the
    skew angle chi = atan(mu / abs(lambda)) of the flow through the disc (Coleman, Feingold and
    Stempin, NACA WR L-126, 1945; Johnson 1980 sec. 4.2; Padfield 1996 sec. 3.2.1 quotes
    lambda_1c = lambda_0 tan(chi/2) for Helisim). tan(chi/2) = mu / (sqrt(mu^2 + lambda^2)
    + abs(lambda)), which is regular at mu = 0 and tends to mu / (2 lambda_0) near hover: the
    gradient then grows as mu / 2 whatever the thrust, which gives the hover rolling moment
    due to forward speed (L_u) and the pitching moment due to side speed (M_v)."""
    a = ops.fabs(lam)
    return lam_i * mu / (ops.sqrt(mu * mu + a * a) + a)


def _start(ct_a, ct_l, mu_z, kappa):
    """Newton's starting inflow: the hover value for the thrust at zero induced flow."""
    ct0 = ct_a - ct_l * mu_z
    return ops.sqrt(ops.max2(ops.fabs(ct0), 1e-6) / 2.0)


class MainRotor:
    """Quasi-steady main rotor in hub-wind axes (see the module docstring).

    ``vortex_ring`` (off by default) gives it the vortex-ring inflow of the tail rotor: the
    level 1 quick-hop's and side-step's decelerations reach X ~ 1 at M ~ 0.75 on the main
    rotor, where Glauert's root is unique and smooth, and the presets are kept as flown."""

    def __init__(self, geom, kappa=1.0, k_profile=4.65, n_psi=8, n_r=3, vortex_ring=False,
                 skew_gradient=True):
        self.g = geom
        self.vortex_ring = bool(vortex_ring)
        self.skew_gradient = bool(skew_gradient)
        self.kappa = float(kappa)
        self.k_profile = float(k_profile)
        psi = 2.0 * np.pi * np.arange(n_psi) / n_psi
        xg, wg = np.polynomial.legendre.leggauss(n_r)
        r = 0.5 * (xg + 1.0)
        wr = 0.5 * wg
        P, Rr = np.meshgrid(psi, r, indexing="ij")
        W = np.outer(np.full(n_psi, 1.0 / n_psi), wr)
        self._s = np.sin(P).ravel()
        self._c = np.cos(P).ravel()
        self._r = Rr.ravel()
        self._w = W.ravel()
        s, c, rr, w = self._s, self._c, self._r, self._w
        self._proj = np.vstack([w * rr, 2.0 * w * rr * c, 2.0 * w * rr * s])
        self._cc = c * c
        self._sc = s * c
        self._rs = rr * s
        self._rc = rr * c
        # the blade's built-in twist at the quadrature points: the same product loads formed
        self._tr = geom.twist_rad * rr
        self._consts = (s, c, rr, w, self._rs, -self._rs, self._rc, self._cc, self._sc, self._proj, self._tr)
        # loads' numeric form: its elementwise work in place in one array (cosim/heli/rotor_kernels.py)
        self._fast = (s, c, rr, w, self._proj, self._tr)
        self._make_rows()
        self._solidity = geom.solidity
        # rho is fixed for a model: the Lock number's factor and C_T's sigma a / 2 per density
        self._per_rho = {}

    def _make_rows(self):
        """The numeric form's working array (``rotor_kernels.ROWS`` rows) and the views of it
        that its BLAS calls read, made once (laid out as the numpy form's arrays were)."""
        s, c, rr, w, proj, tr = self._fast
        buf = self._rows = np.zeros((K.ROWS, s.size))
        K.constant_rows(buf, s, c, rr, tr)
        uTW = buf[K.UTW:K.UTW + 3]
        self._views = (uTW, uTW.T, buf[K.UT2T:K.UT2T + 3].T, buf[K.UT2T], buf[K.UTP], buf[K.UT], buf[K.UTRC],
                       buf[K.W:K.W + 3], buf[K.EX], buf[K.EY], buf[K.DR])
        A = self._balance = np.zeros((6, 3))
        self._balance_views = (A[:3], A[3:])
        self._scalars = np.zeros(8)  # shell_kernels.inflow_flap's results: the flapping first
        self._beta = self._scalars[:3]

    def __getstate__(self):
        # the views alias the working array: a copy makes its own
        state = dict(self.__dict__)
        for name in ("_rows", "_views", "_balance", "_balance_views", "_scalars", "_beta"):
            del state[name]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._make_rows()

    def loads(self, mu, mu_z, pbar, qbar, th0, th1s, th1c, omega, rho):
        """Non-dimensional hub-wind loads.

        Returns (CX, CY, CT, CQ, beta0, beta1c, beta1s, lambda0); controls and rates in
        hub-wind axes (rad, rates on Omega).

        Traced, this is :meth:`loads_generic`. Numeric, it is its fast form, the same
        operations on the same values in the same order (tests/test_heli_fastpath.py holds the
        two equal bit for bit): its elementwise work in compiled kernels on an array the
        rotor owns (:mod:`cosim.heli.rotor_kernels`, IEEE operations without contraction, so
        ``array * scalar`` for ``scalar * array`` and ``a + b`` for ``b + a`` are exact), every
        dot product numpy's ``ndarray.dot``, which reaches the same BLAS call as ``@`` for
        these shapes (ddot, dgemv, dgemm with the same arguments and strides), the 3x3 solve
        the gufunc ``np.linalg.solve`` calls (without its wrappers' 6 us; a singular matrix
        raises its LinAlgError), the scalars between the solve and the integrands compiled too
        (:func:`cosim.heli.shell_kernels.inflow_flap`). Not for two threads at once on one
        rotor (they would share its working arrays).
        """
        if ops.traced:
            return self.loads_generic(mu, mu_z, pbar, qbar, th0, th1s, th1c, omega, rho)
        w, proj = self._fast[3:5]
        uTW, uTW_T, F_T, uT2t, uTp, uT, uTrc, W, ex, ey, dr = self._views
        per_rho = self._per_rho.get(rho)
        if per_rho is None:
            per_rho = self._per_rho[rho] = (0.5 * self.g.lock(rho), 0.5 * self._solidity * self.g.lift_slope)
        half_gamma, k = per_rho
        g = self.g
        lb2 = 1.0 + g.flap_spring / (g.flap_inertia * omega ** 2)  # g.lambda_beta2(omega)
        # rows W = [mu c, mu cc - rs, mu sc + rc], uT = mu s + r, upq = -(pbar rs + qbar rc),
        # theta and their products uT W, uT uT theta, uT upq, uT rc
        K.flap_rows(self._rows, mu, pbar, qbar, th0, th1s, th1c)
        G = proj.dot(uTW_T)
        F = proj.dot(F_T)  # proj @ [uT2t, uTp, uT].T
        # M = half_gamma G + diag(lb2, lb2 - 1, lb2 - 1) and the right-hand sides
        # half_gamma (F0 - F1) + (0, 2 pbar, -2 qbar), -half_gamma F2, -half_gamma proj uTrc
        K.balance(self._balance, G, F, proj.dot(uTrc), half_gamma, lb2, pbar, qbar)
        # np.linalg.solve itself (its gufunc is numpy's private module): a singular matrix raises here
        sol = ops.solve(*self._balance_views)
        s0, s1, s2 = sol.T
        TW = uTW.dot(w)
        # C_T's parts, the inflow and its skew, the flapping, C_T and delta: compiled
        # (cosim/heli/shell_kernels.py), the dot products numpy's
        sc = self._scalars
        shell_kernels.inflow_flap(sc, sol, k, w.dot(uT2t), w.dot(uTp), w.dot(uT), TW.dot(s0), TW.dot(s1),
                                  w.dot(uTrc), TW.dot(s2), mu, mu_z, self.skew_gradient, self.vortex_ring,
                                  g.delta0, g.delta2, 2.0)
        b0, b1c, b1s, nu, lam1c, lam, ct, delta = sc.tolist()
        # rows bl c - d s, -bl s - d c, d r with uP = rc lam1c + lam + upq + beta W,
        # ell = uT2t - uP uT, d = uP uT theta - uP uP + uT (delta / a) uT, bl = (b0 + b1c c + b1s s) ell
        K.load_rows(self._rows, self._beta.dot(W), lam, lam1c, b0, b1c, b1s, delta / g.lift_slope)
        cx = k * float(w.dot(ex))
        cy = k * float(w.dot(ey))
        cq = (k * float(w.dot(dr)) + self._solidity * delta / 8.0 * (self.k_profile - 1.0) * mu * mu
              + (self.kappa - 1.0) * ct * nu)
        return cx, cy, ct, cq, b0, b1c, b1s, nu

    def loads_generic(self, mu, mu_z, pbar, qbar, th0, th1s, th1c, omega, rho):
        """:meth:`loads` written once for both backends (``ops``): traced, it gives the
        nonlinear FMU's expression graph; numeric, the same numbers as :meth:`loads`."""
        g = self.g
        consts = self._consts
        if ops.traced:
            consts = tuple(ops.const(a) for a in consts)
        s, c, r, w, rs, nrs, rc, cc, sc, proj, tr = consts  # nrs = -rs, negated once
        lb2 = g.lambda_beta2(omega)
        # pure functions of rho (and the geometry), computed once per density
        per_rho = self._per_rho.get(rho) if not ops.traced else None
        if per_rho is None:
            per_rho = (0.5 * g.lock(rho), 0.5 * g.solidity * g.lift_slope)
            if not ops.traced:
                self._per_rho[rho] = per_rho
        half_gamma, k = per_rho
        S = ops.scalar
        uT = r + mu * s
        W = ops.rows([mu * c, nrs + mu * cc, rc + mu * sc])
        upq = -(pbar * rs + qbar * rc)
        theta = th0 + tr + th1c * c + th1s * s
        uTW = ops.bmul(uT, W)
        uT2t = uT * uT * theta
        uTp = uT * upq
        G = ops.mm(proj, uTW.T)
        F = ops.mm(proj, ops.rows([uT2t, uTp, uT]).T)
        M = half_gamma * G
        M[0, 0] += lb2
        M[1, 1] += lb2 - 1.0
        M[2, 2] += lb2 - 1.0
        uTrc = uT * rc
        rhs = ops.empty(3, 3)
        rhs[:, 0] = half_gamma * (F[:, 0] - F[:, 1])
        rhs[1, 0] += 2.0 * pbar
        rhs[2, 0] -= 2.0 * qbar
        rhs[:, 1] = -half_gamma * F[:, 2]
        rhs[:, 2] = -half_gamma * ops.dot(proj, uTrc)
        sol = ops.solve(M, rhs)
        TW = ops.dot(uTW, w)
        # scalars as floats (the same doubles as numpy's scalars, cheaper to compute with)
        t_theta, t_pq, t_l = S(ops.dot(w, uT2t)), S(ops.dot(w, uTp)), S(ops.dot(w, uT))
        ct_a = k * (t_theta - t_pq - S(ops.dot(TW, sol[:, 0])))
        ct_l = k * (-t_l - S(ops.dot(TW, sol[:, 1])))
        # columns: loads per unit of the uniform inflow (1) and of its fore-aft gradient (2)
        ct_c = k * (-S(ops.dot(w, uTrc)) - S(ops.dot(TW, sol[:, 2])))
        # the mean inflow is the momentum value; kappa corrects the induced power only (below)
        kap = 1.0
        nu = _newton_inflow(ct_a, ct_l, mu, mu_z, kap, _start(ct_a, ct_l, mu_z, kap), self.vortex_ring)

        def skewed():
            # wake-skew gradient from the first solve; the second solve carries its (small,
            # through the flapping) effect on the thrust, so that C_T and nu satisfy momentum
            l1c = skew_gradient(kap * nu, kap * nu - mu_z, mu)
            ca_ = ct_a + ct_c * l1c
            return l1c, ca_, _newton_inflow(ca_, ct_l, mu, mu_z, kap, _start(ca_, ct_l, mu_z, kap),
                                            self.vortex_ring)

        lam1c = 0.0
        if self.skew_gradient:
            lam1c, ct_a, nu = ops.where(mu > 0.0, skewed, lambda: (lam1c, ct_a, nu))
        lam = kap * nu - mu_z
        beta = sol[:, 0] + sol[:, 1] * lam + sol[:, 2] * lam1c
        ct = ct_a + ct_l * lam
        uP = lam + lam1c * rc + upq + ops.vecmat(beta, W)
        ell = uT2t - uP * uT
        delta = g.delta0 + g.delta2 * ct * ct
        d = uP * uT * theta - uP * uP + (delta / g.lift_slope) * uT * uT
        b0, b1c, b1s = S(beta[0]), S(beta[1]), S(beta[2])
        bpsi = b0 + b1c * c + b1s * s
        bl = bpsi * ell
        cx = k * S(ops.dot(w, bl * c - d * s))
        cy = k * S(ops.dot(w, -bl * s - d * c))
        cq = (k * S(ops.dot(w, r * d)) + g.solidity * delta / 8.0 * (self.k_profile - 1.0) * mu * mu
              + (self.kappa - 1.0) * ct * nu)
        return cx, cy, ct, cq, b0, b1c, b1s, nu


class TailRotor:
    """Thrust-only tail rotor with pitch-flap coupling (see the module docstring)."""

    def __init__(self, geom, k3, k_profile=4.65, vortex_ring=True):
        self.g = geom
        self.vortex_ring = bool(vortex_ring)
        self.k3 = float(k3)
        self.k_profile = float(k_profile)
        self._per_rho = {}
        self._solidity = geom.solidity

    def per_rho(self, rho):
        """(Lock number, sigma a / 2) at air density ``rho`` (kg/m^3): what :meth:`loads` uses."""
        return self.g.lock(rho), 0.5 * self._solidity * self.g.lift_slope

    def loads(self, mu, mu_z, th0, omega, rho):
        """Returns (CT, CQ, beta0, lambda0) of the tail rotor (non-dimensional on its own
        Omega R and disc area)."""
        g = self.g
        per_rho = self._per_rho.get(rho) if not ops.traced else None
        if per_rho is None:  # pure functions of rho, once per density (as in MainRotor.loads)
            per_rho = (g.lock(rho), 0.5 * self._solidity * g.lift_slope)
            if not ops.traced:
                self._per_rho[rho] = per_rho
        lock, k = per_rho
        gl = lock / (1.0 + g.flap_spring / (g.flap_inertia * omega ** 2))  # g.lambda_beta2(omega)
        mu2 = mu * mu
        den = 1.0 - self.k3 * gl * (1.0 + mu2) / 8.0
        th_a = th0 / den
        th_l = -self.k3 * gl / 6.0 / den
        ct_a = k * th_a * (1.0 / 3.0 + 0.5 * mu2)
        ct_l = k * (th_l * (1.0 / 3.0 + 0.5 * mu2) - 0.5)
        start = (math.sqrt(max(abs(ct_a - ct_l * mu_z), 1e-6) / 2.0) if not ops.traced
                 else _start(ct_a, ct_l, mu_z, 1.0))
        nu = _newton_inflow(ct_a, ct_l, mu, mu_z, 1.0, start, self.vortex_ring)
        lam = nu - mu_z
        ct = ct_a + ct_l * lam
        th_star = th_a + th_l * lam
        beta0 = gl * (th_star * (1.0 + mu2) / 8.0 - lam / 6.0)
        delta = g.delta0 + g.delta2 * ct * ct
        cq = ct * lam + self._solidity * delta / 8.0 * (1.0 + self.k_profile * mu2)
        return ct, cq, beta0, nu
