"""Issue 15, item 5: the nonlinear FMU as the vendor-style plant it is (``--increments``, ``--drive``).

The nonlinear FMU takes absolute controls and gives absolute attitudes, starting trimmed. The
loop runs about its trim (cosim.operating): the pilot's output is an increment on the input's
trim, read from the FMU (its start value, or a calculated output such as trim_theta_1s), and
the attitude is the output's change from its value when initialisation ends.
"""

import json

import fmpy
import numpy as np
import pytest
from click.testing import CliRunner

from cosim import inverse, master
from cosim.axes import CONTROLS
from cosim.cli import main
from cosim.plant import Plant, PlantSpec
from cosim.protocol import FMUError
from tests.test_nonlinear_fmu import _nonlinear_fmu


def _starts(path):
    md = fmpy.read_model_description(str(path))
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "input"}


def _drive_files(tmp_path, inv, skip):
    """The inverse simulation's other controls as --drive files (time s, rad), one sample past
    the end so that the last communication step is covered."""
    args = []
    for i, c in enumerate(CONTROLS):
        if c == skip:
            continue
        f = tmp_path / f"{c}.csv"
        t = list(inv.time_s) + [float(inv.time_s[-1]) + 0.05]
        v = list(inv.controls_rad[:, i]) + [float(inv.controls_rad[-1, i])]
        f.write_text("time,value\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, v)))
        args += ["--drive", f"{c}={f}"]
    return args


def _drives(inv, skip):
    t = tuple(float(a) for a in inv.time_s) + (float(inv.time_s[-1]) + 0.05,)
    return tuple((c, t, tuple(float(a) for a in inv.controls_rad[:, i]) + (float(inv.controls_rad[-1, i]),))
                 for i, c in enumerate(CONTROLS) if c != skip)


def test_increments_run_about_the_fmus_own_trim():
    path = _nonlinear_fmu()
    start = _starts(path)["theta_1s"]
    with Plant(path, "theta_1s", "theta", increments="start") as p:
        p.reset()
        trim_u, trim_y = p.operating_point
        assert trim_u == start  # the input's start value, as the model description gives it
        assert p.get_output() == 0.0 and abs(trim_y) > 0.01  # a hover trim has a nose-up attitude
        for k in range(300):  # no pilot output: the aircraft holds its trim
            p.set_input(0.0)
            p.do_step(0.01 * k, 0.01)
        assert abs(np.degrees(p.get_output())) < 0.01
    # a trim the FMU computes from its parameters: the calculated output trim_theta_1s
    with Plant(path, "theta_1s", "theta", params={"speed_kt": 60.0}, increments="trim_theta_1s") as p:
        p.reset()
        fmu_trim = p.fmu.getReal([p.binding.element("trim_theta_1s", ("output",), "").vr])[0]
        assert p.operating_point[0] == fmu_trim and abs(fmu_trim - start) > 1e-3
    # without increments nothing changes: the loop's input and output are the FMU's own
    with Plant(path, "theta_1s", "theta") as p:
        p.reset()
        assert p.operating_point == (0.0, 0.0) and p.get_output() > 0.01


def test_increments_refuse_an_unknown_trim_variable_and_libcosim():
    with pytest.raises(FMUError, match="input trim 'nowhere' is not in"):
        Plant(_nonlinear_fmu(), "theta_1s", "theta", increments="nowhere")
    from cosim.libcosim import LibcosimSpec

    with pytest.raises(FMUError, match="does not run --increments"):
        LibcosimSpec(PlantSpec(str(_nonlinear_fmu()), "theta_1s", "theta", increments="start")).open()


@pytest.mark.parametrize("name", ["heli_nonlinear.fmu", "heli_nonlinear_fmi3.fmu"])
def test_both_engines_fly_the_driven_nonlinear_plant_alike(name):
    inv = inverse.fly("quick-hop", 1)
    spec = PlantSpec(str(_nonlinear_fmu(name)), "theta_1s", "theta", drives=_drives(inv, "theta_1s"),
                     increments="start")
    with spec.open() as p:
        a = master.simulate(p, inv.reference(), 0.16, 0.6, 0.1, engine="fmpy")
        b = master.simulate(p, inv.reference(), 0.16, 0.6, 0.1, engine="compiled")
    assert np.max(np.abs(a.response_rad - b.response_rad)) < 1e-12
    # the pilot follows the quick-hop's nose-down/nose-up command on the nonlinear aircraft
    assert master.vaf(a.reference_rad, a.response_rad) > 80.0


@pytest.mark.slow
def test_cosim_fit_on_the_nonlinear_fmu(tmp_path):
    inv = inverse.fly("quick-hop", 1)
    out = tmp_path / "fit"
    args = ["fit", "--fmu", str(_nonlinear_fmu()), "--input", "theta_1s", "--output", "theta", "--increments",
            *_drive_files(tmp_path, inv, "theta_1s"), "--mte", "quick-hop", "--level", "1", "--splits", "1",
            "--workers", "1", "--out", str(out)]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    fit = json.loads((out / "fit.json").read_text())
    assert fit["provenance"]["plant"]["increments"] == "start"
    assert len(fit["provenance"]["plant"]["drives"]) == 3
    p = fit["parameters"]
    assert 0.1 <= p["Kp"] <= 0.3 and np.isfinite(fit["cost"])
    # a pilot that tracks: the command is the attitude change the quick-hop asks for
    assert fit["vaf"] > 80.0
    # the fit's history is the loop it found, in both engines' terms the same
    spec = PlantSpec(str(_nonlinear_fmu()), "theta_1s", "theta", drives=_drives(inv, "theta_1s"), increments="start")
    with spec.open() as plant:
        h = master.simulate(plant, inv.reference(), p["Kp"], p["TL"], p["TI"])
    assert master.cost(h.time_s, h.reference_rad, h.response_rad) == pytest.approx(fit["cost"], rel=1e-9)
