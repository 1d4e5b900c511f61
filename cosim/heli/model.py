"""The nonlinear six-degree-of-freedom helicopter: ``Helicopter.f(x, u) -> xdot``.

State x = [u v w p q r phi theta psi Omega Q_E] (m/s, rad/s, rad, rad/s, N m): body-axis
velocities and rates (x forward, y starboard, z down), Euler angles, rotor speed and engine
torque referred to the main rotor. Controls u = [theta_0 theta_1s theta_1c theta_0tr] (rad):
main-rotor root collective, longitudinal and lateral cyclic (blade pitch
theta_0 + theta_1s sin psi + theta_1c cos psi, psi from the rear in the direction of rotation,
anticlockwise from above) and tail-rotor collective (positive thrust to starboard).

Rigid body (Padfield 1996 section 3.1, Euler's equations in body axes), full inertia tensor with I_xz:
    m (du/dt + q w - r v) = X - m g sin(theta), etc.;  J domega/dt = M - omega x J omega;
    dphi/dt = p + (q sin phi + r cos phi) tan theta, dtheta/dt = q cos phi - r sin phi,
    dpsi/dt = (q sin phi + r cos phi) / cos theta.

Numeric evaluations run the main rotor's loads (:meth:`MainRotor.loads`, numpy's BLAS calls)
and everything after them compiled in one call (:func:`cosim.heli.shell_kernels.after_rotor`),
the same doubles as the Python form written for both backends (tests/test_heli_shell.py), which
computes what the compiled form refuses (a state that is not finite, pitch at +-90 deg).
"""

from dataclasses import dataclass
import math

import numpy as np

from cosim.axes import CONTROLS, STATE_UNITS, STATES  # noqa: F401 - re-exported by cosim.heli
from cosim.errors import CosimError
from cosim.heli.aircraft import Aircraft, load_aircraft, rotor_geometry, table
from cosim.heli import shell_kernels
from cosim.heli.airframe import Fuselage, Surface
from cosim.heli.atmosphere import isa_density
from cosim.heli.ops import ops
from cosim.heli.powerplant import Engine
from cosim.heli.rotor import MainRotor, TailRotor


_F64 = np.dtype(np.float64)


def _floats(a, n):
    """The first n entries of ``a`` as Python floats: ``float(a[i])`` (``tolist`` gives the
    same doubles for a float64 array, at less cost)."""
    if type(a) is np.ndarray and a.dtype is _F64:
        return a[:n].tolist()
    return list(map(float, a[:n]))


@dataclass
class Loads:
    """A breakdown of the loads at one (x, u): forces (N), moments (N m) in body axes about
    the CG, rotor quantities in the rotor's own hub-wind axes."""

    force_N: np.ndarray
    moment_Nm: np.ndarray
    main_rotor_thrust_N: float
    main_rotor_torque_Nm: float
    main_rotor_power_W: float
    tail_rotor_thrust_N: float
    tail_rotor_torque_Nm: float
    tail_rotor_power_W: float
    beta_0: float
    beta_1c: float
    beta_1s: float
    lambda_0: float
    mu: float
    tail_beta_0: float


class Helicopter:
    """Lynx-class nonlinear flight model (see the module docstring and cosim/heli/rotor.py).

    Parameters
    ----------
    aircraft : None, path or Aircraft
        Aircraft data; None reads cosim/data/lynx.json.
    altitude_m : float
        ISA altitude, which sets the air density.
    rotor_rates : {"shaft", "body"}
        The angular velocity the main rotor's flapping sees. ``"shaft"`` (default): the body
        rates projected on the tilted shaft, p_s = p cos(gamma_s) + r sin(gamma_s), q_s = q, so
        that a yaw rate swings the tilted shaft's axis and the disc lags it: a rolling moment
        L_r = sin(gamma_s) cos(gamma_s) L_p,shaft (about -1700 N m s for the Lynx in hover).
        ``"body"``: p_s = p, the rotor sees no yaw rate, as in Padfield's Helisim, whose
        published Lynx derivatives have X_r = Z_r = M_r = 0 exactly at 0, 40 and 80 kt while
        X_p, Z_p, M_p are not, and whose L_r / N_r is the tail rotor's -h_T / l_T (see
        cosim/data/lynx_derivatives.json, ``model_form``). The forces and moments are carried
        from the shaft to the body axes in both.
    """

    ROTOR_RATES = ("shaft", "body")

    def __init__(self, aircraft=None, altitude_m=0.0, rotor_rates="shaft"):
        if rotor_rates not in self.ROTOR_RATES:
            raise CosimError(f"rotor_rates must be one of {', '.join(self.ROTOR_RATES)}, got {rotor_rates!r}")
        self.rotor_rates = rotor_rates
        self._yaw_rate_on_shaft = rotor_rates == "shaft"
        ac = aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)
        self.aircraft = ac
        g = lambda k: float(ac.get(k))
        self.altitude_m = float(altitude_m)
        self.g = g("constants.g_m_s2")
        self.rho = isa_density(self.altitude_m, rho0=g("constants.rho0_kg_m3"), T0_K=g("constants.T0_K"),
                               lapse_K_per_m=g("constants.lapse_K_per_m"),
                               R_J_kgK=g("constants.R_J_kgK"), g_m_s2=self.g)
        self.mass_kg = g("mass.mass_kg")
        Ixx, Iyy, Izz, Ixz = (g(f"mass.{k}_kgm2") for k in ("Ixx", "Iyy", "Izz", "Ixz"))
        self.J = np.array([[Ixx, 0.0, -Ixz], [0.0, Iyy, 0.0], [-Ixz, 0.0, Izz]])
        self._Jinv = np.linalg.inv(self.J)
        # the entries that f uses, as floats (the same doubles; they also multiply CasADi symbols)
        self._Ji = tuple(float(self._Jinv[i, j]) for i, j in ((0, 0), (0, 2), (1, 1), (2, 0), (2, 2)))
        self._Jl = (Ixx, Iyy, Izz, Ixz)
        kp = g("main_rotor.profile_radial_flow_factor")
        self.mr_geom = rotor_geometry(ac, "main_rotor")
        self.tr_geom = rotor_geometry(ac, "tail_rotor")
        # the geometry's derived constants that the loads use, once (the same doubles)
        self._mr_area, self._tr_area = self.mr_geom.area_m2, self.tr_geom.area_m2
        self._half_k = 0.5 * self.mr_geom.blades * self.mr_geom.flap_spring
        self.main_rotor = MainRotor(self.mr_geom, kappa=g("main_rotor.induced_power_factor"), k_profile=kp)
        self.tail_rotor = TailRotor(self.tr_geom, k3=g("tail_rotor.pitch_flap_k3"), k_profile=kp)
        self.gamma_s = g("main_rotor.shaft_tilt_fwd_rad")
        self._cs, self._ss = math.cos(self.gamma_s), math.sin(self.gamma_s)
        self.xh = -g("main_rotor.hub_aft_of_cg_m")
        self.zh = -g("main_rotor.hub_above_cg_m")
        self.xt = -g("tail_rotor.aft_of_cg_m")
        self.zt = -g("tail_rotor.above_cg_m")
        self.gear_tr = g("tail_rotor.gear_ratio")
        # the fin in the tail rotor's slipstream takes part of its thrust back (blockage
        # factor F_T = 1 - k S_fin / (pi R_T^2), Padfield 1996 sec. 3.2.3 form); torque is not
        # affected
        self.fin_blockage = 1.0 - g("tail_rotor.fin_blockage_coefficient") * g("fin.area_m2") / self.tr_geom.area_m2
        self.fuselage = Fuselage(ac, table)
        self.tailplane = Surface(ac, "tailplane", "xz")
        self.fin = Surface(ac, "fin", "xy")
        self.engine = Engine(ac)
        self.omega_nominal = self.engine.omega_i
        self._shell = self.shell_constants()
        self._E = np.empty((3, 3))  # L_EB as the compiled f leaves it (augmented_f)

    def shell_constants(self):
        """The constants of :func:`cosim.heli.shell_kernels.after_rotor` (the same doubles as the
        attributes the Python form reads): ``(constants in C_NAMES order, the fuselage's alpha
        tables, its beta tables)``, rows of abscissae then ordinates."""
        tr, tg, fu, mg, e = self.tail_rotor, self.tr_geom, self.fuselage, self.mr_geom, self.engine
        v = [self.rho, mg.radius_m, self._mr_area, self._half_k, self._cs, self._ss, self.xh, self.zh,
             self.gear_tr, tg.radius_m, self.xt, self.zt, self._tr_area, self.fin_blockage, *tr.per_rho(self.rho),
             tg.flap_spring, tg.flap_inertia, tr.k3, tg.delta0, tg.delta2, tg.solidity, tr.k_profile,
             1.0 if tr.vortex_ring else 0.0, fu.Sp, fu.Ss, fu.l, fu.xa, fu.za]
        for s in (self.tailplane, self.fin):
            v += [s.x, s.z, s.S, s.a, s.i0, s.clmax, s.d0, s.d1, s.d2]
        # 2.0 read at run time: x ** 2 as CPython computes it, pow (see cosim/heli/vrs_kernels.py)
        v += [self.mass_kg, self.g, *self._Jl, *self._Ji, e.inertia, e.k3, e.tau, e.omega_i, 2.0]
        if len(v) != len(shell_kernels.C_NAMES) or (self.tailplane.plane, self.fin.plane) != ("xz", "xy"):
            raise CosimError("the compiled flight model does not match Helicopter's constants")
        return (np.array(v, dtype=float), np.array([fu.cd_a.x, fu.cd_a.y, fu.cm_a.y]),
                np.array([fu.cd_b.x, fu.cd_b.y, fu.cy_b.y, fu.cl_b.y, fu.cn_b.y]))

    # ------------------------------------------------------------------ loads
    def _loads(self, x, ctrl):
        if ops.traced:
            return self._loads_at(*(x[i] for i in range(6)), x[9], *(ctrl[i] for i in range(4)))
        u, v, w, p, q, r, _, _, _, om = _floats(x, 10)
        if om <= 1.0:
            raise CosimError(f"rotor speed {om:.3g} rad/s: the rotor has stopped")
        return self._loads_at(u, v, w, p, q, r, om, *_floats(ctrl, 4))

    def _main_rotor_at(self, u, v, w, p, q, r, om, t0, t1s, t1c):
        """The main rotor's hub-wind direction (cw, sw), mu and loads (MainRotor.loads)."""
        OR = om * self.mr_geom.radius_m
        # ---- main rotor: body -> shaft -> hub-wind
        xh, zh = self.xh, self.zh
        uh, vh, wh = u + q * zh, v + r * xh - p * zh, w - q * xh
        cs, ss = self._cs, self._ss
        us, ws = cs * uh + ss * wh, -ss * uh + cs * wh
        vs = vh
        # the yaw rate's component about the tilted shaft's x axis (see rotor_rates)
        ps = cs * p + ss * r if self._yaw_rate_on_shaft else p
        qs = q
        vxy = ops.hypot(us, vs)
        if ops.traced:
            cw, sw = ops.where(vxy > 1e-9, lambda: (us / vxy, vs / vxy), lambda: (1.0, 0.0))
        else:  # the same branch without closures
            cw, sw = (us / vxy, vs / vxy) if vxy > 1e-9 else (1.0, 0.0)
        mu, mu_z = vxy / OR, ws / OR
        phw, qhw = cw * ps + sw * qs, -sw * ps + cw * qs
        th1c_hw = t1c * cw - t1s * sw
        th1s_hw = t1s * cw + t1c * sw
        return (cw, sw, mu) + self.main_rotor.loads(mu, mu_z, phw / om, qhw / om, t0, th1s_hw, th1c_hw, om,
                                                    self.rho)

    def _loads_at(self, u, v, w, p, q, r, om, t0, t1s, t1c, t0tr):
        return self._loads_after(u, v, w, p, q, r, om, t0tr,
                                 *self._main_rotor_at(u, v, w, p, q, r, om, t0, t1s, t1c))

    def _loads_after(self, u, v, w, p, q, r, om, t0tr, cw, sw, mu, cx, cy, ct, cq, b0, b1c, b1s, lam0):
        """_loads_at's part after the main rotor's loads (:meth:`_main_rotor_at`)."""
        rho = self.rho
        R = self.mr_geom.radius_m
        OR = om * R
        xh, zh = self.xh, self.zh
        cs, ss = self._cs, self._ss
        f0 = rho * self._mr_area * OR * OR
        Xw, Yw, Zw = f0 * cx, f0 * cy, -f0 * ct
        half_k = self._half_k
        Lw, Mw = -half_k * b1s, -half_k * b1c
        Q_R = f0 * R * cq
        Xs, Ys = cw * Xw - sw * Yw, sw * Xw + cw * Yw
        Ls, Ms = cw * Lw - sw * Mw, sw * Lw + cw * Mw
        Zs = Zw
        X = cs * Xs - ss * Zs
        Y = Ys
        Z = ss * Xs + cs * Zs
        # rotor torque reaction on the fuselage is +Q_R about the shaft z (down) axis
        L = cs * Ls - ss * Q_R + (-zh * Y)
        M = Ms + (zh * X - xh * Z)
        N = ss * Ls + cs * Q_R + (xh * Y)
        # ---- tail rotor: net side force (thrust less fin blockage) along +y at (xt, 0, zt)
        tg = self.tr_geom
        omt = om * self.gear_tr
        ORt = omt * tg.radius_m
        xt, zt = self.xt, self.zt
        ut, vt, wt = u + q * zt, v + r * xt - p * zt, w - q * xt
        mut = ops.hypot(ut, wt) / ORt
        ctt, cqt, bt0, _ = self.tail_rotor.loads(mut, -vt / ORt, t0tr, omt, rho)
        f0t = rho * self._tr_area * ORt * ORt
        T_T = f0t * ctt * self.fin_blockage
        Q_T = f0t * tg.radius_m * cqt
        Y += T_T
        L += -zt * T_T
        N += xt * T_T
        # ---- airframe, added part by part in this order
        X0, Y0, Z0, L0, M0, N0 = self.fuselage.loads(u, v, w, rho)
        X1, Y1, Z1, L1, M1, N1 = self.tailplane.loads(u, v, w, p, q, r, rho)
        X2, Y2, Z2, L2, M2, N2 = self.fin.loads(u, v, w, p, q, r, rho)
        X = X + X0 + X1 + X2
        Y = Y + Y0 + Y1 + Y2
        Z = Z + Z0 + Z1 + Z2
        L = L + L0 + L1 + L2
        M = M + M0 + M1 + M2
        N = N + N0 + N1 + N2
        return (X, Y, Z, L, M, N, Q_R, Q_T, f0 * ct, T_T, b0, b1c, b1s, lam0, mu, bt0)

    # ------------------------------------------------------------------ public
    def f(self, x, u):
        """State derivative (11,) for state x (11,) and controls u (4,), see the module docstring."""
        if ops.traced:
            X, Y, Z, L, M, N, Q_R, Q_T = self._loads(x, u)[:8]
            uu, v, w, p, q, r, phi, th = (x[i] for i in range(8))
            return self._rigid_body(uu, v, w, p, q, r, phi, th, x[9], x[10], X, Y, Z, L, M, N, Q_R, Q_T)
        out = np.empty(11)
        self._f_into(out, x, u)
        return out

    def augmented_f(self, X, u):
        """``[f(x, u), L_EB(phi, theta, psi) (u, v, w)]`` (14,) for ``X = [x (11), ...]``: the
        derivative of the state and of the earth-axis position that the inverse simulation
        integrates (:func:`cosim.inverse.augmented_derivative`, the same doubles)."""
        out = np.empty(14)
        if not self._f_into(out, X[:11], u):
            shell_kernels.earth_from_body(self._E, float(X[6]), float(X[7]), float(X[8]))
        # numpy's dgemv, as earth_from_body(...).dot(x[:3]) calls it
        self._E.dot(X[:3], out=out[11:])
        return out

    def _f_into(self, out, x, u):
        """f(x, u) into ``out[:11]``; True if compiled (cosim/heli/shell_kernels.py), which also
        leaves L_EB(phi, theta, psi) in ``self._E``; False if by the Python form."""
        uu, v, w, p, q, r, phi, th, psi, om, qe = _floats(x, 11)
        if om <= 1.0:
            raise CosimError(f"rotor speed {om:.3g} rad/s: the rotor has stopped")
        t0, t1s, t1c, t0tr = _floats(u, 4)
        # the main rotor as in _loads_at, the rest compiled where it can be (hypot and ** are
        # CPython's own: computed here), else the Python form
        main = self._main_rotor_at(uu, v, w, p, q, r, om, t0, t1s, t1c)
        cw, sw, _, cx, cy, ct, cq, _, b1c, b1s, _ = main
        xt, zt = self.xt, self.zt
        if shell_kernels.after_rotor(out, *self._shell, self._E, uu, v, w, p, q, r, phi, th, psi, om, qe, t0tr,
                                     cw, sw, cx, cy, ct, cq, b1c, b1s, math.hypot(uu + q * zt, w - q * xt),
                                     (om * self.gear_tr) ** 2):
            return True
        loads = self._loads_after(uu, v, w, p, q, r, om, t0tr, *main)[:8]
        out[:11] = self._rigid_body(uu, v, w, p, q, r, phi, th, om, qe, *loads)
        return False

    def _rigid_body(self, uu, v, w, p, q, r, phi, th, om, qe, X, Y, Z, L, M, N, Q_R, Q_T):
        """The state derivative from the loads (the rigid body and the engine)."""
        m, g = self.mass_kg, self.g
        sph, cph = ops.sin(phi), ops.cos(phi)
        sth, cth = ops.sin(th), ops.cos(th)
        if not ops.traced and abs(cth) < 1e-6:
            raise CosimError("pitch attitude at +-90 deg: Euler angles are singular")
        Ixx, Iyy, Izz, Ixz = self._Jl
        # omega x J omega with J = [[Ixx,0,-Ixz],[0,Iyy,0],[-Ixz,0,Izz]]
        h0 = Ixx * p - Ixz * r
        h1 = Iyy * q
        h2 = -Ixz * p + Izz * r
        m0 = L - (q * h2 - r * h1)
        m1 = M - (r * h0 - p * h2)
        m2 = N - (p * h1 - q * h0)
        J00, J02, J11, J20, J22 = self._Ji
        dp = J00 * m0 + J02 * m2
        dq = J11 * m1
        dr = J20 * m0 + J22 * m2
        dom, dqe = self.engine.rates(om, qe, Q_R + self.gear_tr * Q_T)
        tq = q * sph + r * cph
        return ops.vector([
            X / m - g * sth - (q * w - r * v),
            Y / m + g * cth * sph - (r * uu - p * w),
            Z / m + g * cth * cph - (p * v - q * uu),
            dp, dq, dr,
            p + tq * sth / cth,
            q * cph - r * sph,
            tq / cth,
            dom, dqe])

    def loads(self, x, u):
        """The force and moment breakdown at (x, u) as a :class:`Loads`."""
        (X, Y, Z, L, M, N, Q_R, Q_T, T, T_T, b0, b1c, b1s, lam0, mu, bt0) = self._loads(x, u)
        om = float(x[9])
        return Loads(force_N=np.array([X, Y, Z]), moment_Nm=np.array([L, M, N]),
                     main_rotor_thrust_N=T, main_rotor_torque_Nm=Q_R, main_rotor_power_W=Q_R * om,
                     tail_rotor_thrust_N=T_T, tail_rotor_torque_Nm=Q_T,
                     tail_rotor_power_W=Q_T * om * self.gear_tr, beta_0=b0, beta_1c=b1c, beta_1s=b1s,
                     lambda_0=lam0, mu=mu, tail_beta_0=bt0)

    def power_W(self, x, u):
        """Shaft power (W) that the rotors absorb: main rotor plus tail rotor, Q Omega."""
        ld = self.loads(x, u)
        return ld.main_rotor_power_W + ld.tail_rotor_power_W

    def trim(self, speed_kt, sideslip_deg=0.0, climb_deg=0.0, track_deg=0.0, guess=None):
        """Trim at a flight condition; see :func:`cosim.heli.trim.trim`."""
        from cosim.heli.trim import trim
        return trim(self, speed_kt, sideslip_deg=sideslip_deg, climb_deg=climb_deg,
                    track_deg=track_deg, guess=guess)

    def linearise(self, trim_result):
        """(A, B) about a trim; see :func:`cosim.heli.linear.linearise`."""
        from cosim.heli.linear import linearise
        return linearise(self, trim_result)
