"""cosim.slice_roots: roots followed along the rows of a grid are the companion matrices'
eigenvalues (numpy.roots of each polynomial), to rounding; what it cannot certify it leaves to them."""

import json

import numpy as np
import pytest

from cosim.slice_roots import companion_roots, tracked_roots
from tests.conftest import ROOT
from tests.test_margins import sideways_20kt_roll  # noqa: F401 - a fixture


def _match(a, b):
    """Each row's roots of ``a`` paired with the nearest of ``b``: the largest distance, relative
    to the root's size (absolute below 1)."""
    worst = 0.0
    for x, y in zip(a, b):
        assert x.size == y.size
        d = np.abs(x[:, None] - y[None, :])
        i = np.argmin(d, axis=1)
        assert sorted(i.tolist()) == list(range(y.size))  # one to one
        worst = max(worst, float(np.max(d[np.arange(x.size), i] / np.maximum(np.abs(y[i]), 1.0))))
    return worst


def test_companion_roots_are_numpys_roots():
    rng = np.random.default_rng(2)
    char = rng.standard_normal((20, 9))
    roots = companion_roots(char)
    for c, r in zip(char, roots):
        assert np.sort_complex(r) == pytest.approx(np.sort_complex(np.roots(c)), rel=1e-12, abs=1e-12)


def test_a_smooth_grid_s_roots_are_the_eigenvalues_to_rounding():
    # a landscape's Pade polynomials: A + Kp B_TL, the gain along each row
    from cosim.margins import PlantResponse
    from cosim.margins_grid import loop_poles_grid

    record = json.loads((ROOT / "models" / "plants" / "roll.json").read_text())
    pr = PlantResponse.from_record(record)
    kp, tl = np.linspace(0.1, 0.3, 30), np.linspace(0.1, 0.6, 7)
    K, T = np.meshgrid(kp, tl)
    seen = {}

    def keep(char, **kw):
        seen["char"] = char
        return tracked_roots(char, **kw)

    loop_poles_grid(pr, K.ravel(), T.ravel(), np.full(K.size, 0.4), 0.15, 0.1, roots_of=lambda c: keep(c, columns=30))
    char = seen["char"]
    assert _match(tracked_roots(char, 30), companion_roots(char)) < 1e-9


def test_what_it_cannot_follow_goes_to_the_eigenvalues():
    # rows of unrelated polynomials: nothing to follow, and still every root, one to one
    rng = np.random.default_rng(4)
    char = rng.standard_normal((6 * 10, 8))
    char[:, 0] = 1.0
    assert _match(tracked_roots(char, 10), companion_roots(char)) < 1e-9
    # a double root (a real pair meeting on the axis): no certificate, the eigenvalues
    p = np.poly([-1.0, -1.0, -3.0, 2.0])
    char = np.array([p, p * 1.0000001, p])
    assert _match(tracked_roots(char, 3), companion_roots(char)) < 1e-6
    # a grid that does not split into rows of that length: the eigenvalues of each
    assert np.array_equal(tracked_roots(char, 2), companion_roots(char))


def test_the_landscape_s_largest_real_parts_are_the_eigenvalue_path_s(sideways_20kt_roll):  # noqa: F811
    # the whole landscape slice followed along the gain against the default path (eigenvalues in
    # blocks): to 1e-12 (relative; absolute below 1 1/s)
    from cosim.fit import Bounds
    from cosim.landscape import stability_grid
    from cosim.margins import PlantResponse
    from cosim.margins_grid import pilot_loop_max_real_grid, pilot_margins_grid
    from cosim.settings import PilotSettings

    for record in (sideways_20kt_roll, json.loads((ROOT / "models" / "plants" / "yaw.json").read_text())):
        pr = PlantResponse.from_record(record)
        pilot = PilotSettings()
        fk, fl, pm, worst = stability_grid(pr, Bounds(), 0.3, pilot, points=30)
        K, T = np.meshgrid(fk, fl)
        m = pilot_margins_grid(pr, K, T, 0.3, pilot.tau_s, pilot.TN_s)
        want = pilot_loop_max_real_grid(pr, K, T, 0.3, pilot.tau_s, pilot.TN_s, m["crossover_rad_s"])
        assert np.all(np.abs(worst - want) <= 1e-12 * np.maximum(np.abs(want), 1.0))
