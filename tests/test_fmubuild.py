"""The FMU build: native (Modelica -> pymoca -> CasADi -> C) and pythonfmu reference FMUs.

Accuracy is checked against the exact zero-order-hold solution of the plant's state-space
model (scipy.signal.cont2discrete), computed here independently of the FMUs.
"""

import json
import shutil
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.signal import cont2discrete

from cosim.errors import CosimError
from cosim.fmubuild import build_all, build_native_fmu, load_plant, plant_state_space, state_space
from cosim.fmubuild.modelica import axis_model_name, recorded_sha256, write_axis_model

ROOT = Path(__file__).resolve().parents[1]
# a fixed plant, so that the build tests do not move with the flight model
PITCH = ROOT / "tests" / "data" / "seed_pitch.json"
STEP_S = 0.01
DURATION_S = 30.0


def demand(t_s):
    """A pilot-like demand, rad: a step plus two sines (ZOH-held by the master)."""
    return 0.004 * (t_s >= 1.0) + 0.006 * np.sin(0.7 * t_s) + 0.002 * np.sin(3.1 * t_s + 0.3)


class Slave2:
    """Minimal fmpy FMI 2 co-simulation driver."""

    def __init__(self, fmu, name="s"):
        self.md = read_model_description(fmu)
        self.dir = extract(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate()
        self.t = 0.0

    def start(self, params=None):
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        for k, v in (params or {}).items():
            self.s.setReal([self.vr[k]], [v])
        self.s.exitInitializationMode()
        self.t = 0.0

    def run(self, u, steps, output):
        y = np.zeros(len(steps) + 1)
        y[0] = self.s.getReal([self.vr[output]])[0]
        for k, h in enumerate(steps):
            self.s.setReal([self.vr["u"]], [u[k]])
            self.s.doStep(self.t, h)
            self.t += h
            y[k + 1] = self.s.getReal([self.vr[output]])[0]
        return y

    def close(self):
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def exact_zoh(A, B, C, D, u, steps):
    """y at the communication points for u held over each step (exact discretisation)."""
    x = np.zeros(A.shape[0])
    y = np.zeros(len(steps) + 1)
    cache = {}
    for k, h in enumerate(steps):
        if h not in cache:
            cache[h] = cont2discrete((A, B, C, D), h, "zoh")
        Ad, Bd = cache[h][0], cache[h][1]
        x = Ad @ x + Bd[:, 0] * u[k]
        y[k + 1] = (C @ x)[0]
    return y


def simulate(fmu, output="theta", params=None, steps=None):
    steps = np.full(int(round(DURATION_S / STEP_S)), STEP_S) if steps is None else steps
    t = np.concatenate([[0.0], np.cumsum(steps)])[:-1]
    u = demand(t)
    s = Slave2(fmu)
    s.start(params)
    y = s.run(u, steps, output)
    s.close()
    return u, steps, y


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """All FMUs of the seed pitch plant, built into a temporary directory."""
    tmp = tmp_path_factory.mktemp("fmus")
    result = build_all(PITCH.parent, tmp / "fmus", tmp / "modelica")
    return {b.path.name: b.path for b in result}


@pytest.mark.cbuild
def test_build_produces_the_contract_files(built):
    assert {"heli_pitch.fmu", "heli_pitch_fmi3.fmu", "heli_pitch_ref.fmu"} <= set(built)
    for name in ("heli_pitch.fmu", "heli_pitch_ref.fmu"):
        md = read_model_description(built[name])
        assert md.fmiVersion == "2.0" and md.coSimulation is not None
        assert md.coSimulation.canGetAndSetFMUstate
        assert md.coSimulation.canHandleVariableCommunicationStepSize
        var = {v.name: v for v in md.modelVariables}
        assert var["u"].causality == "input" and var["u"].unit == "rad" and float(var["u"].start) == 0.0
        assert var["theta"].causality == "output" and var["theta"].unit == "rad"
        assert var["T_act"].causality == "parameter" and float(var["T_act"].start) == 0.05
        assert float(var["sign"].start) == -1.0
        assert float(var["num[4]"].start) == -0.5254 and float(var["den[3]"].start) == 0.156
    with zipfile.ZipFile(built["heli_pitch.fmu"]) as zf:
        names = set(zf.namelist())
        xml = ElementTree.fromstring(zf.read("modelDescription.xml"))
        build = ElementTree.fromstring(zf.read("sources/buildDescription.xml"))
    assert "binaries/linux64/heli_pitch.so" in names
    assert {"sources/buildDescription.xml", "sources/fmi2_cs.c", "sources/model_ode.c", "sources/model_data.c",
            "sources/modelica/HeliPitch.mo", "sources/modelica/HeliPlants.mo"} <= names
    # every translation unit is listed, for a rebuild from the sources (fmpy compile)
    c_files = ["fmi2_cs.c", "model_ode.c", "model_data.c"]
    assert [f.get("name") for f in xml.iter("File")] == c_files
    assert [f.get("name") for f in build.iter("SourceFile")] == c_files


@pytest.mark.parametrize("name", ["heli_pitch.fmu", "heli_pitch_ref.fmu"])
@pytest.mark.cbuild
def test_fmpy_validate_reports_no_problems(built, name):
    assert validate_fmu(str(built[name])) == []


@pytest.mark.cbuild
def test_native_matches_exact_zoh_solution(built):
    u, steps, y = simulate(built["heli_pitch.fmu"])
    y_exact = exact_zoh(*plant_state_space(load_plant(PITCH)), u, steps)
    scale = np.max(np.abs(y_exact))
    assert scale > 0.05  # the unstable hover plant moves far in 30 s
    assert np.max(np.abs(y - y_exact)) < 1e-10 * max(1.0, scale)


@pytest.mark.cbuild
def test_native_and_reference_agree_to_1e6_rad(built):
    _, _, y_native = simulate(built["heli_pitch.fmu"])
    _, _, y_ref = simulate(built["heli_pitch_ref.fmu"])
    assert np.max(np.abs(y_native - y_ref)) < 1e-6


@pytest.mark.cbuild
def test_variable_communication_steps(built):
    rng = np.random.default_rng(3)
    steps = rng.uniform(0.002, 0.05, 400)
    u, steps, y = simulate(built["heli_pitch.fmu"], steps=steps)
    y_exact = exact_zoh(*plant_state_space(load_plant(PITCH)), u, steps)
    assert np.max(np.abs(y - y_exact)) < 1e-10
    _, _, y_ref = simulate(built["heli_pitch_ref.fmu"], steps=steps)
    assert np.max(np.abs(y_ref - y_exact)) < 1e-10


@pytest.mark.parametrize("name", ["heli_pitch.fmu", "heli_pitch_ref.fmu"])
@pytest.mark.cbuild
def test_parameters_change_the_model(built, name):
    plant = load_plant(PITCH)
    params = {"T_act": 0.12, "sign": 1.0, "den[2]": 0.5}
    den = list(plant.den_monic)
    den[1] = 0.5
    u, steps, y = simulate(built[name], params=params)
    y_exact = exact_zoh(*state_space(0.12, 1.0, plant.num_padded, den), u, steps)
    assert np.max(np.abs(y - y_exact)) < 1e-10


@pytest.mark.parametrize("name", ["heli_pitch.fmu", "heli_pitch_ref.fmu"])
@pytest.mark.cbuild
def test_get_set_state_and_reset_reproduce_the_run(built, name):
    steps = np.full(600, STEP_S)
    u = demand(np.arange(600) * STEP_S)
    s = Slave2(built[name])
    s.start()
    s.run(u[:300], steps[:300], "theta")
    state = s.s.getFMUstate()
    blob = s.s.serializeFMUstate(state)
    t_saved = s.t
    first = s.run(u[300:], steps[300:], "theta")
    s.s.setFMUstate(state)
    s.t = t_saved
    again = s.run(u[300:], steps[300:], "theta")
    restored = s.s.deSerializeFMUstate(blob)
    s.s.setFMUstate(restored)
    s.t = t_saved
    from_blob = s.run(u[300:], steps[300:], "theta")
    s.s.freeFMUstate(state)
    s.s.freeFMUstate(restored)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, from_blob)
    assert abs(first[-1] - first[0]) > 1e-3

    s.s.reset()
    s.start()
    whole = s.run(u, steps, "theta")
    np.testing.assert_array_equal(whole[300:], first)
    s.close()


@pytest.mark.cbuild
def test_a_reset_keeps_what_the_parameters_give_only_while_they_are_the_same(built):
    """After fmi2Reset the exact step's matrices (and the output's and substep's Jacobians) are
    used again only for parameters equal to the bit to those they were made for: a run with
    new parameters after a reset is a fresh instance's run with them, and one with the start
    values again is the first run, every output the same."""
    steps = np.full(400, STEP_S)
    u = demand(np.arange(400) * STEP_S)
    changed = {"T_act": 0.12, "den[2]": 0.5}

    def fresh(params=None):
        s = Slave2(built["heli_pitch.fmu"])
        s.start(params)
        y = s.run(u, steps, "theta")
        s.close()
        return y

    s = Slave2(built["heli_pitch.fmu"])
    runs = []
    for params in (None, None, changed, changed, None):
        s.s.reset()
        s.start(params)
        runs.append(s.run(u, steps, "theta"))
    s.close()
    first, other = fresh(), fresh(changed)
    assert np.max(np.abs(first - other)) > 1e-4  # the parameters do change the run
    for y, want in zip(runs, (first, first, other, other, first)):
        np.testing.assert_array_equal(y, want)


@pytest.mark.cbuild
def test_changing_a_coefficient_in_the_modelica_source_changes_the_fmu(built, tmp_path):
    plant = load_plant(PITCH)
    mo, _ = write_axis_model(plant, tmp_path / "mo")
    text = mo.read_text()
    assert "0.156}" in text
    mo.write_text(text.replace("0.156}", "0.3}"))
    fmu = build_native_fmu(mo, axis_model_name(plant), tmp_path / "edited.fmu")
    u, steps, y = simulate(fmu)
    den = list(plant.den_monic)
    den[2] = 0.3
    y_edited = exact_zoh(*state_space(plant.actuator_tau_s, plant.sign, plant.num_padded, den), u, steps)
    _, _, y_orig = simulate(built["heli_pitch.fmu"])
    assert np.max(np.abs(y - y_edited)) < 1e-10
    assert np.max(np.abs(y - y_orig)) > 1e-3


def test_axis_model_rewritten_only_when_the_plant_file_changes(tmp_path):
    plants = tmp_path / "plants"
    plants.mkdir()
    shutil.copy(PITCH, plants / "pitch.json")
    plant = load_plant(plants / "pitch.json")
    mo, written = write_axis_model(plant, tmp_path / "mo")
    assert written
    mo.write_text(mo.read_text().replace("T_act(unit = \"s\") = 0.05", "T_act(unit = \"s\") = 0.07"))
    _, written = write_axis_model(plant, tmp_path / "mo")
    assert not written and "= 0.07" in mo.read_text()
    data = json.loads(PITCH.read_text())
    data["actuator_tau_s"] = 0.06
    (plants / "pitch.json").write_text(json.dumps(data))
    plant = load_plant(plants / "pitch.json")
    _, written = write_axis_model(plant, tmp_path / "mo")
    assert written and "= 0.06" in mo.read_text()
    assert recorded_sha256(mo) is not None


@pytest.mark.cbuild
def test_builds_every_axis_present(tmp_path):
    plants = tmp_path / "plants"
    plants.mkdir()
    shutil.copy(PITCH, plants / "pitch.json")
    roll = json.loads(PITCH.read_text())
    roll.update(axis="roll", output="phi", sign=1.0, num=[-60.0], den=[1.0, 11.0, 3.0])
    (plants / "roll.json").write_text(json.dumps(roll))
    built = build_all(plants, tmp_path / "fmus", tmp_path / "mo", fmi_versions=("2",), reference=True)
    names = sorted(b.path.name for b in built)
    assert names == ["heli_pitch.fmu", "heli_pitch_ref.fmu", "heli_roll.fmu", "heli_roll_ref.fmu"]
    u, steps, y = simulate(tmp_path / "fmus" / "heli_roll.fmu", output="phi")
    _, _, y_ref = simulate(tmp_path / "fmus" / "heli_roll_ref.fmu", output="phi")
    y_exact = exact_zoh(*plant_state_space(load_plant(plants / "roll.json")), u, steps)
    assert np.max(np.abs(y - y_exact)) < 1e-10
    assert np.max(np.abs(y_ref - y_exact)) < 1e-10
    assert validate_fmu(str(tmp_path / "fmus" / "heli_roll.fmu")) == []


@pytest.mark.parametrize("name, binary", [("heli_pitch.fmu", "linux64/heli_pitch.so"),
                                          ("heli_pitch_fmi3.fmu", "x86_64-linux/heli_pitch_fmi3.so")])
@pytest.mark.cbuild
def test_fmpy_compile_rebuilds_the_binary_from_the_carried_sources(built, tmp_path, name, binary):
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    src = tmp_path / "unzipped"
    extract(built[name], unzipdir=src)
    so = src / "binaries" / binary
    so.unlink()
    build_platform_binary(src)
    assert so.is_file()
    rebuilt = tmp_path / "rebuilt.fmu"
    create_zip_archive(rebuilt, src)
    assert validate_fmu(str(rebuilt)) == []
    if name == "heli_pitch.fmu":
        _, _, y1 = simulate(built[name])
        _, _, y2 = simulate(rebuilt)
        assert np.max(np.abs(y1 - y2)) < 1e-12
    else:
        from tests.test_fmubuild_interop import run_fmi3

        steps = np.full(300, STEP_S)
        u = demand(np.arange(300) * STEP_S)
        np.testing.assert_allclose(run_fmi3(rebuilt, u, steps), run_fmi3(built[name], u, steps), rtol=0, atol=1e-12)


@pytest.mark.cbuild
def test_the_paired_rows_step_is_the_row_by_row_step_to_the_bit(built, tmp_path):
    """The exact step sums pairs of rows in vector lanes (cosim_core.h, core_step_zoh); the
    same sources built with CORE_NO_PAIRS sum one row at a time: every output is the same."""
    import subprocess

    src = tmp_path / "unzipped"
    extract(built["heli_pitch.fmu"], unzipdir=src)
    so = src / "binaries" / "linux64" / "heli_pitch.so"
    so.unlink()
    sources = sorted(str(p) for p in (src / "sources").glob("*.c"))
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-std=c99", "-DCORE_NO_PAIRS", "-I", str(src / "sources"),
                    "-o", str(so), *sources, "-lm"], check=True, capture_output=True)
    shutil.make_archive(str(tmp_path / "rows"), "zip", src)
    rows = tmp_path / "rows.fmu"
    (tmp_path / "rows.zip").rename(rows)
    _, _, paired = simulate(built["heli_pitch.fmu"])
    _, _, by_row = simulate(rows)
    assert np.ptp(paired) > 1e-3  # a response, not a plant at rest
    assert np.array_equal(paired, by_row)


def _write(tmp_path, **changes):
    data = json.loads(PITCH.read_text())
    data.update(changes)
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize("changes, message", [
    ({"den": [0.0, 1.0]}, "non-zero leading coefficient"),
    ({"num": [1.0, 2.0, 3.0, 4.0, 5.0]}, "not longer than den"),
    ({"sign": 0.5}, "sign must be 1 or -1"),
    ({"actuator_tau_s": 0.0}, "actuator_tau_s must be > 0"),
    ({"output": "phi"}, "axis pitch must have output theta"),
    ({"input": "delta"}, "names the input 'u'"),
])
def test_bad_plant_files_give_one_line_errors(tmp_path, changes, message):
    with pytest.raises(CosimError, match=message):
        load_plant(_write(tmp_path, **changes))


def test_missing_plant_keys_and_unreadable_files(tmp_path):
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(CosimError, match="cannot read plant file"):
        load_plant(tmp_path / "bad.json")
    (tmp_path / "bad.json").write_text(json.dumps({"axis": "pitch"}))
    with pytest.raises(CosimError, match="lacks input, output"):
        load_plant(tmp_path / "bad.json")


def test_modelica_errors_are_one_line(tmp_path):
    mo = tmp_path / "M.mo"
    mo.write_text("model M\n  input Real u;\n  output Real y;\n  Real x;\nequation\n  der(x) = x*x + u;\n  y*y = x;\nend M;\n")
    with pytest.raises(CosimError, match="nonlinear in y"):
        build_native_fmu(mo, "M", tmp_path / "m.fmu")
    with pytest.raises(CosimError, match="pymoca cannot flatten Nope"):
        build_native_fmu(mo, "Nope", tmp_path / "m.fmu")
    with pytest.raises(CosimError, match="does not exist"):
        build_native_fmu(tmp_path / "missing.mo", "M", tmp_path / "m.fmu")
    with pytest.raises(CosimError, match="FMI version must be 2 or 3"):
        build_native_fmu(mo, "M", tmp_path / "m.fmu", fmi_version="1")


def test_omc_route_refuses_cleanly_without_omc(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    plant = load_plant(PITCH)
    mo, _ = write_axis_model(plant, tmp_path / "mo")
    with pytest.raises(CosimError, match="needs an omc executable on PATH"):
        build_native_fmu(mo, axis_model_name(plant), tmp_path / "x.fmu", tool="omc")


@pytest.mark.cbuild
def test_cli_build_fmu(tmp_path):
    from click.testing import CliRunner

    from cosim.cli import main

    plant = load_plant(PITCH)
    mo, _ = write_axis_model(plant, tmp_path / "mo")
    out = tmp_path / "p3.fmu"
    res = CliRunner().invoke(main, ["build-fmu", str(mo), "--model", "HeliPitch", "--fmi", "3", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert validate_fmu(str(out)) == []
    assert read_model_description(out).fmiVersion == "3.0"
    res = CliRunner().invoke(main, ["build-fmu", str(mo), "--model", "HeliPitch", "--method", "rk4", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "RK4" in read_model_description(out).description
    res = CliRunner().invoke(main, ["build-fmu", str(mo), "--model", "HeliYaw", "--out", str(tmp_path / "y.fmu")])
    assert res.exit_code == 2
    assert "pymoca cannot flatten HeliYaw" in res.output and "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_build_fmus_command_errors(tmp_path):
    from click.testing import CliRunner

    from cosim.cli import main

    (tmp_path / "empty").mkdir()
    res = CliRunner().invoke(main, ["build-fmus", "--plants", str(tmp_path / "empty"), "--out", str(tmp_path / "f"), "-q"])
    assert res.exit_code == 2 and "no plant files" in res.output, res.output
    res = CliRunner().invoke(main, ["build-fmus", "--plants", str(tmp_path / "nope"), "--out", str(tmp_path / "f"), "-q"])
    assert res.exit_code == 2 and "does not exist" in res.output, res.output
    res = CliRunner().invoke(main, ["build-fmus", "--fmi", "4", "--out", str(tmp_path / "f"), "-q"])
    assert res.exit_code == 2 and "--fmi takes 2, 3 or 2,3" in res.output, res.output


@pytest.mark.cbuild
def test_fast_actuator_stays_accurate(built):
    # T_act = 0.2 ms puts a pole at -5000 rad/s: fixed 1 ms RK4 substeps would be unstable
    # (|lambda h| = 5 > 2.79), so the substep must shrink with the Jacobian norm.
    plant = load_plant(PITCH)
    steps = np.full(300, STEP_S)
    u, steps, y = simulate(built["heli_pitch.fmu"], params={"T_act": 2e-4}, steps=steps)
    y_exact = exact_zoh(*state_space(2e-4, plant.sign, plant.num_padded, plant.den_monic), u, steps)
    assert np.max(np.abs(y_exact)) > 1e-3
    assert np.max(np.abs(y - y_exact)) < 1e-9 * np.max(np.abs(y_exact))


@pytest.mark.cbuild
def test_instances_sharing_one_binary_are_independent(built):
    md = read_model_description(built["heli_pitch.fmu"])
    d = extract(built["heli_pitch.fmu"])
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slaves = []
    for name in ("a", "b"):
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="heli_pitch", instanceName=name)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        slaves.append(s)
    t = 0.0
    for k in range(200):
        slaves[0].setReal([vr["u"]], [0.01])
        slaves[1].setReal([vr["u"]], [-0.02])
        for s in slaves:
            s.doStep(t, STEP_S)
        t += STEP_S
    ya, yb = (s.getReal([vr["theta"]])[0] for s in slaves)
    assert abs(ya) > 1e-4 and ya == pytest.approx(-0.5 * yb, rel=1e-12)
    for s in slaves:
        s.terminate()
        s.freeInstance()
    shutil.rmtree(d, ignore_errors=True)


@pytest.mark.cbuild
def test_generic_model_with_two_inputs_feedthrough_and_degrees(tmp_path):
    # The build is not tied to the axis models: a vendor-like plant with a second input held
    # by the master, an output in degrees and a direct feedthrough output.
    mo = tmp_path / "Vendor.mo"
    mo.write_text(
        "model Vendor\n"
        "  parameter Real k = 2.0;\n"
        "  parameter Real T(unit = \"s\") = 0.5;\n"
        "  input Real u(unit = \"rad\", start = 0.0);\n"
        "  input Real gust(unit = \"rad\", start = 0.1);\n"
        "  output Real theta_deg(unit = \"deg\");\n"
        "  output Real ff(unit = \"rad\");\n"
        "  Real x(start = 0.0);\n"
        "equation\n"
        "  T * der(x) = k * u + gust - x;\n"
        "  theta_deg = 57.29577951308232 * x;\n"
        "  ff = x + 3.0 * gust;\n"
        "end Vendor;\n")
    for version in ("2", "3"):
        fmu = build_native_fmu(mo, "Vendor", tmp_path / f"vendor{version}.fmu", fmi_version=version)
        assert validate_fmu(str(fmu)) == []
    md = read_model_description(tmp_path / "vendor2.fmu")
    var = {v.name: v for v in md.modelVariables}
    assert var["theta_deg"].unit == "deg" and float(var["gust"].start) == 0.1
    deps = {o.variable.name: sorted(d.name for d in o.dependencies) for o in md.outputs}
    assert deps == {"theta_deg": [], "ff": ["gust"]}
    s = Slave2(tmp_path / "vendor2.fmu")
    s.start()
    y = s.run(np.full(100, 0.05), np.full(100, 0.01), "theta_deg")
    s.close()
    x_exact = (2.0 * 0.05 + 0.1) * (1.0 - np.exp(-1.0 / 0.5))
    assert y[-1] == pytest.approx(np.degrees(x_exact), rel=1e-10)


@pytest.mark.cbuild
def test_omc_route_drives_omc_with_a_build_script(built, tmp_path, monkeypatch):
    # No OpenModelica here: a stand-in omc records the script it is given and answers like
    # buildModelFMU (an FMU named after fileNamePrefix in the working directory).
    bindir = tmp_path / "bin"
    bindir.mkdir()
    omc = bindir / "omc"
    omc.write_text(
        "#!/bin/sh\n"
        f"cp \"$1\" {tmp_path}/seen.mos\n"
        "prefix=$(sed -n 's/.*fileNamePrefix=\"\\([^\"]*\\)\".*/\\1/p' \"$1\")\n"
        f"cp {built['heli_pitch.fmu']} \"$prefix.fmu\"\n")
    omc.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bindir}:/usr/bin:/bin")
    plant = load_plant(PITCH)
    mo, _ = write_axis_model(plant, tmp_path / "mo")
    out = build_native_fmu(mo, "HeliPitch", tmp_path / "omc_pitch.fmu", fmi_version="3", tool="omc")
    assert out.read_bytes() == built["heli_pitch.fmu"].read_bytes()
    script = (tmp_path / "seen.mos").read_text()
    assert 'buildModelFMU(HeliPitch, version="3.0", fmuType="cs", fileNamePrefix="omc_pitch"' in script
    assert "HeliPlants.mo" in script and "HeliPitch.mo" in script


# -- the doStep method: exact zero-order hold for LTI models, RK4 substeps otherwise ----------

@pytest.fixture(scope="module")
def rk4_pitch(tmp_path_factory):
    """The seed pitch plant built with RK4 substeps forced (the path of non-LTI models)."""
    tmp = tmp_path_factory.mktemp("rk4")
    plant = load_plant(PITCH)
    mo, _ = write_axis_model(plant, tmp / "mo")
    return build_native_fmu(mo, axis_model_name(plant), tmp / "heli_pitch.fmu", method="rk4")


def _sources(fmu):
    with zipfile.ZipFile(fmu) as zf:
        return zf.read("sources/model_config.h").decode(), zf.read("sources/buildDescription.xml").decode()


@pytest.mark.cbuild
def test_the_dostep_method_is_chosen_and_recorded(built, rk4_pitch):
    for name in ("heli_pitch.fmu", "heli_pitch_fmi3.fmu"):
        config, build_xml = _sources(built[name])
        assert "#define MODEL_LTI 1" in config and "#define MODEL_AFFINE_OUTPUT 1" in config
        assert "exact zero-order hold" in read_model_description(built[name]).description
        assert "exact zero-order hold" in build_xml
    config, build_xml = _sources(rk4_pitch)
    assert "#define MODEL_LTI 0" in config
    assert "RK4" in read_model_description(rk4_pitch).description and "RK4" in build_xml
    assert validate_fmu(str(rk4_pitch)) == []


@pytest.mark.cbuild
def test_native_and_reference_agree_to_rounding(built, rk4_pitch):
    # Both now integrate exactly (same method, different code): agreement is rounding only.
    _, _, y_native = simulate(built["heli_pitch.fmu"])
    _, _, y_ref = simulate(built["heli_pitch_ref.fmu"])
    _, _, y_rk4 = simulate(rk4_pitch)
    assert np.max(np.abs(y_ref)) > 0.05
    assert np.max(np.abs(y_native - y_ref)) < 1e-12
    assert np.max(np.abs(y_rk4 - y_ref)) < 1e-10


@pytest.mark.cbuild
def test_rk4_path_matches_the_exact_solution_and_shrinks_its_substep(rk4_pitch):
    plant = load_plant(PITCH)
    rng = np.random.default_rng(5)
    steps = rng.uniform(0.002, 0.05, 300)
    u, steps, y = simulate(rk4_pitch, steps=steps)
    assert np.max(np.abs(y - exact_zoh(*plant_state_space(plant), u, steps))) < 1e-10
    # T_act = 0.2 ms: fixed 1 ms RK4 substeps would be unstable (|lambda h| = 5 > 2.79).
    steps = np.full(300, STEP_S)
    u, steps, y = simulate(rk4_pitch, params={"T_act": 2e-4}, steps=steps)
    y_exact = exact_zoh(*state_space(2e-4, plant.sign, plant.num_padded, plant.den_monic), u, steps)
    assert np.max(np.abs(y - y_exact)) < 1e-9 * np.max(np.abs(y_exact))


@pytest.mark.cbuild
def test_rk4_path_get_set_state(rk4_pitch):
    test_get_set_state_and_reset_reproduce_the_run({"rk4": rk4_pitch}, "rk4")


@pytest.mark.cbuild
def test_exact_step_over_long_steps(built):
    # Long steps need several squarings of the scaled exponential (||M h|| up to ~150).
    steps = np.array([0.5, 2.0, 7.3, 0.001, 1.0])
    u, steps, y = simulate(built["heli_pitch.fmu"], steps=steps)
    y_exact = exact_zoh(*plant_state_space(load_plant(PITCH)), u, steps)
    assert np.max(np.abs(y_exact)) > 0.1
    assert np.max(np.abs(y - y_exact)) < 1e-11 * np.max(np.abs(y_exact))


@pytest.mark.cbuild
def test_phi_gamma_follow_step_size_state_restore_and_parameters(built):
    # The cached Phi(h), Gamma(h) must be recomputed when h changes, travel with a restored
    # state (with the parameters they belong to), and be dropped when a reset changes T_act.
    md = read_model_description(built["heli_pitch.fmu"])
    vr = {v.name: v.valueReference for v in md.modelVariables}
    u = demand(np.arange(400) * STEP_S)
    s = Slave2(built["heli_pitch.fmu"])
    s.start()
    s.run(u[:200], np.full(200, STEP_S), "theta")
    state, t_saved = s.s.getFMUstate(), s.t
    straight = s.run(u[200:], np.full(200, STEP_S), "theta")
    s.s.setFMUstate(state)
    s.t = t_saved
    s.run(u[200:220], np.full(20, 0.02), "theta")  # another h: Phi, Gamma recomputed
    s.s.setFMUstate(state)                          # back to h = 0.01 and its matrices
    s.t = t_saved
    np.testing.assert_array_equal(s.run(u[200:], np.full(200, STEP_S), "theta"), straight)
    s.s.reset()
    s.start({"T_act": 0.12})
    plant = load_plant(PITCH)
    y = s.run(u, np.full(400, STEP_S), "theta")
    y_exact = exact_zoh(*state_space(0.12, plant.sign, plant.num_padded, plant.den_monic), u, np.full(400, STEP_S))
    assert np.max(np.abs(y - y_exact)) < 1e-12
    s.s.setFMUstate(state)  # a state from the T_act = 0.05 run restores its own parameters
    s.t = t_saved
    assert s.s.getReal([vr["T_act"]])[0] == 0.05
    np.testing.assert_array_equal(s.run(u[200:], np.full(200, STEP_S), "theta"), straight)
    s.s.freeFMUstate(state)
    s.close()


@pytest.mark.cbuild
def test_affine_model_with_offsets_and_feedthrough_is_exact(tmp_path):
    # f = A x + B u + c with c != 0, y = C x + D u + e: the exact step carries c, the output
    # matrices carry D and e, and both follow parameters set during initialisation.
    mo = tmp_path / "Affine.mo"
    mo.write_text(
        "model Affine\n"
        "  parameter Real T(unit = \"s\") = 0.5;\n"
        "  parameter Real d = 0.3;\n"
        "  parameter Real e = 1.0;\n"
        "  input Real u(start = 0.0);\n"
        "  output Real y;\n"
        "  Real x(start = 0.2);\n"
        "equation\n"
        "  T * der(x) = u - x + d;\n"
        "  y = 2.0 * x + 0.5 * u + e;\n"
        "end Affine;\n")
    fmu = build_native_fmu(mo, "Affine", tmp_path / "affine.fmu")
    config, _ = _sources(fmu)
    assert "#define MODEL_LTI 1" in config and "#define MODEL_AFFINE_OUTPUT 1" in config
    assert validate_fmu(str(fmu)) == []
    for T, d, e in ((0.5, 0.3, 1.0), (0.2, -0.7, 4.0)):
        s = Slave2(fmu)
        s.start({"T": T, "d": d, "e": e})
        y = s.run(np.full(150, 0.4), np.full(150, 0.01), "y")
        s.s.setReal([s.vr["u"]], [-1.0])  # feedthrough: visible without a step
        y_ff = s.s.getReal([s.vr["y"]])[0]
        s.close()
        t = np.arange(151) * 0.01
        x = 0.4 + d + (0.2 - 0.4 - d) * np.exp(-t / T)
        y_exact = np.concatenate([[2.0 * 0.2 + 0.0 + e], 2.0 * x[1:] + 0.5 * 0.4 + e])
        np.testing.assert_allclose(y, y_exact, rtol=0, atol=1e-13)
        assert y_ff == pytest.approx(2.0 * x[-1] - 0.5 + e, abs=1e-13)


@pytest.mark.cbuild
def test_nonlinear_model_takes_the_rk4_path(tmp_path):
    mo = tmp_path / "Cubic.mo"
    mo.write_text(
        "model Cubic\n"
        "  input Real u(start = 0.0);\n"
        "  output Real y;\n"
        "  Real x(start = 1.0);\n"
        "equation\n"
        "  der(x) = u - x * x * x;\n"
        "  y = x;\n"
        "end Cubic;\n")
    with pytest.raises(CosimError, match="not linear time-invariant"):
        build_native_fmu(mo, "Cubic", tmp_path / "c.fmu", method="exact-zoh")
    with pytest.raises(CosimError, match="doStep method must be one of"):
        build_native_fmu(mo, "Cubic", tmp_path / "c.fmu", method="euler")
    fmu = build_native_fmu(mo, "Cubic", tmp_path / "c.fmu")
    config, _ = _sources(fmu)
    assert "#define MODEL_LTI 0" in config and "RK4" in read_model_description(fmu).description
    s = Slave2(fmu)
    s.start()
    y = s.run(np.zeros(200), np.full(200, 0.01), "y")
    s.close()
    t = np.arange(201) * 0.01
    np.testing.assert_allclose(y, 1.0 / np.sqrt(1.0 + 2.0 * t), rtol=0, atol=1e-12)  # x' = -x^3, x(0) = 1


@pytest.mark.cbuild
def test_reference_fmus_of_different_plants_under_one_name_in_one_process(built, tmp_path):
    # pythonfmu imports the slave module by name and Python caches it: a second
    # heli_pitch_ref.fmu of another plant, built and run after the first one ran in this
    # process, must still fly its own plant.
    from cosim.fmubuild import build_reference_fmu

    _, _, y_first = simulate(built["heli_pitch_ref.fmu"])
    plant = load_plant(_write(tmp_path, den=[1.0, 1.9136, 0.0377, 0.3]))
    other = build_reference_fmu(plant, tmp_path / "other" / "heli_pitch_ref.fmu")
    u, steps, y = simulate(other)
    y_exact = exact_zoh(*plant_state_space(plant), u, steps)
    assert np.max(np.abs(y - y_exact)) < 1e-12
    assert np.max(np.abs(y - y_first)) > 1e-3
    assert validate_fmu(str(other)) == []


def test_preload_readies_the_modelica_parser_in_the_process():
    """What the study's parent does before its cases fork: pymoca's ANTLR parser imported (a
    fresh process has neither it nor the runtime until the first build)."""
    import subprocess
    import sys

    code = ("import sys, cosim.fmubuild\n"
            "assert 'pymoca.parser' not in sys.modules and 'antlr4' not in sys.modules\n"
            "cosim.fmubuild.preload()\n"
            "assert 'pymoca.parser' in sys.modules and 'antlr4' in sys.modules\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
