"""Margins and pilot-loop poles of many pilots at once (cosim.margins_grid) against the point
functions, on the project's plant data and the side-step level 1 study plant (20 kt sideways,
an unstable lateral pair); the per-plant caches and the memo of the point functions."""

import itertools
import json
import math

import numpy as np
import pytest

from cosim.margins import PlantResponse, loop_margins, pilot_margins, unwrap_phase
from cosim.margins_grid import loop_poles_grid, pilot_loop_max_real_grid, pilot_margins_grid
from cosim.pilot import precision_pilot_response
from cosim.pilot_poles import classify_poles, loop_poles, pilot_loop_max_real
from tests.conftest import ROOT
from tests.test_margins import sideways_20kt_roll  # noqa: F401 - a fixture, used by sideways_roll below

TAU, TN = 0.15, 0.1
KEYS = ("phase_margin_deg", "crossover_rad_s", "gain_margin_dB", "phase_crossover_rad_s")


def _record(axis):
    return json.loads((ROOT / "models" / "plants" / f"{axis}.json").read_text())


@pytest.fixture(scope="module")
def sideways_roll(sideways_20kt_roll):  # noqa: F811 - the fixture imported above
    """The side-step level 1 study case's roll plant (trimmed 20 kt sideways, an unstable pair)."""
    return sideways_20kt_roll


@pytest.fixture(scope="module", params=["pitch", "roll", "yaw", "sideways roll"])
def record(request, sideways_roll):
    return sideways_roll if request.param == "sideways roll" else _record(request.param)


def _pilots(n=150, seed=3):
    """The corners of the default bounds, their centre, and random pilots within them."""
    rng = np.random.default_rng(seed)
    corners = np.array(list(itertools.product((0.1, 0.3), (0.1, 0.6), (0.1, 1.2))) + [(0.2, 0.35, 0.65)])
    return np.vstack([corners, np.column_stack([rng.uniform(0.1, 0.3, n), rng.uniform(0.1, 0.6, n),
                                                rng.uniform(0.1, 1.2, n)])])


def _same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


def test_grid_margins_are_the_point_functions_bit_for_bit(record):
    pr = PlantResponse.from_record(record)
    X = _pilots()
    g = pilot_margins_grid(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN)
    for i, x in enumerate(X):
        m = pilot_margins(pr, *x, TAU, TN)
        for k in KEYS:
            assert _same(g[k][i], m[k]), (k, x, g[k][i], m[k])
    # and the point function is loop_margins of the pilot times the plant, as it always was
    for x in X[:12]:
        L = precision_pilot_response(pr.omega_rad_s, *x, TAU, TN) * pr.response
        assert all(_same(a, b) for a, b in zip(loop_margins(pr.omega_rad_s, L).values(),
                                                pilot_margins(pr, *x, TAU, TN).values()))


def test_grid_margins_broadcast_a_meshgrid_and_work_on_a_measured_response():
    rec = _record("yaw")
    w = np.logspace(-1, 1.5, 60)
    pr = PlantResponse.from_measurement(w, PlantResponse.from_record(rec, w).response)
    kp, tl = np.linspace(0.1, 0.3, 5), np.linspace(0.1, 0.6, 4)
    K, T = np.meshgrid(kp, tl)
    g = pilot_margins_grid(pr, K, T, 0.4, TAU, TN)
    assert g["phase_margin_deg"].shape == (4, 5)
    for j, i in itertools.product(range(4), range(5)):
        m = pilot_margins(pr, kp[i], tl[j], 0.4, TAU, TN)
        assert all(_same(g[k][j, i], m[k]) for k in KEYS)
    assert np.isnan(pilot_loop_max_real_grid(pr, K, T, 0.4, TAU, TN, g["crossover_rad_s"])).all()


def test_grid_pilot_loop_max_real_is_the_point_functions_to_rounding(record):
    pr = PlantResponse.from_record(record)
    X = _pilots(60)
    g = pilot_margins_grid(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN)
    worst = pilot_loop_max_real_grid(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN, g["crossover_rad_s"])
    for i, x in enumerate(X):
        exact = pilot_loop_max_real(pr, *x, TAU, TN, g["crossover_rad_s"][i])
        assert worst[i] == pytest.approx(exact, rel=1e-10, abs=1e-12), x
    assert np.isfinite(worst).all()


def test_the_hover_roll_grid_holds_stable_and_unstable_pilot_loops():
    # so that the comparison above covers both sides of the landscape's boundary
    pr = PlantResponse.from_record(_record("roll"))
    X = _pilots(60)
    g = pilot_margins_grid(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN)
    worst = pilot_loop_max_real_grid(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN, g["crossover_rad_s"])
    assert (worst < 0).any() and (worst > 0).any()


def test_grid_poles_are_the_point_functions_roots(record):
    pr = PlantResponse.from_record(record)
    X = _pilots(20)
    for tau in (TAU, 0.25, 0.0):
        poles = loop_poles_grid(pr, X[:, 0], X[:, 1], X[:, 2], tau, TN)
        for i, x in enumerate(X):
            exact = np.sort_complex(loop_poles(record, *x, tau, TN))
            assert np.sort_complex(poles[i]) == pytest.approx(exact, rel=1e-9, abs=1e-9)


def _close(a, b, tol=1e-12):
    """Equal NaN patterns, and within ``tol`` relative (absolute below 1, in the unit's size)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.array_equal(np.isnan(a), np.isnan(b)) and bool(
        np.all(np.abs(a - b)[~np.isnan(b)] <= tol * np.maximum(np.abs(b[~np.isnan(b)]), 1.0)))


def test_the_landscape_stability_grid_is_the_point_functions(sideways_roll):
    # the study's side-step level 1 plant at the landscape's slice: every point of the grid as
    # the point functions give it (the phase margins to rounding, slice_phase_margins), the
    # boundary (a sign change of the largest real part) within it
    from cosim.fit import Bounds
    from cosim.landscape import stability_grid
    from cosim.settings import PilotSettings

    pr = PlantResponse.from_record(sideways_roll)
    fk, fl, pm, worst = stability_grid(pr, Bounds(), 0.1, PilotSettings(), points=12)
    assert pm.shape == worst.shape == (12, 12)
    assert (worst < 0).any() and (worst > 0).any()
    for j, i in itertools.product(range(12), range(12)):
        m = pilot_margins(pr, fk[i], fl[j], 0.1, TAU, TN)
        assert _close(pm[j, i], m["phase_margin_deg"])
        exact = pilot_loop_max_real(pr, fk[i], fl[j], 0.1, TAU, TN, m["crossover_rad_s"])
        assert worst[j, i] == pytest.approx(exact, rel=1e-10, abs=1e-12)


def test_unwrap_phase_is_numpys_bit_for_bit():
    rng = np.random.default_rng(0)
    pr = PlantResponse.from_record(_record("roll"))
    L = precision_pilot_response(pr.omega_rad_s, 0.3, 0.6, 0.1, 0.25, TN) * pr.response
    cases = [np.angle(L), rng.uniform(-math.pi, math.pi, (4, 500)),
             np.array([0.0, math.pi, 0.0, -math.pi, 2 * math.pi, np.nan, 1.0, -3.0])]
    for p in cases:
        assert np.array_equal(unwrap_phase(p), np.unwrap(p, axis=-1), equal_nan=True)


def test_the_memo_answers_a_pilot_asked_again_with_a_copy_of_the_same_values():
    pr = PlantResponse.from_record(_record("pitch"))
    a = pilot_margins(pr, 0.2, 0.4, 0.3, TAU, TN)
    a["phase_margin_deg"] = -1.0  # a caller's change does not reach the memo
    b, c = pilot_margins(pr, 0.2, 0.4, 0.3, TAU, TN), pilot_margins(PlantResponse.from_record(_record("pitch")),
                                                                     0.2, 0.4, 0.3, TAU, TN)
    assert b == c and b["phase_margin_deg"] > 0
    assert pilot_margins(pr, 0.2, 0.4, 0.3, 0.2, TN) != b  # the fixed settings are part of the key


def test_best_reachable_is_the_point_by_point_search(sideways_roll):
    """best_reachable's grids run for all pilots at once; its answer is what the search one pilot
    at a time gives (that search written out here, as it was before the grids)."""
    from scipy.optimize import minimize

    from cosim.fit import Bounds, MarginConstraints
    from cosim.fit.constraints import best_reachable
    from cosim.settings import PilotSettings

    pilot, bounds = PilotSettings(), Bounds()
    lims = bounds.as_list()
    lo, hi = np.array([b[0] for b in lims]), np.array([b[1] for b in lims])

    def maximise(fun, grid, values):
        x0 = grid[int(np.argmax(values))]
        res = minimize(lambda z: -fun(np.clip(lo + (hi - lo) * z, lo, hi)), (x0 - lo) / (hi - lo),
                       method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-6, "maxiter": 2000})
        x = np.clip(lo + (hi - lo) * res.x, lo, hi)
        return x0 if fun(x) < fun(x0) else x

    for rec, expect in ((sideways_roll, "stability"), (_record("yaw"), "margins")):
        limits = MarginConstraints(30.0, 6.0, PlantResponse.from_record(rec))

        def margin_slack(x):
            return min(limits.margin_values(x, pilot)[0], default=0.0)

        def stability_slack(x):
            m = pilot_margins(limits.plant, *x, pilot.tau_s, pilot.TN_s)
            return limits.stability_value(x, pilot, m["crossover_rad_s"])

        axes = [np.linspace(a, b, 5) for a, b in lims]
        grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T
        values = np.array([margin_slack(g) for g in grid])
        x = maximise(margin_slack, grid, values)
        if values.max() >= 0.0:
            keep = values >= 0.0
            x = maximise(lambda z: stability_slack(z) + 1e3 * min(0.0, margin_slack(z)), grid[keep],
                         np.array([stability_slack(g) for g in grid[keep]]))
        coarse = np.array(np.meshgrid(*[a[::2] for a in axes], indexing="ij")).reshape(3, -1).T
        stab = np.array([stability_slack(g) for g in coarse])
        s = maximise(stability_slack, coarse, stab) if stab.max() < 0.0 else coarse[int(np.argmax(stab))]
        b = best_reachable(limits, bounds, pilot, points=5)
        assert b["limited_by"] == expect
        assert [b["Kp"], b["TL"], b["TI"]] == [float(v) for v in x]
        assert [b["best_stability"][k] for k in ("Kp", "TL", "TI")] == [float(v) for v in s]
        m = pilot_margins(limits.plant, *x, pilot.tau_s, pilot.TN_s)
        assert b["phase_margin_deg"] == m["phase_margin_deg"] and b["gain_margin_dB"] == m["gain_margin_dB"]


def test_a_pickled_plant_response_leaves_its_caches_behind():
    import pickle

    pr = PlantResponse.from_record(_record("roll"))
    a = pilot_margins(pr, 0.2, 0.4, 0.3, TAU, TN)
    pr.plant_polynomials()
    q = pickle.loads(pickle.dumps(pr))
    assert sorted(q.__dict__) == ["omega_rad_s", "record", "response", "source"]
    assert pilot_margins(q, 0.2, 0.4, 0.3, TAU, TN) == a
    assert pilot_loop_max_real(q, 0.2, 0.4, 0.3, TAU, TN, a["crossover_rad_s"]) == pilot_loop_max_real(
        pr, 0.2, 0.4, 0.3, TAU, TN, a["crossover_rad_s"])


def test_docstring_examples():
    import doctest

    from cosim import margins, margins_grid

    for module in (margins, margins_grid):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0


@pytest.mark.parametrize("shared_lag", [True, False])
def test_loop_rows_is_the_point_functions_loop_bit_for_bit(record, shared_lag):
    from cosim.margins_grid import loop_rows

    pr = PlantResponse.from_record(record)
    X = _pilots(40)
    if shared_lag:
        X[:, 2] = 0.37  # a landscape's slice: one lag, its 1 + TI s formed once
    L = loop_rows(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN)
    delay, lag = pr.pilot_fixed_factors(TAU, TN)
    for i, (kp, tl, ti) in enumerate(X):
        # cosim.margins.pilot_margins' expression, one pilot
        point = kp * (1 + tl * pr.s) / (1 + ti * pr.s) * delay / lag * pr.response
        assert np.array_equal(L[i], point)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_slice_s_phase_margins_are_the_grid_s_to_rounding(record, seed):
    # a landscape's slice (one lag) factored: the margins of every pilot as pilot_margins_grid
    # (the point function, bit for bit) gives them, to 1e-12 (relative, absolute below 1 deg)
    from cosim.margins_grid import slice_phase_margins

    rng = np.random.default_rng(seed)
    pr = PlantResponse.from_record(record)
    kp, tl = np.sort(rng.uniform(0.05, 0.6, 23)), np.sort(rng.uniform(0.0, 0.8, 17))
    ti = float(rng.uniform(0.1, 1.2))
    pm, wc = slice_phase_margins(pr, kp, tl, ti, TAU, TN)
    K, T = np.meshgrid(kp, tl)
    g = pilot_margins_grid(pr, K, T, ti, TAU, TN)
    assert pm.shape == wc.shape == (17, 23)
    assert _close(pm, g["phase_margin_deg"]) and _close(wc, g["crossover_rad_s"])
    assert np.isfinite(pm).any()


def test_a_slice_the_factoring_does_not_cover_is_the_grid_s():
    # a gain not positive (no logarithm of it): pilot_margins_grid itself, bit for bit
    from cosim.margins_grid import slice_phase_margins

    pr = PlantResponse.from_record(_record("roll"))
    kp, tl = np.array([-0.2, 0.1, 0.3]), np.array([0.2, 0.5])
    pm, wc = slice_phase_margins(pr, kp, tl, 0.4, TAU, TN)
    K, T = np.meshgrid(kp, tl)
    g = pilot_margins_grid(pr, K, T, 0.4, TAU, TN)
    assert np.array_equal(pm, g["phase_margin_deg"], equal_nan=True)
    assert np.array_equal(wc, g["crossover_rad_s"], equal_nan=True)


def _six_newton_steps(pr, kp, tl, ti, tau, tn, order=6):
    """loop_poles_grid as it was before its Newton steps stopped at convergence: six steps for
    every root near enough, from the Pade roots (numpy.roots of each pilot)."""
    from cosim.pilot_poles import pade

    den_act, sign, num = pr.plant_polynomials()
    out = []
    for k, t, i in zip(kp, tl, ti):
        D = np.convolve(den_act, np.convolve([i, 1.0], [tn, 1.0]))
        N = sign * k * np.convolve(num, [t, 1.0])
        qn, qd = pade(tau, order)
        roots = np.roots(np.polyadd(np.convolve(D, qd), np.convolve(N, qn))).astype(complex)
        keep = np.abs(tau * roots) < 0.5 * order
        s = roots[keep]
        dD, dN = np.polyder(D), np.polyder(N)
        for _ in range(6):
            e = np.exp(-tau * s)
            s = s - (np.polyval(D, s) + np.polyval(N, s) * e) / (
                np.polyval(dD, s) + e * (np.polyval(dN, s) - tau * np.polyval(N, s)))
        Dv, Nv = np.polyval(D, s), np.polyval(N, s) * np.exp(-tau * s)
        ok = np.abs(Dv + Nv) <= 1e-10 * (np.abs(Dv) + np.abs(Nv))
        r = roots.copy()
        r[np.flatnonzero(keep)[ok]] = s[ok]
        out.append(r)
    return out


def test_grid_poles_stop_where_six_newton_steps_end(record):
    # the refined roots (and so the largest real parts the landscape draws) are those of six
    # steps for every root, to 1e-12 (relative; absolute below 1 1/s)
    pr = PlantResponse.from_record(record)
    X = _pilots(40, seed=11)
    poles = loop_poles_grid(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN)
    six = _six_newton_steps(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN)
    for p, q in zip(poles, six):
        p, q = np.sort_complex(p), np.sort_complex(q)
        slow = np.abs(TAU * q) < 2.5  # the refined ones (the others: the Pade roots, to eigvals' rounding)
        assert np.all(np.abs(p - q)[slow] <= 1e-12 * np.maximum(np.abs(q[slow]), 1.0))
        assert p == pytest.approx(q, rel=1e-9, abs=1e-9)
    g = pilot_margins_grid(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN)
    worst = pilot_loop_max_real_grid(pr, X[:, 0], X[:, 1], X[:, 2], TAU, TN, g["crossover_rad_s"])
    for i, x in enumerate(X):
        pilot, _ = classify_poles(six[i], pr.plant_poles, g["crossover_rad_s"][i], pr.plant_zeros)
        assert _close(worst[i], pilot.real.max() if pilot.size else -math.inf)
