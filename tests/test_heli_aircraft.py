"""--aircraft FILE wherever the flight model is used (issue 13, item 4): the flight model, the
inverse simulation, the study's options and the commands inverse, fit --mte, study, heli plants.

The only data set shipped is the Lynx (cosim/data/lynx.json); another aircraft is tested here as
a copy of it with one fact changed (the mass), so that the file is shown to be the one used.
"""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from cosim import inverse
from cosim.cli import main
from cosim.errors import CosimError
from cosim.heli import Helicopter
from cosim.heli.plants import plant_records
from tests.conftest import ROOT

LYNX_FILE = ROOT / "cosim" / "data" / "lynx.json"


@pytest.fixture(scope="module")
def heavy(tmp_path_factory):
    """The Lynx data set with 10 % more mass: a second aircraft file."""
    data = json.loads(LYNX_FILE.read_text())
    data["name"] = "Lynx, 10 % heavier (test)"
    data["mass"]["mass_kg"]["value"] *= 1.1
    p = tmp_path_factory.mktemp("aircraft") / "heavy.json"
    p.write_text(json.dumps(data))
    return p


def test_the_lynx_file_named_is_the_default_model():
    x = np.zeros(11)
    x[9], x[10] = 35.0, 2.0e4
    u = np.radians([14.0, 1.0, 0.5, 12.0])
    assert np.array_equal(Helicopter(aircraft=str(LYNX_FILE)).f(x, u), Helicopter().f(x, u))


@pytest.mark.slow
def test_inverse_simulation_flies_the_file_given(heavy):
    base = inverse.fly("side-step", 3)
    same = inverse.fly("side-step", 3, aircraft=str(LYNX_FILE))
    assert np.array_equal(base.controls_rad, same.controls_rad)
    other = inverse.fly("side-step", 3, aircraft=heavy)
    # the heavier aircraft needs more collective from the first (hover) step on
    assert other.controls_rad[0, 0] > base.controls_rad[0, 0] + np.radians(0.5)
    assert other.path_error_m.max() < 0.01
    assert inverse.default_model(aircraft=heavy).mass_kg == pytest.approx(1.1 * Helicopter().mass_kg)


def test_study_options_take_the_file_and_check_it(heavy, tmp_path):
    from cosim.study import StudyOptions

    assert StudyOptions(aircraft=str(heavy)).aircraft == str(heavy.resolve())
    assert StudyOptions().aircraft is None
    with pytest.raises(CosimError, match="cannot read aircraft data"):
        StudyOptions(aircraft=str(tmp_path / "none.json"))


def test_plants_of_the_lynx_file_are_the_committed_ones():
    committed = {a: json.loads((ROOT / "models" / "plants" / f"{a}.json").read_text()) for a in ("pitch", "roll", "yaw")}
    now = plant_records(Helicopter(aircraft=str(LYNX_FILE)))
    for axis, rec in committed.items():
        assert np.allclose(rec["num"], now[axis]["num"], rtol=1e-8, atol=0)
        assert np.allclose(rec["den"], now[axis]["den"], rtol=1e-8, atol=0)


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_commands_accept_aircraft(heavy, tmp_path):
    res = _run("inverse", "side-step", "--level", "3", "--aircraft", heavy, "--out", tmp_path / "inv")
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "inv" / "inverse.json").read_text())
    assert rec  # written
    res = _run("heli", "plants", "--aircraft", heavy, "--out", tmp_path / "plants")
    assert res.exit_code == 0, res.output
    assert "10 % heavier" in json.loads((tmp_path / "plants" / "roll.json").read_text())["source"]
    for args in (("study", "--mte", "side-step", "--levels", "3"), ("inverse", "side-step", "--level", "3")):
        res = _run(*args, "--aircraft", tmp_path / "missing.json", "--out", tmp_path / "x")
        assert res.exit_code == 2 and "cannot read aircraft data" in res.output, res.output
    res = _run("fit", "--fmu", ROOT / "fmus" / "heli_roll.fmu", "--reference", tmp_path / "r.csv",
               "--aircraft", heavy, "--out", tmp_path / "fit")
    assert res.exit_code == 2 and "--aircraft needs --mte" in res.output, res.output
