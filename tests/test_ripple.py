"""The inverse simulation's attitude ripple: its source in the zero dynamics of the path
constraint, its measure in inverse.json, and the pilot-like smoothed path that removes it."""

import json
import math
from functools import partial

import numpy as np
import pytest

from cosim import inverse, inversefiles, mte
from cosim.errors import CosimError
from cosim.ripple import path_zeros, ripple_measures, smoothed_path, transmission_zeros

PILOT_LIKE_S = 0.4


@pytest.fixture(scope="module")
def hover_zeros():
    model = inverse.default_model()
    tr = model.trim(0.0)
    return path_zeros(partial(inverse.augmented_derivative, model), tr.x, tr.u)


def test_transmission_zeros_of_a_known_system():
    """G(s) = (s + 2) / ((s + 1)(s + 3)) in controllable form has its one zero at -2."""
    A = np.array([[0.0, 1.0], [-3.0, -4.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[2.0, 1.0]])
    assert transmission_zeros(A, B, C) == pytest.approx(np.array([-2.0]))


def test_the_path_constraint_has_a_lightly_damped_pitch_zero_pair_near_5_rad_s(hover_zeros):
    pairs = [z for z in hover_zeros if z.imag > 0.1]
    near = [z for z in pairs if 4.5 < abs(z) < 6.0]
    assert len(near) == 1
    zeta = -near[0].real / abs(near[0])
    assert 0.0 < zeta < 0.15  # lightly damped: what the exact inverse leaves ringing
    assert any(7.5 < abs(z) < 9.5 for z in pairs)  # the roll pair


@pytest.mark.slow
def test_the_ripple_is_at_the_zero_frequency_and_does_not_move_with_the_method(hover_zeros):
    """Step and position-correction time constant leave the ripple alone: it is physics."""
    fp = mte.path("quick-hop", 1)
    base = ripple_measures(inverse.fly("quick-hop", 1))
    w_zero = abs(next(z for z in hover_zeros if z.imag > 0.1 and 4.5 < abs(z) < 6.0))
    assert base["peak_rad_s"] == pytest.approx(w_zero, rel=0.1)
    assert base["band_rms_deg"] > 1.0
    for kwargs in ({"step_s": 0.1}, {"tau_pos_s": 3.0, "tau_psi_s": 3.0}):
        other = ripple_measures(inverse.solve(fp, **kwargs))
        assert other["peak_rad_s"] == pytest.approx(base["peak_rad_s"], rel=0.05)
        assert other["band_rms_deg"] == pytest.approx(base["band_rms_deg"], rel=0.1)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["quick-hop", "side-step"])
def test_the_pilot_like_path_removes_two_thirds_of_the_level_1_ripple_on_the_path(name):
    exact = inverse.fly(name, 1)
    pilot = inverse.fly(name, 1, smoothing_s=PILOT_LIKE_S)
    assert ripple_measures(pilot)["band_rms_deg"] <= ripple_measures(exact)["band_rms_deg"] / 3.0
    assert pilot.path_error_m.max() < 0.01 and exact.path_error_m.max() < 0.01
    # it is the same task: within a few centimetres of the MTE's path shifted by the lead-in
    lead = 4.0 * PILOT_LIKE_S
    t = pilot.time_s
    task = pilot.path.at(t).pos - mte.path(name, 1).at(t - lead).pos
    assert np.abs(task).max() < 1.0
    assert pilot.duration_s == pytest.approx(exact.duration_s + 2 * lead)
    assert np.all(pilot.residual[1:] <= inverse.TOL)


def test_smoothed_path_is_the_gaussian_average_and_starts_steady():
    fp = mte.path("side-step", 2)
    sm = smoothed_path(fp, 0.3)
    p0 = sm.at(np.array([0.0]))
    assert np.abs(p0.vel).max() < 1e-6 and np.abs(p0.acc).max() < 1e-5
    t = np.array([3.0])
    tau = np.linspace(-3.0, 3.0, 6001)
    w = np.exp(-0.5 * (tau / 0.3) ** 2)
    direct = (fp.at(t - 1.2 + tau).pos * w[:, None]).sum(axis=0) / w.sum()
    assert sm.at(t).pos[0] == pytest.approx(direct, abs=1e-3)  # the kernel is cut at 4 sigma
    with pytest.raises(CosimError):
        smoothed_path(fp, 0.0)


def test_inverse_json_records_the_ripple(tmp_path):
    res = inverse.fly("side-step", 1)
    inversefiles.write(res, tmp_path)
    meta = json.loads((tmp_path / "inverse.json").read_text())
    assert meta["ripple"]["band_rms_deg"] == pytest.approx(ripple_measures(res)["band_rms_deg"])
    assert meta["ripple"]["rms_deg"] > meta["ripple"]["band_rms_deg"] * 0.5
    assert meta["path_smoothing_s"] == 0.0
    assert math.isfinite(meta["ripple"]["peak_rad_s"])
