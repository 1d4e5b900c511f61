"""The 64-box SLSQP fit (design section 2) on the native pitch FMU."""

import itertools
import re

import numpy as np
import pytest

from cosim import master
from cosim.errors import CosimError
from cosim.fit import Bounds, FitOptions, box_centre, box_count, fit, parse_bounds
from cosim.plant import PlantSpec
from cosim.reference import builtin, from_arrays
from cosim.settings import PilotSettings


@pytest.fixture(scope="module")
def tracking(pitch_fmu):
    return fit(PlantSpec(str(pitch_fmu)), builtin())


def test_tracking_result_reports_every_box(tracking):
    r = tracking
    assert r.mode == "tracking"
    assert len(r.boxes) == 64
    assert set(r.parameters) == {"Kp", "TL", "TI", "tau", "TN"}
    for b in r.boxes:
        for (lo, hi), s, e in zip(b["box"], b["start"], b["end"]):
            assert lo <= e <= hi and s == pytest.approx(0.5 * (lo + hi))
        assert b["simulations"] >= 1
    # the winner is the lowest box, and its cost is the cost of the history reported
    assert r.cost == min(b["cost"] for b in r.boxes)
    h = r.history
    assert master.cost(h.time_s, h.reference_rad, h.response_rad) == pytest.approx(r.cost, rel=1e-12)
    assert r.simulations >= sum(b["simulations"] for b in r.boxes)
    assert 0 < r.vaf <= 100


def test_tracking_beats_an_8x8x8_grid(pitch_fmu, tracking):
    bounds = Bounds()
    axes = [np.linspace(lo, hi, 8) for lo, hi in bounds.as_list()]
    ref = builtin()
    spec = PlantSpec(str(pitch_fmu))
    plant = spec.open()
    try:
        best = min(
            master.cost(h.time_s, h.reference_rad, h.response_rad)
            for h in (master.simulate(plant, ref, *p) for p in itertools.product(*axes))
        )
    finally:
        plant.close()
    assert tracking.cost <= best


def test_active_bounds_are_reported(tracking):
    bounds = Bounds().as_list()
    for item in tracking.active_bounds:
        name, side = item.split("=")
        i = ("Kp", "TL", "TI").index(name)
        assert tracking.parameters[name] == pytest.approx(bounds[i][0 if side == "low" else 1])


def test_identification_recovers_a_known_pilot(pitch_fmu):
    spec = PlantSpec(str(pitch_fmu))
    command = builtin()
    true = dict(Kp=0.2, TL_s=0.35, TI_s=0.5)
    plant = spec.open()
    try:
        measured_hist = master.simulate(plant, command, **true)
    finally:
        plant.close()
    measured = from_arrays(measured_hist.time_s, measured_hist.response_rad, name="measured")
    result = fit(spec, command, measured=measured, options=FitOptions(splits=2))
    assert result.mode == "identification"
    for name, key in (("Kp", "Kp"), ("TL", "TL_s"), ("TI", "TI_s")):
        assert result.parameters[name] == pytest.approx(true[key], rel=0.02)
    assert result.cost < 1e-6


def test_same_inputs_same_result_bit_for_bit(pitch_fmu):
    spec = PlantSpec(str(pitch_fmu))
    ref = builtin()
    a = fit(spec, ref, options=FitOptions(splits=1))
    b = fit(spec, ref, options=FitOptions(splits=1))
    assert a.parameters == b.parameters and a.cost == b.cost


@pytest.mark.parametrize(
    "text, message",
    [
        ("Kp=0.3:0.1", "low (0.3) must be below high (0.1)"),
        ("TL=0.2:0.2", "must be below"),
        ("TI=0:1", "TI: low = 0 s is outside the physically meaningful range"),
        ("Kp=-0.1:0.3", "outside the physically meaningful range"),
        ("TL=0.1:60", "TL: high = 60 s is outside"),
        ("Kq=0.1:0.2", "is not a pilot parameter"),
        ("Kp=0.1-0.2", "NAME=LOW:HIGH"),
    ],
)
def test_bad_bounds(text, message):
    with pytest.raises(CosimError, match=re.escape(message)):
        parse_bounds(text)


def test_bounds_parse_and_split():
    b = parse_bounds("Kp=0.1:0.3,TI=0.2:1.0")
    assert b.Kp == (0.1, 0.3) and b.TL == (0.1, 0.6) and b.TI == (0.2, 1.0)
    boxes = b.boxes(4)
    assert len(boxes) == 64
    # the boxes tile the bounds: every corner of every box lies on the 5-point grid
    assert {round(bx[0][0], 12) for bx in boxes} == {round(v, 12) for v in np.linspace(0.1, 0.3, 5)[:-1]}


def test_a_fit_on_a_lent_plant_is_a_fit_on_its_own(pitch_fmu):
    # a study case fits twice on one open plant: each run starts from a reset, so nothing of
    # the first fit reaches the second, and the plant stays open for its owner
    spec = PlantSpec(str(pitch_fmu))
    ref = builtin()
    options = FitOptions(splits=1)
    own = fit(spec, ref, options=options)
    plant = spec.open()
    try:
        fit(spec, ref, options=FitOptions(splits=1, pilot=PilotSettings(tau_s=0.2)), plant=plant)  # another fit first
        lent = fit(spec, ref, options=options, plant=plant)
        assert plant.get_output() == plant.get_output()  # still open
    finally:
        plant.close()
    assert (lent.parameters, lent.cost, lent.boxes, lent.simulations) == (own.parameters, own.cost, own.boxes,
                                                                         own.simulations)
    assert np.array_equal(lent.history.response_rad, own.history.response_rad)
    assert lent.uncertainty == own.uncertainty


@pytest.mark.slow
def test_parallel_and_distributed_equal_serial_bit_for_bit(pitch_fmu):
    from distributed import Client, LocalCluster

    spec = PlantSpec(str(pitch_fmu))
    ref = builtin()
    options = FitOptions(splits=2)
    serial = fit(spec, ref, options=options, workers=1)
    local = fit(spec, ref, options=options, workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dist = fit(spec, ref, options=options, scheduler=client)
    for other in (local, dist):
        assert other.parameters == serial.parameters
        assert other.cost == serial.cost
        assert other.boxes == serial.boxes
        assert other.simulations == serial.simulations


def test_interrupted_fit_resumes_from_its_checkpoint(pitch_fmu, tmp_path):
    spec = PlantSpec(str(pitch_fmu))
    ref = builtin()
    options = FitOptions(splits=2)
    whole = fit(spec, ref, options=options, checkpoint=tmp_path / "whole.jsonl")
    lines = (tmp_path / "whole.jsonl").read_text().splitlines()
    assert len(lines) == 1 + 8
    # a run killed after three boxes, in the middle of writing the fourth
    cut = tmp_path / "cut.jsonl"
    cut.write_text("\n".join(lines[:4]) + "\n" + lines[4][:25])
    ran = []
    resumed = fit(spec, ref, options=options, checkpoint=cut, progress=ran.append)
    assert resumed.parameters == whole.parameters and resumed.boxes == whole.boxes
    assert resumed.simulations == whole.simulations
    assert len(cut.read_text().splitlines()) == 1 + 8
    # a checkpoint of another fit is not reused
    other = fit(spec, ref, options=FitOptions(splits=2, pilot=PilotSettings(tau_s=0.2)), checkpoint=cut)
    assert other.parameters != whole.parameters


@pytest.mark.slow
def test_time_limit_gives_the_best_so_far_marked_incomplete(pitch_fmu):
    import time as _time

    spec = PlantSpec(str(pitch_fmu))
    slow = lambda outcome: _time.sleep(1.2)  # noqa: E731 - the deadline passes after the first box
    r = fit(spec, builtin(), options=FitOptions(splits=2), timeout_s=1.0, progress=slow)
    assert not r.complete and r.boxes_total == 8 and len(r.boxes) == 1
    assert r.cost == r.boxes[0]["cost"]
    with pytest.raises(CosimError, match="before any box finished"):
        fit(spec, builtin(), options=FitOptions(splits=2), timeout_s=1e-9)


@pytest.mark.parametrize("make, message", [(lambda: PilotSettings(tau_s=150.0), "tau_s = 150 s is outside"),
                                           (lambda: PilotSettings(step_s=0.5), "step_s = 0.5 s is outside"),
                                           (lambda: PilotSettings(TN_s=-0.01), "TN_s = -0.01 s is outside"),
                                           (lambda: FitOptions(splits=0), "splits must be"),
                                           (lambda: FitOptions(pilot=0.15), "pilot must be a PilotSettings")])
def test_bad_options(make, message):
    with pytest.raises(CosimError, match=re.escape(message)):
        make()


def test_options_as_published_in_fit_json():
    # fit.json and the checkpoint's fingerprint hold the options flat, in this order
    o = FitOptions(pilot=PilotSettings(tau_s=0.2), splits=3)
    assert list(o.as_dict().items()) == [("tau_s", 0.2), ("TN_s", 0.1), ("step_s", 0.01), ("splits", 3),
                                         ("ftol", 1e-10), ("maxiter", 100), ("fd_step", 1e-7), ("engine", "auto")]


def test_box_count_and_centres_agree_with_the_boxes():
    b = parse_bounds("TI=0.2:1.0")
    for splits in (1, 2, 3):
        boxes = b.boxes(splits)
        assert len(boxes) == box_count(splits) == splits**3
    assert box_centre(b.boxes(1)[0]) == [0.2, 0.35, 0.6]


def test_pilot_and_bounds_refuse_the_same_values_in_the_same_words():
    from cosim.pilot import PrecisionPilot

    with pytest.raises(CosimError, match=re.escape("TL: high = 60 s is outside the physically meaningful range "
                                                   "(>= 0 and <= 5 s)")):
        parse_bounds("TL=0.1:60")
    with pytest.raises(CosimError, match=re.escape("pilot parameter TL_s = 60 s is outside the physically "
                                                   "meaningful range (>= 0 and <= 5 s)")):
        PrecisionPilot(0.2, 60.0, 0.5)


def test_measured_response_shorter_than_the_command(pitch_fmu):
    ref = builtin()
    short = from_arrays(ref.time_s[: len(ref.time_s) // 2], ref.angle_rad[: len(ref.time_s) // 2])
    with pytest.raises(CosimError, match="shorter than the command"):
        fit(PlantSpec(str(pitch_fmu)), ref, measured=short)


def test_curvature_uncertainty_matches_the_scatter_of_noisy_identifications(pitch_fmu):
    # white measurement noise: the reported standard deviations should describe the actual
    # scatter of the estimates about the truth (z-scores of rms about 1)
    spec = PlantSpec(str(pitch_fmu))
    plant = spec.open()
    try:
        clean = master.simulate(plant, builtin(), 0.2, 0.35, 0.5)
    finally:
        plant.close()
    truth = {"Kp": 0.2, "TL": 0.35, "TI": 0.5}
    z = []
    for seed in range(8):
        noise = np.radians(0.2) * np.random.default_rng(seed).standard_normal(clean.time_s.size)
        measured = from_arrays(clean.time_s, clean.response_rad + noise)
        r = fit(spec, builtin(), measured=measured, options=FitOptions(splits=1))
        assert r.active_bounds == []
        z.append([(r.parameters[k] - v) / r.uncertainty[k] for k, v in truth.items()])
    rms = np.sqrt(np.mean(np.square(z), axis=0))
    assert np.all((rms > 0.5) & (rms < 2.5)), rms


def test_no_uncertainty_on_an_active_bound(tracking):
    for item in tracking.active_bounds:
        assert tracking.uncertainty[item.split("=")[0]] is None
