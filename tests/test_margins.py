"""Margins, loop quality and margin-constrained fits (issue 12)."""

import json
import math

import numpy as np
import pytest

from cosim.margins import PlantResponse, classify_poles, loop_margins, loop_quality
from tests.conftest import ROOT

PLANTS = ROOT / "models" / "plants"


def _record(axis):
    return json.loads((PLANTS / f"{axis}.json").read_text())


def test_margins_of_an_integrator_with_delay_are_the_textbook_ones():
    # L = K e^{-s T}/s: crossover at K, PM = 90 deg - K T, phase crossover at pi/(2T), GM = pi/(2 K T)
    w = np.logspace(-2, 2, 6001)
    K, T = 2.0, 0.3
    m = loop_margins(w, K * np.exp(-1j * w * T) / (1j * w))
    assert m["crossover_rad_s"] == pytest.approx(K, rel=1e-4)
    assert m["phase_margin_deg"] == pytest.approx(90.0 - math.degrees(K * T), abs=0.01)
    assert m["phase_crossover_rad_s"] == pytest.approx(math.pi / (2 * T), rel=1e-4)
    assert m["gain_margin_dB"] == pytest.approx(20 * math.log10(math.pi / (2 * K * T)), abs=0.01)


@pytest.mark.slow
def test_margins_agree_with_python_control_on_the_exact_delay_response():
    import control as ct

    rec = _record("pitch")
    pr = PlantResponse.from_record(rec)
    p = dict(Kp=0.2, TL=0.4, TI=0.3, tau=0.15, TN=0.1)
    q = loop_quality(p, pr)
    from cosim.pilot import precision_pilot_response

    w = np.logspace(-1.3, 1.7, 20000)
    L = precision_pilot_response(w, p["Kp"], p["TL"], p["TI"], p["tau"], p["TN"]) * PlantResponse.from_record(rec, w).response
    gm, pm, wg, wp = ct.stability_margins(ct.frd(L, w))[:4]
    assert q["phase_margin_deg"] == pytest.approx(pm, abs=0.05)
    assert q["gain_margin_dB"] == pytest.approx(20 * math.log10(gm), abs=0.05)


def test_the_hover_phugoid_is_the_plants_own_and_a_pio_is_the_pilots():
    rec = _record("roll")
    ol = np.roots(rec["den"])
    phugoid = ol[(ol.real > 0) & (ol.imag > 0)][0]
    pilot, own = classify_poles([phugoid - 0.01, complex(0.05, 4.7)], ol, 4.7)
    assert list(own) == [phugoid - 0.01] and list(pilot) == [complex(0.05, 4.7)]


def test_loop_quality_of_the_three_kinds():
    pr = PlantResponse.from_record(_record("roll"))
    assert loop_quality(dict(Kp=0.14, TL=0.31, TI=0.1, tau=0.15, TN=0.1), pr)["loop_quality"] == "adequate"
    assert loop_quality(dict(Kp=0.16, TL=0.6, TI=0.1, tau=0.15, TN=0.1), pr)["loop_quality"] == "marginal"
    q = loop_quality(dict(Kp=0.9, TL=0.6, TI=0.1, tau=0.25, TN=0.1), pr)
    assert q["loop_quality"] == "unstable" and q["pilot_loop_max_real_1_per_s"] > 0


def test_measured_response_interpolates_the_plant_data():
    rec = _record("yaw")
    w = np.logspace(-1, 1.5, 60)
    exact = PlantResponse.from_record(rec)
    meas = PlantResponse.from_measurement(w, PlantResponse.from_record(rec, w).response)
    p = dict(Kp=0.15, TL=0.5, TI=0.2, tau=0.15, TN=0.1)
    a, b = loop_quality(p, exact), loop_quality(p, meas)
    assert b["phase_margin_deg"] == pytest.approx(a["phase_margin_deg"], abs=0.5)
    assert "measured" in b["loop_quality_basis"]


@pytest.mark.slow
def test_margin_fit_of_side_step_level_1_keeps_30_deg_at_a_cost_no_lower(tmp_path):
    import control as ct

    from cosim import inverse
    from cosim.fit import FitOptions, MarginConstraints, fit
    from cosim.pilot import precision_pilot_response
    from cosim.plant import PlantSpec

    rec = _record("roll")
    pr = PlantResponse.from_record(rec)
    command = inverse.command("side-step", 1, None)
    spec = PlantSpec(str(ROOT / "fmus" / "heli_roll.fmu"))
    free = fit(spec, command, workers=2, plant_response=pr)
    held = fit(spec, command, options=FitOptions(constraints=MarginConstraints(30.0, None, pr)), workers=2)
    assert held.feasible and held.constraints["min_phase_margin_deg"] == 30.0
    assert held.cost >= free.cost
    # independent: python-control's margins of the exact-delay response on a grid of its own
    w = np.logspace(-1, 1.5, 30001)
    p = held.parameters
    L = precision_pilot_response(w, p["Kp"], p["TL"], p["TI"], p["tau"], p["TN"]) * PlantResponse.from_record(rec, w).response
    pm = ct.stability_margins(ct.frd(L, w))[1]
    assert pm >= 30.0 - 1e-3 and held.margins["phase_margin_deg"] >= 30.0
    # every box reported feasible keeps the margin at the point it reports
    limits, pilot = MarginConstraints(30.0, None, pr), FitOptions().pilot
    kept = [b for b in held.boxes if not b["message"].startswith(("infeasible", "failed"))]
    assert kept and all(limits.violation(b["end"], pilot) == 0.0 for b in kept)
    assert held.loop_quality in ("adequate", "marginal")


@pytest.mark.slow
def test_infeasible_fit_exits_4_with_the_best_reachable_margin(tmp_path):
    from tests.test_cli import run

    out = tmp_path / "yaw"
    r = run("fit", "--fmu", ROOT / "fmus" / "heli_yaw.fmu", "--mte", "hover-turn", "--level", "1",
            "--min-phase-margin", "30", "--plant-data", PLANTS / "yaw.json", "--workers", "2", "--out", out)
    assert r.exit_code == 4, r.output
    assert "infeasible" in r.output
    data = json.loads((out / "fit.json").read_text())
    assert data["feasible"] is False and data["constraints"]["plant_response"] == "plant data"
    b = data["best_reachable"]
    assert 20.0 < b["phase_margin_deg"] < 30.0 and b["Kp"] == pytest.approx(0.1, abs=1e-3)
    assert all(box["message"].startswith("infeasible") for box in data["boxes"])


@pytest.mark.parametrize("args", [("--min-phase-margin", "-5"), ("--min-phase-margin", "120"),
                                  ("--min-phase-margin", "30", "--plant-data", "/nonexistent.json"),
                                  ("--min-gain-margin", "nan")])
def test_bad_margin_options_are_one_line_and_exit_2(args):
    from tests.test_cli import DEMO, run

    r = run("fit", "--fmu", ROOT / "fmus" / "heli_pitch.fmu", "--reference", DEMO, *args)
    assert r.exit_code == 2, r.output
    assert r.output.strip().startswith("error:") and len(r.output.strip().splitlines()) == 1


def test_an_unstable_plant_pole_the_loop_leaves_where_it_was_is_the_plants_own():
    # the hover phugoid under a low yaw gain: the closed-loop pair sits within 1 % of the
    # plant's, above half the crossover; a pair the loop moved near the crossover stays the pilot's
    from cosim.margins import classify_poles

    plant = [0.2168 + 0.565j, 0.2168 - 0.565j, -2.0]
    pilot, own = classify_poles([0.2187 + 0.568j, 0.2187 - 0.568j, -3.0], plant, crossover_rad_s=1.0)
    assert len(own) == 2 and len(pilot) == 1
    pilot, own = classify_poles([0.05 + 0.9j, 0.05 - 0.9j], plant, crossover_rad_s=1.0)
    assert len(own) == 0 and len(pilot) == 2


@pytest.fixture(scope="module")
def sideways_20kt_roll():
    """The side-step level 1 study case's roll plant: trimmed at the MTE's mean speed, 20 kt sideways."""
    from cosim.heli import Helicopter
    from cosim.heli.outputs import linear_record
    from cosim.heli.plants import plant_record
    from cosim.study import characteristic_condition

    c = characteristic_condition("side-step", 1)
    heli = Helicopter()
    trim = heli.trim(c["speed_kt"], track_deg=c["track_deg"])
    _, A, B = linear_record(heli, trim)
    return plant_record(heli, trim, A, B, "roll")


def _nyquist_unstable_count(rec, p):
    """Closed-loop RHP poles from the Nyquist criterion on the exact-delay loop: Z = P + N, N the
    clockwise turns of 1 + L(s) round 0 along the imaginary axis, indented to the right round
    a pole at the origin (the yaw integrator); L -> 0 on the large arc (strictly proper)."""
    def L(s):
        pilot = p["Kp"] * (1 + p["TL"] * s) / (1 + p["TI"] * s) * np.exp(-p["tau"] * s) / (1 + p["TN"] * s)
        return pilot * rec["sign"] * np.polyval(rec["num"], s) / np.polyval(rec["den"], s) / (1 + rec["actuator_tau_s"] * s)

    eps = 1e-5
    w = np.logspace(math.log10(eps), 4, 400001)
    arc = eps * np.exp(1j * np.linspace(-math.pi / 2, math.pi / 2, 2001))
    s = np.concatenate([-1j * w[::-1], arc, 1j * w])
    turns = np.sum(np.diff(np.unwrap(np.angle(1.0 + L(s))))) / (2 * math.pi)  # counter-clockwise
    P = int(np.sum(np.roots(rec["den"]).real > 1e-9))
    return P - int(round(turns))


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["pitch", "roll", "yaw"])
def test_exact_delay_poles_agree_with_pade_10_and_with_the_nyquist_count(axis, sideways_20kt_roll):
    from cosim.crossover import closed_loop_poles
    from cosim.margins import loop_poles

    rec = sideways_20kt_roll if axis == "roll" else _record(axis)
    for p in (dict(Kp=0.13, TL=0.35, TI=0.9, tau=0.15, TN=0.1), dict(Kp=0.3, TL=0.6, TI=0.1, tau=0.15, TN=0.1),
              dict(Kp=0.2, TL=0.2, TI=0.5, tau=0.25, TN=0.1)):
        exact = loop_poles(rec, p["Kp"], p["TL"], p["TI"], p["tau"], p["TN"])
        pade = closed_loop_poles(p, rec["num"], rec["den"], rec["actuator_tau_s"], rec["sign"])
        slow = np.sort_complex(exact[exact.real > -3.0])
        assert slow == pytest.approx(np.sort_complex(pade[pade.real > -3.0]), abs=1e-9)
        # the exact characteristic equation holds at the refined roots
        D = np.polymul(np.polymul(rec["den"], [rec["actuator_tau_s"], 1.0]), np.polymul([p["TI"], 1], [p["TN"], 1]))
        N = rec["sign"] * p["Kp"] * np.polymul(rec["num"], [p["TL"], 1.0])
        f = np.polyval(D, slow) + np.polyval(N, slow) * np.exp(-p["tau"] * slow)
        assert np.all(np.abs(f) <= 1e-8 * (np.abs(np.polyval(D, slow)) + 1e-300))
        assert int(np.sum(exact.real > 0)) == _nyquist_unstable_count(rec, p)


@pytest.mark.parametrize("TL_s, TI_s", [(0.35, 0.925), (0.475, 0.1), (0.1, 0.1), (0.6, 1.2)])
def test_the_sideways_pair_is_held_between_the_plant_pole_and_its_right_half_plane_zero(sideways_20kt_roll, TL_s, TI_s):
    # the plant has an unstable pair (+0.22 +- 0.16j) and a right-half-plane zero pair (+0.04 +-
    # 0.43j): the root locus (exact delay) from the pole runs to the zero over six decades of
    # gain, inside the region classify_poles gives the plant, never into the left half plane
    from cosim.margins import loop_poles

    rec = sideways_20kt_roll
    pr = PlantResponse.from_record(rec)
    ol, zr = pr.plant_poles, pr.plant_zeros
    p0 = ol[(ol.real > 0) & (ol.imag > 0)]
    z = zr[(zr.real > 0) & (zr.imag > 0)]
    assert p0.size == 1 and z.size == 1 and np.sum(ol.real > 0) == 2
    p0, z = p0[0], z[0]
    assert p0.real == pytest.approx(0.217, abs=0.01) and z.real == pytest.approx(0.036, abs=0.01)
    s, track = p0, []
    for k in np.logspace(-4, 2, 200):
        cl = loop_poles(rec, k, TL_s, TI_s, 0.15, 0.1)
        s = cl[np.argmin(np.abs(cl - s))]
        track.append(s)
    track = np.array(track)
    assert track.real.min() > 0.02 and abs(track[-1] - z) < 0.01
    _, own = classify_poles(track, ol, 5.0, zr)
    assert own.size == track.size
    # without the zero the rule would give the pilot the poles the gain moved far from the plant's
    pilot, _ = classify_poles(track, ol, 5.0)
    assert pilot.size > 0


def test_no_pilot_within_the_bounds_stabilises_the_sideways_pair_and_the_attitude_loop_is_adequate(sideways_20kt_roll):
    from cosim.fit import MarginConstraints
    from cosim.margins import loop_poles
    from cosim.settings import PilotSettings

    rec = sideways_20kt_roll
    pilot = PilotSettings()
    # an independent look: a grid over the bounds, the largest real part of every closed-loop pole
    worst = min(float(np.max(loop_poles(rec, k, t, i, pilot.tau_s, pilot.TN_s).real))
                for k in np.linspace(0.1, 0.3, 7) for t in np.linspace(0.1, 0.6, 7) for i in np.linspace(0.1, 1.2, 7))
    assert worst > 0.02
    # a pilot with 30 deg and 6 dB holds the attitude loop; the pair is the plant's, reported
    pr = PlantResponse.from_record(rec)
    p = dict(Kp=0.134535, TL=0.35, TI=0.925, tau=0.15, TN=0.1)
    q = loop_quality(p, pr)
    assert q["phase_margin_deg"] >= 30.0 and q["gain_margin_dB"] >= 6.0 and q["loop_quality"] == "adequate"
    assert q["pilot_loop_max_real_1_per_s"] < 0.0 and q["plant_own_unstable_poles"].startswith("+0.08")
    limits = MarginConstraints(30.0, 6.0, pr)
    values = limits.values([p["Kp"], p["TL"], p["TI"]], PilotSettings())
    assert min(values) >= 0.0 and limits.violation([p["Kp"], p["TL"], p["TI"]], PilotSettings()) == 0.0
    # a pilot-induced oscillation near the crossover stays the pilot's: the tracking estimate of
    # side-step level 3 (5 kt) is unstable at +0.037 +- 2.47j
    assert loop_quality(dict(Kp=0.3, TL=0.117764, TI=0.588067, tau=0.15, TN=0.1), pr)["loop_quality"] != "adequate"


def test_a_measured_response_constrains_the_margins_only():
    from cosim.fit import MarginConstraints
    from cosim.settings import PilotSettings

    rec = _record("pitch")
    w = np.logspace(-1, 1.5, 60)
    meas = PlantResponse.from_measurement(w, PlantResponse.from_record(rec, w).response)
    limits = MarginConstraints(30.0, 6.0, meas)
    assert limits.violation([0.25, 0.6, 0.1], PilotSettings()) == max(0.0, -min(limits.values([0.25, 0.6, 0.1],
                                                                                              PilotSettings())))
    assert not limits.needs_stability and limits.as_dict()["closed_loop_stable"] is False


def test_batch_margins_are_the_scalar_ones_and_the_screen_is_close():
    import itertools

    from cosim.margins import pilot_margins
    from cosim.margins_screen import pilot_margins_batch

    pr = PlantResponse.from_record(_record("roll"))
    X = np.array(list(itertools.product(np.linspace(0.1, 0.3, 3), np.linspace(0.1, 0.6, 3), np.linspace(0.1, 1.2, 3))))
    pm, gm = pilot_margins_batch(pr, X, 0.15, 0.1)
    pm4, gm4 = pilot_margins_batch(pr, X, 0.15, 0.1, stride=4)
    for i, x in enumerate(X):
        m = pilot_margins(pr, *x, 0.15, 0.1)
        for a, a4, b in ((pm[i], pm4[i], m["phase_margin_deg"]), (gm[i], gm4[i], m["gain_margin_dB"])):
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, abs=1e-9)
            # the coarse grid (every 4th frequency) errs most at fast crossovers, where the phase turns
            # quickly: about 1 deg at a -147 deg pilot here, well inside the screen's 5 deg guard
            assert (math.isnan(a4) and math.isnan(b)) or a4 == pytest.approx(b, abs=2.0)


def test_screen_rows_batched_apart_are_the_rows_batched_together():
    from cosim.margins_screen import pilot_margins_batch

    rng = np.random.default_rng(5)
    X = rng.uniform([0.05, 0.1, 0.1], [0.4, 1.0, 1.5], (96, 3))
    X[70:] = X[rng.integers(0, 70, 26)]  # pilots asked for twice, in one call and across calls
    for stride in (1, 4):
        whole = pilot_margins_batch(PlantResponse.from_record(_record("roll")), X, 0.15, 0.1, stride=stride)
        pr = PlantResponse.from_record(_record("roll"))
        cuts = np.sort(rng.choice(np.arange(1, 96), 9, replace=False)).tolist()
        parts = [pilot_margins_batch(pr, X[a:b], 0.15, 0.1, stride=stride) for a, b in zip([0] + cuts, cuts + [96])]
        for j in range(2):
            assert np.concatenate([p[j] for p in parts]).tobytes() == whole[j].tobytes()
        # one row at a time, the rows in reverse: every row computed alone
        alone = [pilot_margins_batch(PlantResponse.from_record(_record("roll")), x, 0.15, 0.1, stride=stride)
                 for x in X[::-1]]
        for j in range(2):
            assert np.array([a[j][0] for a in alone[::-1]]).tobytes() == whole[j].tobytes()
        again = pilot_margins_batch(pr, X[::-1], 0.15, 0.1, stride=stride)  # all from the memo
        assert again[0].tobytes() == whole[0][::-1].tobytes() and again[1].tobytes() == whole[1][::-1].tobytes()
        assert np.isfinite(whole[0]).sum() > 50


def test_a_box_no_pilot_of_which_keeps_the_margins_is_not_searched():
    from cosim.fit import MarginConstraints
    from cosim.fit.objective import SCREEN_SLACK
    from cosim.settings import PilotSettings

    # the hover yaw plant reaches at most about 24 deg within the bounds: every box is screened
    limits = MarginConstraints(30.0, 6.0, PlantResponse.from_record(_record("yaw")))
    assert limits.box_best_slack([[0.1, 0.15], [0.475, 0.6], [0.1, 0.375]], PilotSettings()) < SCREEN_SLACK
    # the hover roll plant: a box holding an adequate pilot (Kp 0.14, TL 0.31 s, TI 0.1 s) is searched
    limits = MarginConstraints(30.0, 6.0, PlantResponse.from_record(_record("roll")))
    assert limits.box_best_slack([[0.1, 0.15], [0.225, 0.35], [0.1, 0.375]], PilotSettings()) > 0.0
    assert limits.box_best_slack([[0.25, 0.3], [0.1, 0.225], [0.925, 1.2]], PilotSettings()) < SCREEN_SLACK


def test_a_box_whose_slsqp_ends_past_a_margin_jump_keeps_the_best_feasible_point_it_visited(sideways_20kt_roll):
    # at 20 kt sideways a new gain crossover appears near 0.24 rad/s as Kp rises past ~0.135:
    # the phase margin jumps from +64 to -36 deg, and SLSQP can end on the far side
    from types import SimpleNamespace

    from cosim.fit import MarginConstraints
    from cosim.fit.objective import best_feasible_visited
    from cosim.settings import PilotSettings

    limits = MarginConstraints(30.0, 6.0, PlantResponse.from_record(sideways_20kt_roll))
    pilot = PilotSettings()
    box = [[0.1, 0.15], [0.35, 0.475], [0.1, 0.375]]
    end, centre, good = (0.15, 0.35, 0.212), (0.125, 0.4125, 0.2375), (0.13, 0.37, 0.1)
    assert limits.violation(list(end), pilot) > 30.0  # the jump: tens of degrees short
    assert limits.violation(list(centre), pilot) == 0.0 and limits.violation(list(good), pilot) == 0.0
    outside = (0.2, 0.4, 0.2)
    visited = SimpleNamespace(cache={end: 140.0, centre: 182.0, good: 150.0, outside: 90.0})
    assert best_feasible_visited(visited, limits, pilot, box) == ([0.13, 0.37, 0.1], 150.0)
    assert best_feasible_visited(SimpleNamespace(cache={end: 140.0}), limits, pilot, box) is None
