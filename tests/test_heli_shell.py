"""The compiled scalar work of Helicopter.f (cosim/heli/shell_kernels.py, vrs_kernels.py) and its
solve give the Python form's numbers bit for bit, signs of zero included, and leave to it
(or to CPython) what they cannot reproduce."""

import bisect
import math

import numba
import numpy as np
import pytest

from cosim import inverse
from cosim.errors import CosimError
from cosim.heli import Helicopter, shell_kernels, vrs, vrs_kernels


def _same(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True) and np.array_equal(np.signbit(a), np.signbit(b))


@pytest.fixture(scope="module")
def heli():
    return Helicopter()


def _python_f(heli, monkeypatch, x, u):
    """f(x, u) by its Python form (the compiled part refused)."""
    with monkeypatch.context() as m:
        m.setattr(shell_kernels, "after_rotor", lambda *a: False)
        return heli.f(x, u)


def _doubles(rng, n, scale):
    """Random doubles of many magnitudes and signs, with zeros of both signs and a few specials."""
    v = rng.normal(0.0, 1.0, n) * np.exp(rng.uniform(-30.0, 30.0, n)) * scale
    v[rng.random(n) < 0.05] = 0.0
    v[rng.random(n) < 0.05] = -0.0
    return np.concatenate([v, [1.0, -1.0, 0.5, -0.5, math.pi, -math.pi, 1e-300, -1e-300, 5e-324, 1e300]])


@numba.njit(cache=False)
def _numba_math(x, y, two):
    out = np.empty((9, x.size))
    for i in range(x.size):
        a, b = x[i], y[i]
        out[0, i], out[1, i], out[2, i] = math.sin(a), math.cos(a), math.atan2(a, b)
        out[3, i] = math.asin(max(-1.0, min(1.0, a)))
        out[4, i], out[5, i] = math.tanh(a), math.sqrt(abs(a))
        out[6, i] = a ** two
        out[7, i] = math.copysign(0.05, a)
        out[8, i] = a ** 2.0
    return out


@pytest.mark.slow  # millions of samples, 1 s
def test_numba_math_functions_are_cpythons_and_a_constant_square_is_not():
    """sin, cos, atan2, asin, tanh, sqrt and pow with a run-time exponent are CPython's bits (both
    the C library's); ``x ** 2.0`` with a constant exponent numba turns into ``x * x``, which is not
    CPython's ``x ** 2`` (pow) for about 1 double in 1,000: why vrs_kernels reads its 2.0 at run time."""
    rng = np.random.default_rng(0)
    x = np.concatenate([_doubles(rng, 100_000, 1.0), rng.uniform(-4.0, 4.0, 100_000)])
    y = np.concatenate([_doubles(rng, 100_000, 1.0), rng.uniform(-4.0, 4.0, 100_000)])
    got = _numba_math(x, y, 2.0)
    xs, ys = x.tolist(), y.tolist()
    want = [[math.sin(a) for a in xs], [math.cos(a) for a in xs], [math.atan2(a, b) for a, b in zip(xs, ys)],
            [math.asin(max(-1.0, min(1.0, a))) for a in xs], [math.tanh(a) for a in xs],
            [math.sqrt(abs(a)) for a in xs]]
    for k, w in enumerate(want):
        assert _same(got[k], w), k
    finite = np.abs(x) < 1e150  # CPython's ** raises OverflowError beyond
    squares = [a ** 2 for a in x[finite].tolist()]
    assert _same(got[6][finite], squares)
    assert _same(got[7], [math.copysign(0.05, a) for a in xs])
    assert not _same(got[8][finite], squares)  # numba's x ** 2.0 is x * x
    # the Python squares the model computes before calling the kernels (``(om * gear_tr) ** 2``)
    assert np.count_nonzero(got[8][finite] != np.array(squares)) > 10


def test_segment_is_bisect_right(heli):
    xs = heli.fuselage.cd_b.x
    arr = np.array(xs)
    vals = [*xs, *(0.5 * (a + b) for a, b in zip(xs, xs[1:])), xs[0] - 1.0, xs[-1] + 1.0, -0.0, 0.0,
            *np.random.default_rng(1).uniform(xs[0] - 0.5, xs[-1] + 0.5, 2000)]
    for v in vals:
        j, inside = shell_kernels.segment(arr, v)
        if v <= xs[0] or v >= xs[-1]:
            assert not inside and j == (0 if v <= xs[0] else len(xs) - 1), v
        else:
            assert inside and j == bisect.bisect_right(xs, v) - 1, v


@pytest.mark.slow  # hundreds of thousands of inflow solves, 2.7 s
def test_vrs_kernels_equal_the_python_inflow_bit_for_bit():
    """The vortex-ring inflow, its bracketed solve and their parts, over the region and around it."""
    rng = np.random.default_rng(2)
    for _ in range(4000):
        X, M = rng.uniform(-1.0, 4.0), rng.uniform(0.0, 2.0)
        assert _same(vrs_kernels.vrs_weight(X, M), vrs.vrs_weight(X, M))
        assert _same(vrs_kernels.glauert(X, M), vrs.glauert(X, M))
        assert _same(vrs_kernels.leishman(X), vrs.leishman(X)[0])
        if X >= 2.0:
            assert _same(vrs_kernels.windmill(X), vrs.windmill(X))
            assert _same(vrs_kernels.bridge(X), vrs.bridge(X))
    n_region = 0
    for _ in range(3000):
        ct = rng.choice([1.0, -1.0]) * 10 ** rng.uniform(-5, -2)
        nh = math.sqrt(0.5 * abs(ct))
        mu, mu_z = rng.uniform(0.0, 1.5) * nh, rng.uniform(-1.0, 3.0) * nh
        n_region += vrs.vrs_weight(math.copysign(1.0, ct) * mu_z / nh, mu / nh) > 0.0
        assert _same(vrs_kernels.inflow(ct, mu, mu_z, 2.0), vrs.inflow(ct, mu, mu_z)), (ct, mu, mu_z)
        ct_a, ct_l = ct, -rng.uniform(0.01, 0.1)
        nu = rng.uniform(0.2, 2.0) * nh
        assert _same(vrs_kernels.vrs_inflow(ct_a, ct_l, mu, mu_z, 1.0, nu, 2.0),
                     vrs.vrs_inflow(ct_a, ct_l, mu, mu_z, 1.0, nu)), (ct_a, ct_l, mu, mu_z, nu)
    assert n_region > 500
    # where the vortex-ring curve's (M ga)^2 reaches the last bit of 1 + (M ga)^2: x ** 2 must be
    # CPython's pow there, not x * x
    for _ in range(100_000):
        ct = 10 ** rng.uniform(-4, -2)
        nh = math.sqrt(0.5 * ct)
        mu, mu_z = rng.uniform(0.7, 1.2) * nh, rng.uniform(0.5, 3.0) * nh
        assert _same(vrs_kernels.inflow(ct, mu, mu_z, 2.0), vrs.inflow(ct, mu, mu_z)), (ct, mu, mu_z)
    assert vrs_kernels.inflow(0.0, 0.0, 0.0, 2.0) == vrs.inflow(0.0, 0.0, 0.0) == 0.0
    from cosim.heli.rotor import _newton_inflow

    for _ in range(3000):  # the rotors' inflow solve, Glauert's Newton then the vortex ring's
        ct_a, ct_l = rng.normal(0.0, 0.01), -rng.uniform(0.01, 0.1)
        mu, mu_z, nu = rng.uniform(0.0, 0.1), rng.normal(0.0, 0.1), rng.uniform(0.001, 0.1)
        for vr in (True, False):
            assert _same(vrs_kernels.newton_inflow(ct_a, ct_l, mu, mu_z, 1.0, nu, vr, 2.0),
                         _newton_inflow(ct_a, ct_l, mu, mu_z, 1.0, nu, vr))


def _states(heli, n, seed):
    """States and controls about trims from hover to 120 kt and in sideward flight (the tail
    rotor in its vortex ring), perturbed, with exact zeros of both signs and airframe
    incidences beyond its tables."""
    rng = np.random.default_rng(seed)
    trims = [heli.trim(kt) for kt in (0.0, 20.0, 60.0, 120.0)]
    out = []
    for i in range(n):
        tr = trims[i % len(trims)]
        x, u = np.array(tr.x, dtype=float), np.array(tr.u, dtype=float)
        for j in range(11):
            if j != 9 and rng.random() < 0.5:
                x[j] = x[j] * rng.normal(1.0, 0.3) + rng.normal(0.0, (2.0, 2.0, 2.0, 0.2, 0.2, 0.3, 0.2, 0.2, 1.0,
                                                                     0.0, 1000.0)[j])
        if rng.random() < 0.3:
            x[rng.integers(9)] = 0.0 if rng.random() < 0.5 else -0.0
        if rng.random() < 0.15:
            x[:3] = 0.0  # hover: the airframe's zero-speed branch
        if rng.random() < 0.2:
            x[1] = -rng.uniform(0.0, 15.0)  # to port: the tail rotor's vortex-ring state
        if rng.random() < 0.1:
            x[0], x[2] = rng.normal(0.0, 40.0), rng.normal(0.0, 40.0)  # steep incidences, off the tables
        x[9] *= rng.uniform(0.9, 1.1)
        u = u + rng.normal(0.0, 0.02, 4)
        out.append((x, u))
    return out


def test_compiled_f_equals_its_python_form_bit_for_bit(heli, monkeypatch):
    calls = {True: 0, False: 0}
    kernel = shell_kernels.after_rotor

    def counted(*a):
        ok = kernel(*a)
        calls[ok] += 1
        return ok

    from cosim.heli import rotor

    vrs_solves = []
    solve = rotor._vrs_inflow

    def counted_vrs(*a):
        vrs_solves.append(a)
        return solve(*a)

    monkeypatch.setattr(shell_kernels, "after_rotor", counted)
    monkeypatch.setattr(rotor, "_vrs_inflow", counted_vrs)
    for x, u in _states(heli, 3000, 3):
        want = _python_f(heli, monkeypatch, x, u)
        assert _same(heli.f(x, u), want), (x.tolist(), u.tolist())
    assert calls[True] >= 2990  # the compiled form computed them
    assert len(vrs_solves) > 300  # the tail rotor's vortex-ring solve among them


def test_augmented_f_is_the_generic_augmented_derivative(heli, monkeypatch):
    class Plain:  # f alone: augmented_derivative's generic form
        f = staticmethod(heli.f)

    rng = np.random.default_rng(4)
    for x, u in _states(heli, 1000, 5):
        X = np.concatenate([x, rng.normal(0.0, 100.0, 3)])
        want = inverse.augmented_derivative(Plain, X, u)
        assert _same(heli.augmented_f(X, u), want)
        assert _same(inverse.augmented_derivative(heli, X, u), want)
        with monkeypatch.context() as m:  # the Python form's L_EB, compiled alone
            m.setattr(shell_kernels, "after_rotor", lambda *a: False)
            assert _same(heli.augmented_f(X, u), want)


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_states_the_kernel_refuses_give_the_python_forms_answer(heli, monkeypatch):
    tr = heli.trim(30.0)
    for j, bad in ((0, np.nan), (1, np.inf), (6, np.inf), (7, -np.inf), (8, np.nan), (10, np.nan)):
        x = np.array(tr.x, dtype=float)
        x[j] = bad
        try:
            want = _python_f(heli, monkeypatch, x, tr.u)
        except Exception as e:  # noqa: BLE001 - whatever the Python form raises, the same
            with pytest.raises(type(e)):
                heli.f(x, tr.u)
        else:
            assert _same(heli.f(x, tr.u), want), j
    x = np.array(tr.x, dtype=float)
    x[7] = math.pi / 2
    with pytest.raises(CosimError, match="90 deg"):
        heli.f(x, tr.u)


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_a_singular_flapping_matrix_raises_as_np_linalg_solve_does(heli, monkeypatch):
    from cosim.heli import rotor_kernels

    def singular(A, *args):
        A[:3] = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]
        A[3:] = 1.0

    tr = heli.trim(40.0)
    monkeypatch.setattr(rotor_kernels, "balance", singular)
    with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
        heli.main_rotor.loads(0.2, 0.01, 0.0, 0.0, 0.2, 0.0, 0.0, heli.omega_nominal, heli.rho)
    with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
        heli.f(tr.x, tr.u)


def test_a_dot_into_a_slice_is_the_same_dgemv():
    """augmented_f writes L_EB (u, v, w) with ndarray.dot(out=...): the BLAS call of .dot without it."""
    rng = np.random.default_rng(7)
    out = np.empty(14)
    E = np.empty((3, 3))
    for _ in range(2000):
        X = rng.normal(size=14) * 30.0
        shell_kernels.earth_from_body(E, *X[6:9].tolist())
        assert _same(E, inverse.earth_from_body(*X[6:9].tolist()))
        E.dot(X[:3], out=out[11:])
        assert _same(out[11:], inverse.earth_from_body(X[6], X[7], X[8]).dot(X[:3]))
