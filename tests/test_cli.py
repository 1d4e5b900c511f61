"""The command line: end to end, and one clear line with exit status 2 for every bad input."""

import json
import subprocess
import sys
import zipfile

import pandas as pd
import pytest
from click.testing import CliRunner

from cosim.cli import main
from tests.conftest import ROOT

DEMO = str(ROOT / "cosim" / "data" / "demo_reference.csv")


def run(*args):
    result = CliRunner().invoke(main, [str(a) for a in args])
    return result


def assert_clean_error(result, *fragments):
    assert result.exit_code == 2, result.output
    # a SystemExit from ctx.exit, not an escaped exception with a traceback
    assert isinstance(result.exception, SystemExit)
    lines = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, result.output
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.mark.slow
def test_fit_writes_three_files(tmp_path, pitch_fmu):
    out = tmp_path / "out"
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 2, "--out", out)
    assert r.exit_code == 0, r.output
    assert "Kp" in r.output and "VAF" in r.output
    data = json.loads((out / "fit.json").read_text())
    for key in ("parameters", "cost", "vaf", "active_bounds", "boxes", "simulations", "fmu", "reference"):
        assert key in data
    assert set(data["parameters"]) == {"Kp", "TL", "TI", "tau", "TN"}
    assert len(data["boxes"]) == 8
    hist = pd.read_csv(out / "history.csv")
    assert list(hist.columns) == ["time", "reference", "response", "pilot_output"]
    # degrees: the demo command peaks at atan(5/g) = 27 deg
    assert hist.reference.abs().max() == pytest.approx(27.0, abs=0.1)
    assert (out / "comparison.png").stat().st_size > 10_000


@pytest.mark.slow
def test_simulate(tmp_path, pitch_fmu):
    out = tmp_path / "sim"
    r = run("simulate", "--fmu", pitch_fmu, "--reference", DEMO, "--kp", 0.2, "--tl", 0.35, "--ti", 0.5, "--out", out)
    assert r.exit_code == 0, r.output
    assert "cost J" in r.output
    assert (out / "history.csv").is_file() and (out / "comparison.png").is_file()


def test_missing_fmu(tmp_path):
    assert_clean_error(run("fit", "--fmu", tmp_path / "none.fmu", "--reference", DEMO), "does not exist")


def test_not_an_fmu(tmp_path):
    text = tmp_path / "text.fmu"
    text.write_text("hello")
    assert_clean_error(run("fit", "--fmu", text, "--reference", DEMO), "not an FMU")
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "no model description")
    assert_clean_error(run("fit", "--fmu", empty, "--reference", DEMO), "no modelDescription.xml")


@pytest.mark.slow  # command-line processes, 1.4-1.5 s
def test_unknown_input_and_output_list_the_existing_ones(pitch_fmu):
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--input", "nope"), "'nope'", "inputs are: u")
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--output", "nope"), "'nope'", "outputs are: theta")


@pytest.mark.parametrize(
    "text, fragment",
    [
        (b"\x00\x01\x02\xff\xfe", "not a readable CSV"),
        (b"0,0\n1,1\n0.5,2\n3,3\n", "not strictly increasing"),
        (b"0,0\n1,nan\n2,2\n", "NaN"),
    ],
)
def test_bad_reference(tmp_path, pitch_fmu, text, fragment):
    p = tmp_path / "ref.csv"
    p.write_bytes(text)
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", p), fragment)


def test_missing_reference(tmp_path, pitch_fmu):
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", tmp_path / "no.csv"), "does not exist")


def test_bad_bounds(pitch_fmu):
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--bounds", "Kp=0.3:0.1"), "Kp", "must be below")


@pytest.mark.slow  # command-line processes, 1.4-1.5 s
def test_real_process_exit_status(tmp_path):
    # the installed console entry point, in its own process
    proc = subprocess.run(
        [sys.executable, "-m", "cosim.cli", "fit", "--fmu", str(tmp_path / "x.fmu"), "--reference", DEMO],
        capture_output=True, text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and proc.stderr.startswith("error:")
    assert "Traceback" not in proc.stderr


def test_bounds_outside_physical_range(pitch_fmu):
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--bounds", "TI=0.1:50"), "physically meaningful")
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--tau", "150"), "tau_s = 150 s")


def test_reference_with_one_column(tmp_path, pitch_fmu):
    p = tmp_path / "one.csv"
    p.write_text("0\n1\n2\n3\n")
    assert_clean_error(run("fit", "--fmu", pitch_fmu, "--reference", p), "1 columns; expected 2")


@pytest.mark.slow
def test_timeout_writes_the_best_so_far_and_resume_finishes(tmp_path, pitch_fmu):
    out = tmp_path / "t"
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 2, "--workers", 1, "--timeout", 1e-9, "--out", out)
    # nothing could finish in a nanosecond: a clean error, and no result claimed
    assert_clean_error(r, "before any box finished")
    assert not (out / "fit.json").exists()
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 2, "--workers", 1, "--out", out, "--resume")
    assert r.exit_code == 0, r.output
    data = json.loads((out / "fit.json").read_text())
    assert data["complete"] is True and len(data["boxes"]) == 8


@pytest.mark.parametrize("option, value, fragment", [
    ("--min-phase-margin", "95", "minimum phase margin must be a number in [0, 90)"),
    ("--min-gain-margin", "nan", "minimum gain margin must be a number in [0, 90)"),
    ("--min-phase-margin", "-1", "minimum phase margin must be a number in [0, 90)"),
])
def test_study_margin_options_are_checked_before_any_work(tmp_path, option, value, fragment):
    result = run("study", option, value, "--out", tmp_path / "s")
    assert_clean_error(result, fragment)
    assert not (tmp_path / "s").exists()
