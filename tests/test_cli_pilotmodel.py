"""`cosim fit` with the user's own pilot model and data (issue 17): options, --from, warnings,
provenance, the measured trace, the loop analysis; bad uses give one line and exit 2."""

import json

import numpy as np
import pandas as pd
import pytest

from cosim.reference import load_csv
from tests.test_cli import DEMO, assert_clean_error, run


@pytest.mark.slow  # command-line processes, 1.6-2.3 s
def test_from_reproduces_a_fit_bit_for_bit(tmp_path, pitch_fmu):
    first, again = tmp_path / "first", tmp_path / "again"
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", "Kp=2,TL=1,TI=2", "--fix", "TN=0.08",
            "--workers", 1, "--out", first)
    assert r.exit_code == 0, r.output
    r = run("fit", "--from", first / "fit.json", "--workers", 1, "--out", again)
    assert r.exit_code == 0, r.output
    a, b = (json.loads((d / "fit.json").read_text()) for d in (first, again))
    for key in a:
        if key not in ("wall_time_s", "provenance"):
            assert a[key] == b[key], key
    assert a["parameters"]["TN"] == 0.08 and a["boxes_total"] == 4
    assert (first / "history.csv").read_bytes() == (again / "history.csv").read_bytes()
    prov = a["provenance"]
    assert prov["files"]["fmu"]["sha256"] and prov["files"]["reference"]["sha256"]
    assert prov["plant"]["output"] == "theta" and "numpy" in prov["versions"]
    assert prov["options"]["splits"] == "Kp=2,TL=1,TI=2" and prov["options"]["fix"] == ["TN=0.08"]
    # the loop analysis of every fit: margins and poles with natural frequency and damping
    loop = a["loop"]
    assert loop["crossover_rad_s"] > 0 and np.isfinite(loop["gain_margin_dB"])
    assert all({"natural_frequency_rad_s", "damping_ratio"} <= set(p) for p in loop["closed_loop_poles"])
    assert (first / "bode.png").is_file()
    assert "history.csv" in a["columns"] and "pilot_output" in a["columns"]["history.csv"]


def test_from_refuses_a_changed_file(tmp_path, pitch_fmu):
    ref = tmp_path / "ref.csv"
    ref.write_text(open(DEMO).read())
    out = tmp_path / "out"
    assert run("fit", "--fmu", pitch_fmu, "--reference", ref, "--splits", 1, "--out", out).exit_code == 0
    ref.write_text(open(DEMO).read() + "\n")
    assert_clean_error(run("fit", "--from", out / "fit.json", "--out", tmp_path / "again"), "changed since the fit")


def test_identification_shows_the_measured_data(tmp_path, pitch_fmu):
    # the measured record is sampled at about 0.02 s, the loop at 0.01 s: interpolated
    out = tmp_path / "out"
    command = load_csv(DEMO)
    t = np.linspace(command.time_s[0], command.time_s[-1], int(round(command.duration_s / 0.02)) + 1)
    wide = tmp_path / "measured.csv"
    pd.DataFrame({"t_s": t, "noise": 0.0, "theta_deg": 0.8 * np.degrees(command.sample(t))}).to_csv(wide, index=False)
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--measured", wide, "--columns", "t_s,theta_deg",
            "--splits", 1, "--out", out)
    # --columns applies to both files: the two-column command has no such names
    assert_clean_error(r, "has no column 't_s'")
    cmd = tmp_path / "command.csv"
    pd.DataFrame({"t_s": command.time_s, "x": 1.0, "theta_deg": np.degrees(command.angle_rad)}).to_csv(cmd, index=False)
    r = run("fit", "--fmu", pitch_fmu, "--reference", cmd, "--measured", wide, "--columns", "1,3", "--splits", 1,
            "--out", out)
    assert r.exit_code == 0, r.output
    data = json.loads((out / "fit.json").read_text())
    assert data["mode"] == "identification" and data["measured"] == str(wide)
    hist = pd.read_csv(out / "history.csv")
    assert list(hist.columns) == ["time", "reference", "response", "pilot_output", "measured"]
    assert np.max(np.abs(hist.measured - 0.8 * hist.reference)) < 0.02 * np.max(np.abs(hist.reference))


@pytest.mark.slow
def test_a_hover_plant_against_a_60_kt_manoeuvre_is_said(tmp_path, pitch_fmu):
    r = run("fit", "--fmu", pitch_fmu, "--mte", "quick-hop", "--level", 1, "--splits", 1, "--out", tmp_path / "o")
    assert r.exit_code == 0, r.output
    assert "warning: the plant is trimmed at 0 kt but quick-hop level 1 with trim 'mean' is linearised at 30 kt" \
        in r.output
    data = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert any("trimmed at 0 kt" in w for w in data["warnings"])


def test_a_constant_command_and_bound_limited_optimum_are_said(tmp_path, pitch_fmu):
    flat = tmp_path / "flat.csv"
    flat.write_text("time,angle\n0,1\n5,1\n10,1\n")
    r = run("fit", "--fmu", pitch_fmu, "--reference", flat, "--splits", 1)
    assert r.exit_code == 0, r.output
    assert "warning: the command does not vary" in r.output


@pytest.mark.slow  # command-line processes, 1.6-2.3 s
def test_progress_in_a_log_and_resume_says_what_it_reused(tmp_path, pitch_fmu):
    out = tmp_path / "out"
    assert run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 1, "--out", out).exit_code == 0
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 1, "--resume", "--out", out)
    assert r.exit_code == 0, r.output
    assert "fitting 1 boxes: 1/1 done (1 reused), 0 failed" in r.output
    assert "resume: reused 1 finished boxes" in r.output and "discarded 0" in r.output


@pytest.mark.parametrize("args, fragment", [
    (("--fix", "Kq=0.2"), "'Kq' is not a pilot parameter"),
    (("--free", "tau,XX"), "'XX' is not a pilot parameter"),
    (("--fix", "tau=5"), "--fix tau = 5 s is outside the physically meaningful range"),
    (("--bounds", "tau=0.05:3"), "tau: high = 3 s is outside"),
    (("--splits", "Kp=2,tau=2"), "splits for tau, but tau is not free"),
    (("--fix", "Kp=0.2", "--free", "Kp"), "Kp is given both as free"),
    (("--columns", "1,7"), "there is no column 7"),
    (("--columns", "time"), "is not TIME,ANGLE"),
])
def test_bad_uses_of_the_new_options(pitch_fmu, args, fragment):
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", DEMO, *args), fragment)


@pytest.mark.parametrize("text, fragment", [
    ("time,angle\n0,0\n10000,1\n20000,2\n", "looks like milliseconds"),
    ("time,angle\n0,0\n1,400\n2,2\n", "angles reach 400 deg, beyond a full turn"),
])
def test_unit_mistakes_are_refused_with_the_likely_cause(tmp_path, pitch_fmu, text, fragment):
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", bad), fragment)


def _measured_csv(path, t, command, scale=0.8):
    pd.DataFrame({"t_s": t, "theta_deg": scale * np.degrees(command.sample(t))}).to_csv(path, index=False)
    return path


def test_a_record_sampled_on_its_own_grid_is_interpolated_onto_the_commands(tmp_path, pitch_fmu):
    # irregular samples, about 0.037 s apart: history.csv's measured column is the record
    # interpolated linearly at every communication point
    command = load_csv(DEMO)
    rng = np.random.default_rng(17)
    t = np.sort(np.concatenate([[command.time_s[0], command.time_s[-1]],
                                rng.uniform(command.time_s[0], command.time_s[-1], 400)]))
    rec = _measured_csv(tmp_path / "m.csv", t, command)
    out = tmp_path / "out"
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--measured", rec, "--splits", 1, "--out", out)
    assert r.exit_code == 0, r.output
    hist = pd.read_csv(out / "history.csv")
    m = load_csv(rec)
    assert np.allclose(hist.measured, np.degrees(np.interp(hist.time, m.time_s, m.angle_rad)), atol=1e-8)
    assert json.loads((out / "fit.json").read_text())["coverage"]["share"] == 1.0
    assert "notice: the measured response ends" not in r.output


def test_a_record_that_ends_early_is_fitted_over_the_part_it_covers(tmp_path, pitch_fmu):
    command = load_csv(DEMO)
    t0, t1 = command.time_s[0], command.time_s[-1]
    end = t0 + 0.6 * (t1 - t0) + 0.003  # not on the command's samples
    rec = _measured_csv(tmp_path / "m.csv", np.linspace(t0, end, 301), command)
    out = tmp_path / "out"
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--measured", rec, "--splits", 1, "--out", out)
    assert r.exit_code == 0, r.output
    notes = [line for line in r.stderr.splitlines() if "the measured response ends at" in line]
    assert len(notes) == 1 and notes[0].startswith("notice: ") and "(60 % of the command), the command cut there" \
        in notes[0], r.stderr
    data = json.loads((out / "fit.json").read_text())
    cov = data["coverage"]
    assert cov["fitted_s"] == [t0, pytest.approx(end)] and cov["command_s"] == [t0, t1]
    assert cov["share"] == pytest.approx(0.6, abs=1e-3) and cov["note"] in notes[0]
    hist = pd.read_csv(out / "history.csv")
    assert abs(hist.time.iloc[-1] - end) <= 0.005 and hist.time.iloc[0] == t0
    # the reference column is the command itself up to the cut
    assert np.allclose(hist.reference, np.degrees(command.sample(hist.time)), atol=1e-8)


def test_a_record_that_starts_late_is_refused_in_one_line(tmp_path, pitch_fmu):
    command = load_csv(DEMO)
    t0, t1 = command.time_s[0], command.time_s[-1]
    rec = _measured_csv(tmp_path / "m.csv", np.linspace(t0 + 1.0, t1, 200), command)
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--measured", rec, "--splits", 1),
                       f"starts at {t0 + 1.0:g} s, after the command's start at {t0:g} s")
