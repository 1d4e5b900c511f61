"""Every column of the result files is documented with its unit (issue 17, item 8): the files
the commands write (fit, simulate, bode, mte, inverse, heli linearise, crosscheck, fly and a
study case) hold exactly the columns :mod:`cosim.columns` documents, fit.json and
simulate.json carry them, and the README's table is that table."""

import json

import numpy as np
import pandas as pd
import pytest

from cosim.axes import CONTROLS
from cosim.bode import BodeMeasurement
from cosim.cases import SENSITIVITY_COLUMNS, TABLE_COLUMNS
from cosim.columns import (CASE_TABLE_COLUMNS, FILES, FIT_FILES, FLY_HISTORY, SIMULATE_FILES, columns_entry,
                           markdown_table)
from cosim.reference import load_csv
from tests.conftest import ROOT
from tests.test_cli import DEMO, run

NON_ANGLE = "reference [UNIT], response [UNIT], pilot_output [FMU input unit]"


def test_every_documented_column_has_a_unit_and_a_meaning():
    for f, cols in FILES.items():
        for k, (unit, meaning) in cols.items():
            assert unit.strip() and meaning.strip(), (f, k)


def test_the_readme_table_is_the_documented_one():
    assert markdown_table() in (ROOT / "README.md").read_text()


@pytest.mark.slow
def test_fit_and_simulate_write_exactly_the_documented_columns(tmp_path, pitch_fmu):
    tracking, ident, sim = tmp_path / "t", tmp_path / "i", tmp_path / "s"
    assert run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 1, "--workers", 1,
               "--out", tracking).exit_code == 0
    command = load_csv(DEMO)
    rec = tmp_path / "m.csv"
    pd.DataFrame({"t": command.time_s, "deg": 0.9 * np.degrees(command.angle_rad)}).to_csv(rec, index=False)
    assert run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--measured", rec, "--splits", 1, "--workers", 1,
               "--out", ident).exit_code == 0
    assert run("simulate", "--fmu", pitch_fmu, "--reference", DEMO, "--kp", 0.2, "--tl", 0.35, "--ti", 0.5,
               "--out", sim).exit_code == 0
    fits = [json.loads((d / "fit.json").read_text()) for d in (tracking, ident)]
    # every key a fit writes is documented, and every documented key is written by one of them
    written = set(fits[0]) | set(fits[1])
    assert written == set(FILES["fit.json"])
    assert all(f["columns"] == columns_entry(FIT_FILES) for f in fits)
    data = json.loads((sim / "simulate.json").read_text())
    assert set(data) == set(FILES["simulate.json"]) and data["columns"] == columns_entry(SIMULATE_FILES)
    hist = set(pd.read_csv(ident / "history.csv").columns) | set(pd.read_csv(sim / "history.csv").columns)
    assert hist == set(FILES["history.csv"]) - {NON_ANGLE}
    lines = (tracking / "boxes.jsonl").read_text().splitlines()
    assert set(json.loads(lines[0])) == {"fingerprint"}
    assert ", ".join(json.loads(lines[1])) == next(k for k in FILES["boxes.jsonl"] if k != "fingerprint")
    assert set(json.loads(lines[1])) == set(fits[0]["boxes"][0])


def test_bode_and_study_tables_have_the_documented_columns():
    m = BodeMeasurement(np.array([1.0, 2.0]), np.array([1 + 1j, 0.5j]), np.zeros(2), 3)
    assert list(m.frame().columns) == list(FILES["bode.csv"])
    assert list(TABLE_COLUMNS) == list(FILES["table.csv"])
    assert list(SENSITIVITY_COLUMNS) == list(FILES["sensitivity.csv"])


def _documented(name, but=()):
    return set(FILES[name]) - set(but)


def _fit_only(name):
    return {k for k, (unit, meaning) in FILES[name].items() if meaning.startswith("--fit only")}


@pytest.mark.slow
def test_the_mte_inverse_fly_and_linear_files_have_the_documented_columns(tmp_path):
    from cosim import fly, fly_study, inverse, inversefiles, mte
    from cosim.settings import PilotSettings
    from tests.test_nonlinear_fmu import _nonlinear_fmu

    flown = inverse.fly("hover-turn", 3)
    mte.write(flown.path, tmp_path / "mte")
    assert list(pd.read_csv(tmp_path / "mte" / "path.csv").columns) == list(FILES["path.csv"])
    assert set(json.loads((tmp_path / "mte" / "path.json").read_text())) == _documented("path.json")
    inversefiles.write(flown, tmp_path / "inv")
    assert list(pd.read_csv(tmp_path / "inv" / "inverse.csv").columns) == list(FILES["inverse.csv"])
    meta = json.loads((tmp_path / "inv" / "inverse.json").read_text())
    assert set(meta) == _documented("inverse.json")
    # inverse.json's own units entry says the same as the table
    for cols, unit in meta["units"].items():
        for c in cols.split(", "):
            for col in CONTROLS if c == "controls" else (c,):
                assert FILES["inverse.csv"][col][0] == unit.split(" (")[0], col

    res = fly.fly(flown.name, flown.level, 0.15, 0.4, 0.5, fmu_path=_nonlinear_fmu(), flown=flown)
    fly.write(res, tmp_path / "fly")
    assert list(pd.read_csv(tmp_path / "fly" / "history.csv").columns) == list(FILES[FLY_HISTORY])
    assert set(json.loads((tmp_path / "fly" / "fly.json").read_text())) == _documented("fly.json", ["error"])
    # the study's record of a flight that cannot start
    fly_study.fly_case(flown, {"tracking": res.parameters}, tmp_path / "case", tmp_path / "missing.fmu",
                       PilotSettings())
    assert set(json.loads((tmp_path / "case" / "fly" / "fly.json").read_text())) == {"error"} <= set(FILES["fly.json"])

    assert run("heli", "linearise", "--speed", 60, "--out", tmp_path / "lin").exit_code == 0
    assert set(json.loads((tmp_path / "lin" / "linear.json").read_text())) == _documented("linear.json")


def test_crosscheck_writes_the_documented_columns(pitch_fmu, tmp_path):
    for fit, out in ((["--fit", "--splits", 1], tmp_path / "fit"), ([], tmp_path / "plain")):
        r = run("crosscheck", pitch_fmu, "--reference", DEMO, "--masters", "fmpy,compiled", *fit, "--out", out)
        assert r.exit_code == 0, r.output
        for name in ("crosscheck.csv", "runs.csv"):
            expected = [k for k in FILES[name] if fit or k not in _fit_only(name)]
            assert list(pd.read_csv(out / name).columns) == expected, name


@pytest.mark.slow
def test_a_study_case_writes_the_documented_columns(tmp_path):
    from cosim.study import StudyOptions, run_case

    both, alone = tmp_path / "both", tmp_path / "alone"
    run_case("hover-turn", 3, both, StudyOptions(splits=1))
    run_case("hover-turn", 3, alone, StudyOptions(splits=1, methods=("tracking",),
                                                   aircraft=str(ROOT / "cosim" / "data" / "lynx.json")))
    rows = [json.loads((d / "case.json").read_text()) for d in (both, alone)]
    documented = (set(FILES["case.json"]) - {CASE_TABLE_COLUMNS}) | set(TABLE_COLUMNS)
    assert set(rows[0]) | set(rows[1]) == documented
    assert set(rows[0]["margin"]) == documented - {"margin", "methods", "aircraft"}
    # the case folder's other files are the documented ones too
    assert list(pd.read_csv(both / "inverse.csv").columns) == list(FILES["inverse.csv"])
    assert set(json.loads((both / "linear.json").read_text())) == _documented("linear.json")
    for fly_dir in (both / "fly", both / "margin" / "fly"):
        assert list(pd.read_csv(fly_dir / "history.csv").columns) == list(FILES[FLY_HISTORY])
        assert set(json.loads((fly_dir / "fly.json").read_text())) == _documented("fly.json", ["error"])
