"""`cosim bode`: the plant's frequency response measured through the FMU (issue 12)."""

import json

import numpy as np
import pandas as pd
import pytest

from cosim.margins import PlantResponse
from tests.conftest import ROOT
from tests.test_cli import run


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["pitch", "roll", "yaw"])
def test_bode_agrees_with_the_plant_data(axis, tmp_path):
    r = run("bode", "--fmu", ROOT / "fmus" / f"heli_{axis}.fmu", "--omega", "0.3:20:25", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    frame = pd.read_csv(tmp_path / "bode.csv")
    assert {"omega_rad_s", "magnitude_dB", "phase_deg", "residual"} <= set(frame)
    assert (tmp_path / "bode.png").stat().st_size > 5000
    rec = json.loads((ROOT / "models" / "plants" / f"{axis}.json").read_text())
    exact = PlantResponse.from_record(rec, frame.omega_rad_s.to_numpy()).response
    measured = frame.real.to_numpy() + 1j * frame.imag.to_numpy()
    assert np.max(np.abs(20 * np.log10(np.abs(measured / exact)))) < 0.5
    assert np.max(np.abs(np.degrees(np.angle(measured / exact)))) < 3.0
    # the phase column is the same response, continuous
    assert np.allclose(np.exp(1j * np.radians(frame.phase_deg)), measured / np.abs(measured), atol=1e-6)


@pytest.mark.slow
@pytest.mark.cbuild
def test_bode_on_a_vendor_fmu_with_holds_params_and_sign(tmp_path):
    from tests.test_vendor import build_attitude_lab, lab_args
    from cosim.fmubuild import build_native_fmu
    from tests.test_vendor import VENDOR, ours_args

    lab = build_attitude_lab(tmp_path)
    ours = build_native_fmu(VENDOR / "EquivPitch.mo", "EquivPitch", tmp_path / "equiv.fmu", fmi_version="2")
    fmus = {"lab": lab, "ours": ours}
    a, b = tmp_path / "a", tmp_path / "b"
    assert run("bode", *lab_args(fmus), "--omega", "0.5:10:8", "--out", a).exit_code == 0
    assert run("bode", *ours_args(fmus), "--omega", "0.5:10:8", "--out", b).exit_code == 0
    fa, fb = pd.read_csv(a / "bode.csv"), pd.read_csv(b / "bode.csv")
    assert np.allclose(fa.magnitude_dB, fb.magnitude_dB, atol=0.05)
    assert np.allclose(fa.phase_deg, fb.phase_deg, atol=0.5)


@pytest.mark.parametrize("grid", ["1:0.5:10", "0.1:30", "0:10:5", "0.1:30:1"])
def test_bad_grid_is_one_line_and_exit_2(grid, tmp_path):
    r = run("bode", "--fmu", ROOT / "fmus" / "heli_pitch.fmu", "--omega", grid, "--out", tmp_path)
    assert r.exit_code == 2 and r.output.strip().startswith("error:"), r.output


def test_growth_rate_and_dwell_window():
    from cosim.bode import MAX_WINDOW_S, dwell_window_s, growth_rate

    t = np.arange(0.0, 40.0, 0.01)
    assert growth_rate(t, np.exp(0.2 * t) * np.sin(2.0 * t)) == pytest.approx(0.2, rel=0.05)
    assert growth_rate(t, np.exp(-0.3 * t) * np.sin(2.0 * t)) == 0.0
    assert dwell_window_s(1.0) == 30.0  # three periods (18.8 s) are less than 30 s
    assert dwell_window_s(0.3) == pytest.approx(3 * 2 * np.pi / 0.3)
    assert dwell_window_s(0.1) == pytest.approx(2 * np.pi / 0.1)  # one period: three exceed MAX_WINDOW_S
    assert 3 * 2 * np.pi / 0.1 > MAX_WINDOW_S
    assert dwell_window_s(0.1, longest_s=40.0) == pytest.approx(2 * np.pi / 0.1)  # never under one period


@pytest.mark.slow
def test_bode_below_the_phugoid_leaves_out_what_the_growing_loop_cannot_measure(tmp_path):
    # the hover yaw plant's phugoid (+0.23 1/s) grows through any record: three periods of
    # 0.05 rad/s (377 s) used to run the FMU into the runaway limit; now the slowest
    # frequencies are left out with a notice and the rest agree with the plant data
    r = run("bode", "--fmu", ROOT / "fmus" / "heli_yaw.fmu", "--omega", "0.05:30:40", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    assert "left out" in r.output
    frame = pd.read_csv(tmp_path / "bode.csv")
    assert 20 < len(frame) < 40 and 0.08 < frame.omega_rad_s.iloc[0] < 0.3
    rec = json.loads((ROOT / "models" / "plants" / "yaw.json").read_text())
    exact = PlantResponse.from_record(rec, frame.omega_rad_s.to_numpy()).response
    measured = frame.real.to_numpy() + 1j * frame.imag.to_numpy()
    assert np.max(np.abs(20 * np.log10(np.abs(measured / exact)))) < 0.5
    assert np.max(np.abs(np.degrees(np.angle(measured / exact)))) < 3.0


@pytest.mark.slow
def test_a_margin_fit_without_plant_data_measures_the_unstable_hover_plant(tmp_path):
    # the fit measures 0.05-60 rad/s; the hover pitch loop grows, and this used to stop the fit
    # with a runaway output at t = 220 s
    r = run("fit", "--fmu", ROOT / "fmus" / "heli_pitch.fmu", "--mte", "quick-hop", "--level", "1",
            "--min-phase-margin", "30", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    fit = json.loads((tmp_path / "fit.json").read_text())
    assert fit["constraints"]["plant_response"] == "measured through the FMU"
    assert fit["margins"]["phase_margin_deg"] >= 30.0 - 1e-6
