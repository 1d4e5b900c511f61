"""The closed-loop poles in numpy alone (cosim.seriesloop) against python-control, bit for bit."""

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from cosim import crossover, seriesloop

ct = pytest.importorskip("control")
ROOT = Path(__file__).resolve().parents[1]
PLANTS = sorted((ROOT / "models" / "plants").glob("*.json"))


def control_poles(parameters, num, den, actuator_tau_s, sign, pade_order=crossover.PADE_ORDER):
    """The poles as python-control 0.10 computes them (crossover.closed_loop_poles before)."""
    p = parameters
    blocks = [ct.tf(sign * np.asarray(num, dtype=float), np.asarray(den, dtype=float)),
              ct.tf([1.0], [actuator_tau_s, 1.0]), ct.tf([p["Kp"] * p["TL"], p["Kp"]], [p["TI"], 1.0]),
              ct.tf([1.0], [p["TN"], 1.0])]
    if p["tau"] > 0:
        blocks.append(ct.tf(*ct.pade(p["tau"], pade_order)))
    loop = ct.ss(blocks[0])
    for b in blocks[1:]:
        loop = loop * ct.ss(b)
    return np.asarray(ct.feedback(loop, 1).poles())


def pilots(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield dict(Kp=rng.uniform(0.05, 0.5), TL=rng.uniform(0.0, 0.8), TI=rng.uniform(0.05, 1.5),
                   tau=float(rng.choice([0.0, 0.15, rng.uniform(0.01, 0.4)])),
                   TN=float(rng.choice([0.0, 0.1, rng.uniform(0.01, 0.3)])))


def both(p, *args):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's "badly conditioned" numerator, said by both
        return crossover.closed_loop_poles(p, *args), control_poles(p, *args)


@pytest.mark.parametrize("path", PLANTS, ids=lambda p: p.stem)
def test_the_poles_of_every_plant_file_equal_python_controls_to_the_bit(path):
    record = json.loads(path.read_text())
    args = (record["num"], record["den"], record["actuator_tau_s"], record["sign"])
    for i, p in enumerate(pilots(40, seed=len(path.stem))):
        ours, theirs = both(p, *args)
        assert ours.dtype == theirs.dtype and ours.shape == theirs.shape
        assert np.array_equal(ours, theirs), p


def test_random_plants_and_edge_cases_equal_python_controls_to_the_bit():
    rng = np.random.default_rng(7)
    plants = [([2.5, 1.0], [1.0, 0.8, 0.3, 0.0]),  # a free integrator
              ([1e-17, 3.0, 1.0], [1.0, 2.0, 0.5]),  # a leading coefficient below 1e-14: trimmed
              ([0.0, 4.0], [2.0, 0.0]),  # an exact leading zero
              ([3.0], [7.0])]  # a static plant
    for order in (2, 4, 6, 9):
        plants.append((list(rng.normal(size=order)), [1.0, *rng.normal(size=order)]))
    fixed = [dict(Kp=0.2, TL=0.0, TI=0.5, tau=0.15, TN=0.1), dict(Kp=0.2, TL=0.3, TI=0.5, tau=0.0, TN=0.0),
             dict(Kp=0.3, TL=0.0, TI=0.2, tau=0.0, TN=0.0)]
    for num, den in plants:
        for p in [*fixed, *pilots(5, seed=len(num))]:
            ours, theirs = both(p, num, den, 0.05, -1.0)
            assert np.array_equal(ours, theirs), (num, den, p)


def test_pade_equals_python_controls():
    for tau in (0.0, 0.05, 0.15, 0.37):
        for n in (1, 3, 10):
            assert [list(x) for x in seriesloop.pade(tau, n)] == [list(x) for x in ct.pade(tau, n)]


def test_a_non_proper_block_is_refused():
    with pytest.raises(ValueError, match="non-proper"):
        seriesloop.state_space([1.0, 0.0, 0.0], [1.0, 1.0])


def test_the_loop_analysis_imports_no_python_control():
    code = ("import sys, json; from cosim import crossover; "
            "crossover.closed_loop_poles(dict(Kp=0.2, TL=0.3, TI=0.5, tau=0.15, TN=0.1), [1.0], [1.0, 1.0, 0.0], "
            "0.05, 1.0); print(json.dumps([m for m in ('control', 'scipy.signal') if m in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert json.loads(out.stdout.splitlines()[-1]) == []
