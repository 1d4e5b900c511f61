"""The study's trim choice: recorded per case, and the top/mean/hover sensitivity table."""

import json
import multiprocessing
import os

import pandas as pd
import pytest
from click.testing import CliRunner

from cosim import executor
from cosim import study as study_mod
from cosim.study import StudyOptions, run_study
from cosim.trimchoice import trim_condition


def _fake_case(mte_name, level, case_dir, options=None):
    """A case that records where it was trimmed and a cost that depends on it."""
    cond = trim_condition(mte_name, level, options.trim)
    os.makedirs(case_dir, exist_ok=True)
    row = {"mte": mte_name, "level": level, "axis": "roll", "trim_choice": cond["choice"],
           "trim_speed_kt": cond["speed_kt"], "cost": 1.0 + cond["speed_kt"], "Kp": 0.2, "TL": 0.3, "TI": 0.4,
           "phase_margin_deg": 10.0, "vaf": 90.0, "closed_loop_stable": True, "status": "ok", "error": ""}
    with open(os.path.join(case_dir, "case.json"), "w") as f:
        json.dump(row, f)
    return row


@pytest.mark.slow
def test_trim_sensitivity_flies_each_choice_once_and_reports_the_table(tmp_path, monkeypatch):
    monkeypatch.setattr(study_mod, "run_case", _fake_case)
    monkeypatch.setattr(executor, "mp_context", lambda: multiprocessing.get_context("fork"))
    out = tmp_path / "s"
    table = run_study(out, mtes=("side-step", "hover-turn"), levels=(1,), workers=2, trim_sensitivity=True)
    table = table[table.method == "tracking"]
    assert list(table.trim_choice) == ["mean", "mean"] and list(table.trim_speed_kt) == [20.0, 0.0]
    # the hover-turn is in the hover under every choice: flown once, in the main folder
    assert sorted(p.name for p in (out / "trim-top").iterdir() if p.is_dir()) == ["side-step_L1"]
    assert sorted(p.name for p in (out / "trim-hover").iterdir() if p.is_dir()) == ["side-step_L1"]
    sens = pd.read_csv(out / "sensitivity.csv")
    assert len(sens) == 6
    side = sens[sens.mte == "side-step"].set_index("trim_choice")
    assert side.loc["top", "trim_speed_kt"] == 40.0 and side.loc["hover", "trim_speed_kt"] == 0.0
    assert side.loc["top", "cost"] == 41.0 and side.loc["mean", "cost"] == 21.0
    assert (sens[sens.mte == "hover-turn"].trim_speed_kt == 0.0).all()
    md = (out / "report.md").read_text()
    assert "## Sensitivity to the trim point" in md and "time-weighted mean ground speed" in md
    assert "Sensitivity to the trim point" in (out / "report.html").read_text()


@pytest.mark.slow
def test_a_case_is_trimmed_where_its_options_say(tmp_path, monkeypatch):
    """run_case trims once at the chosen condition; the plant data say so."""
    from cosim import fmubuild

    class Built(Exception):
        pass

    def stop(**kwargs):
        plant = json.loads((kwargs["plants_dir"] / "roll.json").read_text())
        raise Built(plant["condition"])

    monkeypatch.setattr(fmubuild, "build_all", stop)
    for choice, speed in (("hover", 0.0), ("top", 25.0), ("mean", 12.5), ("7", 7.0)):
        with pytest.raises(Built) as info:
            study_mod.run_case("side-step", 2, tmp_path / choice, StudyOptions(trim=choice))
        cond = info.value.args[0]
        assert cond["speed_kt"] == pytest.approx(speed, abs=1e-6)
        assert cond["track_deg"] == (90.0 if speed else 0.0)


def test_cli_rejects_a_bad_trim(tmp_path):
    from cosim.cli import main

    r = CliRunner().invoke(main, ["study", "--trim", "fast", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "trim must be top, mean, hover" in r.output


def test_fit_trim_says_where_the_plant_should_be(tmp_path, pitch_fmu):
    """cosim fit --mte with --trim: the hover FMU matches --trim hover (no warning) and not
    the default mean (30 kt for the level 1 quick-hop); --trim without --mte is an error."""
    from cosim.cli import main

    runner = CliRunner()
    base = ["fit", "--fmu", str(pitch_fmu), "--mte", "quick-hop", "--level", "1", "--splits", "1"]
    r = runner.invoke(main, base + ["--trim", "hover", "--out", str(tmp_path / "h")])
    assert r.exit_code == 0, r.output
    assert "trimmed at 0 kt" not in r.output
    r = runner.invoke(main, base + ["--out", str(tmp_path / "m")])
    assert "with trim 'mean' is linearised at 30 kt" in r.output
    r = runner.invoke(main, ["fit", "--fmu", str(pitch_fmu), "--trim", "hover", "--reference", "x.csv"])
    assert r.exit_code == 2 and "--trim needs --mte" in r.output
