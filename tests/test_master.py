"""The lockstep master and the plant wrapper, on the project's pitch FMUs."""

import math

import numpy as np
import pytest
from scipy import signal
from scipy.linalg import expm

from cosim import master
from cosim.errors import CosimError
from cosim.pilot import PrecisionPilot
from cosim.fmufile import inspect
from cosim.plant import Plant
from cosim.reference import builtin, from_arrays


def test_history_shape_and_grid(pitch_plant):
    ref = builtin()
    h = master.simulate(pitch_plant, ref, 0.2, 0.35, 0.5, step_s=0.01)
    n = int(round(ref.duration_s / 0.01)) + 1
    assert h.time_s.shape == h.reference_rad.shape == h.response_rad.shape == h.pilot_output_rad.shape == (n,)
    assert np.allclose(np.diff(h.time_s), 0.01)
    assert np.allclose(h.reference_rad, ref.sample(h.time_s))
    # at rest at the start: no output before the command and the delay have acted
    assert h.response_rad[0] == 0.0 and h.pilot_output_rad[0] == 0.0


def test_runs_are_repeatable_bit_for_bit(pitch_plant):
    ref = builtin()
    a = master.simulate(pitch_plant, ref, 0.2, 0.35, 0.5)
    master.simulate(pitch_plant, ref, 0.3, 0.1, 1.0)  # something else in between
    b = master.simulate(pitch_plant, ref, 0.2, 0.35, 0.5)
    assert np.array_equal(a.response_rad, b.response_rad)
    assert np.array_equal(a.pilot_output_rad, b.pilot_output_rad)


def test_loop_closes_around_the_plant(pitch_plant):
    # the pilot output is exactly the pilot block driven by r - y, sample for sample
    ref = builtin()
    h = master.simulate(pitch_plant, ref, 0.25, 0.3, 0.7, tau_s=0.137, step_s=0.01)
    p = PrecisionPilot(0.25, 0.3, 0.7, tau_s=0.137, step_s=0.01)
    assert np.array_equal(p.run(h.reference_rad - h.response_rad), h.pilot_output_rad)


def open_loop(plant, u, h=0.01):
    """Drive a plant with an input sequence from rest; the output before each step."""
    plant.reset()
    y = np.empty(len(u))
    for k, uk in enumerate(u):
        y[k] = plant.get_output()
        plant.set_input(uk)
        plant.do_step(k * h, h)
    return y


def test_plant_is_the_plant_data_transfer_function(pitch_fmu):
    # open loop through the FMU: sign * G(s) / (T_act s + 1), held input, against scipy's ZOH
    import json

    from tests.conftest import ROOT

    data = json.loads((ROOT / "models" / "plants" / "pitch.json").read_text())
    h = 0.01
    u = 0.01 * np.sin(np.arange(300) * h * 2.0)
    with Plant(pitch_fmu) as p:
        y = open_loop(p, u, h)
    num = data["sign"] * np.asarray(data["num"], float)
    den = np.polymul(data["den"], [data["actuator_tau_s"], 1.0])
    # exact ZOH of a state-space realisation (a polynomial-form discretisation is ill-conditioned)
    A, B, C, D = signal.tf2ss(num, den)
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * h)
    x = np.zeros(n)
    yd = np.empty(len(u))
    for k, uk in enumerate(u):
        yd[k] = (C @ x)[0]
        x = E[:n, :n] @ x + E[:n, n] * uk
    assert np.max(np.abs(y - yd)) < 1e-9 * max(1.0, np.max(np.abs(yd)))
    assert np.max(np.abs(yd)) > 1e-3


def test_sign_flips_the_response(pitch_fmu):
    u = np.full(100, math.radians(1.0))
    with Plant(pitch_fmu) as p:
        pos = open_loop(p, u)
    with Plant(pitch_fmu, sign=-1) as p:
        neg = open_loop(p, u)
    assert np.abs(pos).max() > 0
    assert np.array_equal(pos, -neg)


def test_positive_input_gives_positive_attitude(pitch_fmu):
    # design section 1: our plant FMUs are oriented so that this holds at low frequency
    with Plant(pitch_fmu) as p:
        y = open_loop(p, np.full(51, math.radians(1.0)))
    assert y[-1] > 0


def test_unknown_variable_lists_what_exists(pitch_fmu):
    with pytest.raises(CosimError) as info:
        Plant(pitch_fmu, input="collective")
    assert "collective" in str(info.value) and "u" in str(info.value)
    with pytest.raises(CosimError) as info:
        Plant(pitch_fmu, output="phi")
    assert "theta" in str(info.value)


def test_inspect_lists_the_interface(pitch_fmu):
    info = inspect(pitch_fmu)
    assert info["fmi_version"] == "2.0"
    assert "co-simulation" in info["kinds"]
    assert [v["name"] for v in info["inputs"]] == ["u"]
    assert [v["name"] for v in info["outputs"]] == ["theta"]


def test_grid_refuses_too_short_reference(pitch_plant):
    ref = from_arrays([0, 0.005, 0.01], [0, 0, 0])
    with pytest.raises(CosimError, match="less than two communication steps"):
        master.simulate(pitch_plant, ref, 0.2, 0.35, 0.5)


def test_cost_is_the_normalised_integral_in_degrees():
    t = np.linspace(0.0, 10.0, 1001)
    r = np.radians(np.full_like(t, 2.0))
    y = np.zeros_like(t)
    # (2 deg)^2 over the whole normalised span
    assert master.cost(t, r, y) == pytest.approx(4.0)
    assert master.cost(t, r, r) == 0.0
    assert master.vaf(np.sin(t), np.sin(t)) == pytest.approx(100.0)


def test_a_binary_that_fails_to_load_leaves_the_working_directory_alone(tmp_path, pitch_fmu):
    import os
    import zipfile

    from cosim.protocol import FMUError

    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(pitch_fmu) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename.endswith(".so"):
                data = b"not a shared library"
            dst.writestr(item, data)
    before = os.getcwd()
    with pytest.raises(FMUError, match="cannot load or instantiate"):
        Plant(broken)
    assert os.getcwd() == before
