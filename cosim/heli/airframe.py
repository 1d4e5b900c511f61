"""Fuselage, tailplane and fin loads in body axes (x forward, y starboard, z down).

Fuselage (Padfield 1996 section 3.3; tables of cosim/data/lynx.json after NASA TM-104000):
drag D = q (S_p C_D(alpha) + S_s C_Dbeta(beta)) along the relative wind, side force
Y = q S_s C_Y(beta), moments (q S_s l C_l(beta), q S_p l C_m(alpha), q S_s l C_n(beta)) plus
the moment of the force applied at the aerodynamic centre; alpha = atan2(w, u),
beta = asin(v / V). Rotor downwash on the airframe is not modelled.

Tailplane and fin (Padfield sections 3.4-3.5): lift curve C_L = C_Lmax tanh(a alpha / C_Lmax)
(linear slope a at small incidence, smooth saturation at C_Lmax so that Newton iterations see
no kinks), drag C_D = d0 + d1 alpha + d2 alpha^2, incidence from the local velocity including
the body rates, v + omega x r.
"""

import bisect
import math

from cosim.heli.ops import ops

_NO_LOADS = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _incidence(n, a):
    """atan2(n, |a|) with the branch on the sign of a (as both loads write it)."""
    if not ops.traced:
        return ops.atan2(n, a) if a >= 0.0 else ops.atan2(n, -a)
    return ops.where(a >= 0.0, lambda: ops.atan2(n, a), lambda: ops.atan2(n, -a))


def _segment(x, v):
    """``(i, t)``: v in segment i of the abscissae x at fraction t, as :class:`Table`'s call
    finds it; ``(0, None)`` or ``(-1, None)`` below or above the table."""
    if v <= x[0]:
        return 0, None
    if v >= x[-1]:
        return -1, None
    i = bisect.bisect_right(x, v) - 1
    return i, (v - x[i]) / (x[i + 1] - x[i])


class Table:
    """Linear interpolation with constant extrapolation; scalar and fast (bisect)."""

    def __init__(self, x, y):
        self.x = [float(v) for v in x]
        self.y = [float(v) for v in y]

    def __call__(self, v):
        x, y = self.x, self.y
        if ops.traced:
            return self._traced(v)
        if v <= x[0]:
            return y[0]
        if v >= x[-1]:
            return y[-1]
        i = bisect.bisect_right(x, v) - 1
        t = (v - x[i]) / (x[i + 1] - x[i])
        return y[i] + t * (y[i + 1] - y[i])

    def _traced(self, v):
        """The same interpolation as a chain of if_else over the segments (x[i] <= v < x[i+1]
        picks segment i, as bisect_right does)."""
        x, y = self.x, self.y
        out = y[-1]
        for i in range(len(x) - 2, -1, -1):
            seg = y[i] + (v - x[i]) / (x[i + 1] - x[i]) * (y[i + 1] - y[i])
            out = ops.where(v < x[i + 1], lambda: seg, lambda: out)
        return ops.where(v <= x[0], lambda: y[0], lambda: out)


class Fuselage:
    def __init__(self, ac, table_fn):
        g = lambda k: float(ac.get(f"fuselage.{k}"))
        self.Sp, self.Ss, self.l = g("area_longitudinal_m2"), g("area_lateral_m2"), g("length_m")
        self.xa, self.za = g("ac_ahead_of_cg_m"), g("ac_below_cg_m")
        self.cd_a = Table(*table_fn(ac, "fuselage.alpha_deg", "fuselage.cd_alpha"))
        self.cm_a = Table(*table_fn(ac, "fuselage.alpha_deg", "fuselage.cm_alpha"))
        self.cd_b = Table(*table_fn(ac, "fuselage.beta_deg", "fuselage.cd_beta"))
        self.cy_b = Table(*table_fn(ac, "fuselage.beta_deg", "fuselage.cy_beta"))
        self.cl_b = Table(*table_fn(ac, "fuselage.beta_deg", "fuselage.cl_beta"))
        self.cn_b = Table(*table_fn(ac, "fuselage.beta_deg", "fuselage.cn_beta"))
        # the numeric loads look each angle up once in the tables that share its abscissae
        assert self.cd_a.x == self.cm_a.x and all(t.x == self.cd_b.x for t in (self.cy_b, self.cl_b, self.cn_b))

    def loads(self, u, v, w, rho):
        """(X, Y, Z, L, M, N) about the CG, N and N m."""
        V2 = u * u + v * v + w * w
        if not ops.traced:  # the same branch, without closures (numeric runs call this often)
            return _NO_LOADS if V2 < 1e-8 else self._loads(u, v, w, rho, V2)
        return ops.where(V2 < 1e-8, lambda: _NO_LOADS, lambda: self._loads(u, v, w, rho, V2))

    def _loads(self, u, v, w, rho, V2):
        if ops.traced:
            V = ops.sqrt(V2)
            alpha = _incidence(w, u)
            beta = ops.asin(ops.clip(v / V, -1.0, 1.0))
            cd_a, cm_a = self.cd_a(alpha), self.cm_a(alpha)
            cd_b, cy_b, cl_b, cn_b = self.cd_b(beta), self.cy_b(beta), self.cl_b(beta), self.cn_b(beta)
        else:  # the same operations: ops' math functions, each angle looked up once
            V = math.sqrt(V2)
            alpha = math.atan2(w, u) if u >= 0.0 else math.atan2(w, -u)
            beta = math.asin(max(-1.0, min(1.0, v / V)))
            i, t = _segment(self.cd_a.x, alpha)
            y1, y2 = self.cd_a.y, self.cm_a.y
            if t is None:
                cd_a, cm_a = y1[i], y2[i]
            else:  # each table's y[i] + t (y[i + 1] - y[i])
                cd_a, cm_a = y1[i] + t * (y1[i + 1] - y1[i]), y2[i] + t * (y2[i + 1] - y2[i])
            i, t = _segment(self.cd_b.x, beta)
            y1, y2, y3, y4 = self.cd_b.y, self.cy_b.y, self.cl_b.y, self.cn_b.y
            if t is None:
                cd_b, cy_b, cl_b, cn_b = y1[i], y2[i], y3[i], y4[i]
            else:
                cd_b, cy_b = y1[i] + t * (y1[i + 1] - y1[i]), y2[i] + t * (y2[i + 1] - y2[i])
                cl_b, cn_b = y3[i] + t * (y3[i + 1] - y3[i]), y4[i] + t * (y4[i + 1] - y4[i])
        q = 0.5 * rho * V2
        D = q * (self.Sp * cd_a + self.Ss * cd_b)
        X = -D * u / V
        Y = -D * v / V + q * self.Ss * cy_b
        Z = -D * w / V
        Lm = q * self.Ss * self.l * cl_b
        Mm = q * self.Sp * self.l * cm_a
        Nm = q * self.Ss * self.l * cn_b
        # force at the aerodynamic centre r = (xa, 0, za): r x F
        xa, za = self.xa, self.za
        Lm += -za * Y
        Mm += za * X - xa * Z
        Nm += xa * Y
        return X, Y, Z, Lm, Mm, Nm


class Surface:
    """A lifting surface: ``plane='xz'`` tailplane (lift in the x-z plane), ``'xy'`` fin."""

    def __init__(self, ac, section, plane):
        g = lambda k: ac.get(f"{section}.{k}")
        self.x = -float(g("aft_of_cg_m"))
        self.z = -float(g("above_cg_m"))
        self.S = float(g("area_m2"))
        self.a = float(g("lift_slope_per_rad"))
        self.i0 = float(g("incidence_rad"))
        self.clmax = float(g("cl_max"))
        self.d0, self.d1, self.d2 = (float(v) for v in g("drag"))
        self.plane = plane
        self._xz = plane == "xz"

    def loads(self, u, v, w, p, q, r, rho):
        x, z = self.x, self.z
        # local velocity v + omega x r, r = (x, 0, z)
        ul = u + q * z
        vl = v + r * x - p * z
        wl = w - q * x
        if self._xz:
            a_, n_ = ul, wl
        else:
            a_, n_ = ul, vl
        V2 = a_ * a_ + n_ * n_
        if not ops.traced:
            return _NO_LOADS if V2 < 1e-8 else self._loads(a_, n_, V2, rho)
        return ops.where(V2 < 1e-8, lambda: _NO_LOADS, lambda: self._loads(a_, n_, V2, rho))

    def _loads(self, a_, n_, V2, rho):
        x, z = self.x, self.z
        if ops.traced:
            V = ops.sqrt(V2)
            alpha = _incidence(n_, a_)
            alpha += self.i0
            cl = self.clmax * ops.tanh(self.a * alpha / self.clmax)
        else:  # the same with the math functions called directly
            V = math.sqrt(V2)
            alpha = (math.atan2(n_, a_) if a_ >= 0.0 else math.atan2(n_, -a_)) + self.i0
            cl = self.clmax * math.tanh(self.a * alpha / self.clmax)
        cd = self.d0 + self.d1 * alpha + self.d2 * alpha * alpha
        qS = 0.5 * rho * V2 * self.S
        # lift perpendicular to the local flow in its plane, drag along it
        fa = qS * (cl * n_ - cd * a_) / V
        fn = qS * (-cl * a_ - cd * n_) / V
        if self._xz:
            X, Y, Z = fa, 0.0, fn
        else:
            X, Y, Z = fa, fn, 0.0
        return X, Y, Z, -z * Y, z * X - x * Z, x * Y
