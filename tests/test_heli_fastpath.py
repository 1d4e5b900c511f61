"""The flight model's numeric fast paths give the numbers of the form written for both backends
(the one that tracing turns into the nonlinear FMU's C), bit for bit, signs of zero included."""

import math

import numpy as np
import pytest

from cosim.heli import Helicopter


def _same(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))


@pytest.fixture(scope="module")
def heli():
    return Helicopter()


def _rotor_inputs(heli, n, seed):
    """Main-rotor arguments at trims from hover to 120 kt, perturbed, with exact zeros mixed in."""
    rng = np.random.default_rng(seed)
    base = []
    for kt in (0.0, 20.0, 60.0, 120.0):
        ld = heli.loads(heli.trim(kt).x, heli.trim(kt).u)
        base.append((ld.mu, 0.01, 0.001, -0.002, 0.2, -0.05, 0.02, heli.omega_nominal, heli.rho))
    out = []
    for i in range(n):
        a = list(base[i % len(base)])
        for j in range(7):
            if rng.random() < 0.5:
                a[j] = a[j] * rng.normal(1.0, 0.5) + rng.normal(0.0, 0.02)
        if rng.random() < 0.3:
            a[rng.integers(7)] = 0.0 if rng.random() < 0.5 else -0.0
        out.append(tuple(a))
    return out


def test_main_rotor_loads_equal_the_generic_form_bit_for_bit(heli):
    rotor = heli.main_rotor
    for args in _rotor_inputs(heli, 3000, 0):
        assert _same(rotor.loads(*args), rotor.loads_generic(*args)), args


def test_main_rotor_loads_equal_the_generic_form_without_skew_or_with_the_vortex_ring(heli):
    from cosim.heli.rotor import MainRotor

    for kw in ({"skew_gradient": False}, {"vortex_ring": True}, {"kappa": 1.13}):
        rotor = MainRotor(heli.mr_geom, k_profile=4.65, **kw)
        for args in _rotor_inputs(heli, 500, 1):
            assert _same(rotor.loads(*args), rotor.loads_generic(*args)), (kw, args)


def test_f_reads_lists_and_other_dtypes_as_floats_of_them(heli):
    """The state and controls are read as ``float(x[i])`` whatever holds them."""
    tr = heli.trim(30.0)
    want = heli.f(tr.x, tr.u)
    assert _same(heli.f(list(tr.x), tuple(tr.u)), want)
    assert _same(heli.f(tr.x.astype(np.longdouble), tr.u.astype(">f8")), want)
    x = np.round(tr.x).astype(int)
    assert _same(heli.f(x, tr.u), heli.f(x.astype(float), tr.u))
    assert all(math.isfinite(v) for v in heli.f(x, tr.u))


def test_fuselage_looks_each_angle_up_as_each_table_does(heli):
    """The numeric fuselage loads find each angle's segment once for all the tables on its
    abscissae: the same numbers as each table's own call, below, inside and above them."""
    fus = heli.fuselage
    rng = np.random.default_rng(3)
    for _ in range(2000):
        u, v, w = (rng.normal(0.0, 30.0, 3) * (rng.random(3) < 0.9)).tolist()
        V2 = u * u + v * v + w * w
        if V2 < 1e-8:
            continue
        V = math.sqrt(V2)
        alpha = math.atan2(w, u) if u >= 0.0 else math.atan2(w, -u)  # the model's incidence
        beta = math.asin(max(-1.0, min(1.0, v / V)))
        q = 0.5 * heli.rho * V2
        D = q * (fus.Sp * fus.cd_a(alpha) + fus.Ss * fus.cd_b(beta))
        X, Y, Z = -D * u / V, -D * v / V + q * fus.Ss * fus.cy_b(beta), -D * w / V
        L = q * fus.Ss * fus.l * fus.cl_b(beta) + (-fus.za * Y)
        M = q * fus.Sp * fus.l * fus.cm_a(alpha) + (fus.za * X - fus.xa * Z)
        N = q * fus.Ss * fus.l * fus.cn_b(beta) + fus.xa * Y
        assert _same(fus.loads(u, v, w, heli.rho), (X, Y, Z, L, M, N)), (u, v, w)


def test_vortex_ring_inflow_equals_its_generic_form_bit_for_bit():
    """``vrs.inflow``'s numeric form (Python branches for ``ops.where``) against the form that
    tracing uses, over thrust, edgewise and axial flow through the vortex-ring region."""
    from cosim.heli import vrs

    rng = np.random.default_rng(4)
    inside = 0
    for _ in range(20000):
        ct = float(rng.normal(0.0, 0.01)) if rng.random() < 0.97 else 0.0
        mu = abs(float(rng.normal(0.0, 0.05))) * (rng.random() < 0.9)
        nh = math.sqrt(0.5 * abs(ct))
        mu_z = float(rng.normal(0.0, 3.0)) * nh if rng.random() < 0.7 else float(rng.normal(0.0, 0.1))
        if nh > 1e-12:
            inside += vrs.vrs_weight(math.copysign(1.0, ct) * mu_z / nh, mu / nh) > 0.0
        assert _same(vrs.inflow(ct, mu, mu_z), vrs._inflow(ct, mu, mu_z)), (ct, mu, mu_z)
    assert inside > 3000  # the blend and Leishman's curve are exercised, not only Glauert's root


def test_rotor_kernels_equal_their_numpy_expressions_bit_for_bit(heli):
    """flap_rows and load_rows give each row's numpy expression (the one written beside it in
    cosim/heli/rotor_kernels.py) to the bit, on random inputs with zeros of both signs."""
    from cosim.heli import rotor_kernels as K

    rotor = heli.main_rotor
    s, c, r, tr = rotor._s, rotor._c, rotor._r, rotor._tr
    rs, rc, cc, sc = r * s, r * c, c * c, s * c
    buf = np.zeros((K.ROWS, s.size))
    K.constant_rows(buf, s, c, r, tr)
    rng = np.random.default_rng(7)
    for _ in range(2000):
        a = rng.normal(0.0, 0.3, 12) * (rng.random(12) < 0.85)
        a[rng.random(12) < 0.05] = -0.0
        mu, pbar, qbar, th0, th1s, th1c, lam, lam1c, b0, b1c, b1s, dl = a.tolist()
        K.flap_rows(buf, mu, pbar, qbar, th0, th1s, th1c)
        uT = mu * s + r
        W = np.array([mu * c, -rs + mu * cc, rc + mu * sc])
        upq = -(pbar * rs + qbar * rc)
        theta = tr + th0 + th1c * c + th1s * s
        want = {K.UTW: uT * W, K.UT2T: uT * uT * theta, K.UTP: uT * upq, K.UT: uT, K.UTRC: uT * rc,
                K.W: W, K.UPQ: upq, K.THETA: theta}
        for row, v in want.items():
            assert _same(buf[row:row + len(np.atleast_2d(v))], np.atleast_2d(v)), row
        bW = np.array([b0, b1c, b1s]).dot(W)
        K.load_rows(buf, bW, lam, lam1c, b0, b1c, b1s, dl)
        uP = lam + lam1c * rc + upq + bW
        ell = uT * uT * theta - uP * uT
        d = uP * uT * theta - uP * uP + uT * dl * uT
        bl = (b0 + b1c * c + b1s * s) * ell
        for row, v in ((K.EX, bl * c - d * s), (K.EY, -bl * s - d * c), (K.DR, r * d)):
            assert _same(buf[row], v), row


def test_a_copied_main_rotor_works_on_rows_of_its_own(heli):
    """The numeric form's views alias its working array; a pickled copy makes its own."""
    import pickle

    rotor = heli.main_rotor
    twin = pickle.loads(pickle.dumps(rotor))
    args = _rotor_inputs(heli, 2, 4)
    want = [rotor.loads(*a) for a in args]
    assert twin._views[0].base is twin._rows and twin._rows is not rotor._rows
    assert [twin.loads(*a) for a in args] == want
    assert all(_same(twin.loads(*a), w) for a, w in zip(args, want))


def _glauert_python(ct_a, ct_l, mu, mu_z, kappa, nu):
    """The Newton iteration that ``rotor_kernels.glauert_root`` compiles, written with the
    generic form's one step (``rotor._newton_step``, numeric): up to 50 steps, stopping after
    an unlimited step under 1e-15; ``(nu, last step)``."""
    from cosim.heli.rotor import _newton_step

    step = 0.0
    for _ in range(50):
        step = _newton_step(ct_a, ct_l, mu, mu_z, kappa, nu)
        nu -= step
        if abs(step) < 1e-15:
            break
    return nu, step


def test_glauert_root_is_the_python_loop_bit_for_bit():
    """The compiled Newton loop on Glauert's form gives the Python loop's root and last step,
    in normal working, descent, hover and at exact zeros, for kappa = 1 and not."""
    from cosim.heli.rotor_kernels import glauert_nu, glauert_root

    # the start on the singular point mu = 0, nu = mu_z (the loop's second branch)
    for a in ((0.0, 0.0, 0.0, 0.05, 1.0, 0.05), (0.004, -0.1, 0.0, 0.03, 1.0, 0.03),
              (0.004, -0.1, 0.0, 0.03, 1.1, 0.03)):
        assert _same(glauert_root(*a), _glauert_python(*a)), a
        assert _same(glauert_nu(*a, False), _glauert_python(*a)[0]), a
    rng = np.random.default_rng(11)
    for i in range(5000):
        ct_a, ct_l = rng.normal(0.006, 0.004), -abs(rng.normal(0.2, 0.1))
        mu, mu_z = abs(rng.normal(0.0, 0.15)), rng.normal(0.0, 0.05)
        kappa = 1.0 if i % 3 else rng.uniform(1.0, 1.3)
        nu = math.sqrt(max(abs(ct_a - ct_l * mu_z), 1e-6) / 2.0)
        a = [ct_a, ct_l, mu, mu_z, kappa, nu]
        if i % 7 == 0:
            a[rng.integers(4)] = 0.0 if i % 2 else -0.0
        assert _same(glauert_root(*a), _glauert_python(*a)), a
        assert _same(glauert_nu(*a, False), _glauert_python(*a)[0]), a


def test_balance_is_the_numpy_forms_matrix_bit_for_bit():
    """rotor_kernels.balance fills M and the right-hand sides as the numpy form's floats did."""
    from cosim.heli.rotor_kernels import balance

    rng = np.random.default_rng(5)
    A = np.zeros((6, 3))
    for _ in range(2000):
        G, F, pv = rng.normal(0.0, 1.0, (3, 3)), rng.normal(0.0, 1.0, (3, 3)), rng.normal(0.0, 1.0, 3)
        F[rng.random((3, 3)) < 0.1] = -0.0
        hg, lb2, pbar, qbar = rng.normal(4.0, 1.0), rng.normal(1.2, 0.1), rng.normal(0, 0.01), rng.normal(0, 0.01)
        pbar = -0.0 if rng.random() < 0.1 else pbar
        balance(A, G, F, pv, hg, lb2, pbar, qbar)
        M = hg * G
        M[0, 0] += lb2
        M[1, 1] += lb2 - 1.0
        M[2, 2] += lb2 - 1.0
        rhs = np.empty((3, 3))
        rhs[:, 0] = hg * (F[:, 0] - F[:, 1])
        rhs[1, 0] += 2.0 * pbar
        rhs[2, 0] -= 2.0 * qbar
        rhs[:, 1] = -hg * F[:, 2]
        rhs[:, 2] = -hg * pv
        assert _same(A[:3], M) and _same(A[3:], rhs)
