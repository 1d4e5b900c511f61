"""The study end to end (issue 7): 12 cases, table, figures, report, resume."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from cosim import master
from cosim.cases import CaseRecord, case_dir_name, load_case
from cosim.study import MTES, run_study
from tests.conftest import ROOT
from tests.faults import finished_case


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    table = run_study(out, workers=2)
    return out, table


@pytest.mark.slow
def test_twelve_rows_every_figure_and_the_report(study):
    out, table = study
    assert len(table) == 24  # issue 12: both estimates of every case
    assert table.status.isin(["ok", "infeasible"]).all(), table[["mte", "level", "error"]]
    assert (table[table.method == "tracking"].status == "ok").all()
    assert list(zip(table.mte, table.level, table.method)) == [(m, lv, k) for m in MTES for lv in (1, 2, 3)
                                                               for k in ("tracking", "margin")]
    assert table.loop_quality.isin(["adequate", "marginal", "unstable"]).all()
    # issue 12: no margin row is unstable; the slow sideways pairs the attitude loop cannot hold
    # (each held between an unstable plant pole and a right-half-plane zero, see test_margins)
    # are reported as the plant's own
    margin = table[table.method == "margin"]
    assert (margin.loop_quality != "unstable").all(), margin[["mte", "level", "loop_quality"]]
    sideways = margin[margin.mte == "side-step"]
    assert (sideways.plant_own_unstable_poles.str.len() > 0).all() and (sideways.loop_quality == "adequate").all()
    infeasible = table[table.status == "infeasible"]
    assert (infeasible.method == "margin").all()
    # each infeasible row misses a margin (best reachable below the threshold) or the stability
    misses_margin = (infeasible.best_reachable_phase_margin_deg < 30) | (infeasible.best_reachable_gain_margin_dB < 6)
    assert (misses_margin | (infeasible.best_reachable_max_real_1_per_s >= 0)).all()
    report_text = (out / "report.md").read_text()
    for r in infeasible.itertuples():
        assert f"{r.mte} L{r.level}" in report_text and "**infeasible**" in report_text
    on_disk = pd.read_csv(out / "table.csv")
    assert len(on_disk) == 24 and {"crossover_rad_s", "phase_margin_deg", "vaf", "simulations"} <= set(on_disk)
    assert (out / "table.md").read_text().count("\n") >= 14
    for name in ["parameters.png"] + [f"commands_{m}.png" for m in MTES]:
        assert (out / name).stat().st_size > 5000, name
    for m in MTES:
        for lv in (1, 2, 3):
            d = out / case_dir_name(m, lv)
            for f in ("inverse.csv", "linear.json", "fit.json", "history.csv", "comparison.png", "bode.png", "case.json"):
                assert (d / f).is_file(), d / f
            assert list(d.glob("heli_*.fmu"))
    report = (out / "report.md").read_text()
    for needed in ("tau = 0.15 s", "TN = 0.1 s", "h = 0.01 s", "fmpy", "scipy", "Trends"):
        assert needed in report
    assert "<table>" in (out / "report.html").read_text()
    # the trim choice and the command's ripple are recorded (issue 13)
    assert (on_disk.trim_choice == "mean").all()
    side = on_disk[(on_disk.mte == "side-step") & (on_disk.level == 1)].iloc[0]
    assert side.trim_speed_kt == 20.0 and side.ripple_deg > 0.3 and "+8." in side.path_zero_pairs
    assert "Command ripple" in report and "zero pairs" in report
    inv = json.loads((out / case_dir_name("quick-hop", 1) / "inverse.json").read_text())
    assert inv["ripple"]["band_rms_deg"] > 1.0


@pytest.mark.slow
def test_each_row_is_the_best_of_its_64_boxes_and_the_cost_of_its_history(study):
    out, table = study
    for row in table[table.method == "tracking"].itertuples():
        d = out / case_dir_name(row.mte, row.level)
        fit = json.loads((d / "fit.json").read_text())
        assert len(fit["boxes"]) == 64
        assert fit["cost"] == min(b["cost"] for b in fit["boxes"] if b["cost"] is not None)
        h = load_case(out, row.mte, row.level).history
        recomputed = master.cost(h.time_s, h.reference_rad, h.response_rad)
        # history.csv holds 10 significant digits
        assert recomputed == pytest.approx(row.cost, rel=1e-6)
        assert fit["parameters"]["Kp"] == pytest.approx(row.Kp, rel=1e-12)


@pytest.mark.slow
def test_crossover_is_where_the_loop_gain_is_one(study):
    from cosim.crossover import loop_response

    out, table = study
    for row in table[table.method == "tracking"].itertuples():
        d = out / case_dir_name(row.mte, row.level)
        plant = json.loads(next((d / "plant").glob("*.json")).read_text())
        params = json.loads((d / "fit.json").read_text())["parameters"]
        L = loop_response([row.crossover_rad_s], params, plant["num"], plant["den"], plant["actuator_tau_s"], plant["sign"])
        assert abs(L[0]) == pytest.approx(1.0, rel=1e-3)


@pytest.mark.slow
def test_level_one_is_the_more_aggressive_command(study):
    out, table = study
    for m in MTES:
        peaks = []
        for lv in (1, 3):
            h = pd.read_csv(out / case_dir_name(m, lv) / "history.csv")
            peaks.append(h.reference.abs().max())
        assert peaks[0] > peaks[1]


def _study_cmd(out):
    return [sys.executable, "-m", "cosim", "study", "--mte", "hover-turn", "--mte", "quick-hop", "--levels", "3",
            "--workers", "1", "--out", str(out)]


@pytest.mark.slow
def test_killed_study_resumes_to_the_same_table(tmp_path):
    whole = tmp_path / "whole"
    subprocess.run(_study_cmd(whole), check=True, capture_output=True, cwd=ROOT)
    broken = tmp_path / "broken"
    proc = subprocess.Popen(_study_cmd(broken), cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    first = broken / case_dir_name("quick-hop", 3) / "case.json"  # the longer manoeuvre runs first
    deadline = time.monotonic() + 120
    while not first.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert first.exists()
    assert not (broken / "table.csv").exists()
    stamp = first.stat().st_mtime_ns
    resumed = subprocess.run(_study_cmd(broken) + ["--resume"], capture_output=True, text=True, cwd=ROOT)
    assert resumed.returncode == 0, resumed.stderr
    assert first.stat().st_mtime_ns == stamp  # the finished case was not recomputed
    a = pd.read_csv(whole / "table.csv").drop(columns=["wall_s"])
    b = pd.read_csv(broken / "table.csv").drop(columns=["wall_s"])
    pd.testing.assert_frame_equal(a, b)
    # the case of the first run reaches the report as data too: its command and its figures
    for study_dir in (whole, broken):
        assert (study_dir / "commands_hover-turn.png").stat().st_size > 5000
        assert "![comparison](hover-turn_L3/comparison.png)" in (study_dir / "report.md").read_text()


@pytest.mark.slow
def test_a_crashing_case_is_recorded_and_the_others_finish(tmp_path, monkeypatch):
    import multiprocessing

    from cosim import executor, study as study_mod

    def fake_case(mte_name, level, case_dir, options=None):
        # one case's process dies as an FMU segfault would kill it; one raises; one finishes
        if mte_name == "hover-turn":
            import faulthandler

            faulthandler.disable()  # pytest's dump of the dying child is noise here
            os.kill(os.getpid(), signal.SIGSEGV)
        if mte_name == "slalom":
            raise study_mod.CosimError("the FMU said no")
        row = {"mte": mte_name, "level": level, "axis": "pitch", "cost": 1.0, "Kp": 0.2, "TL": 0.3, "TI": 0.4,
               "status": "ok", "error": ""}
        os.makedirs(case_dir, exist_ok=True)
        (tmp_path / "ran").mkdir(exist_ok=True)
        with open(os.path.join(case_dir, "case.json"), "w") as f:
            json.dump(row, f)
        return row

    # the children must see the patched case function: fork them
    monkeypatch.setattr(study_mod, "run_case", fake_case)
    monkeypatch.setattr(executor, "mp_context", lambda: multiprocessing.get_context("fork"))
    table = run_study(tmp_path / "s", mtes=("quick-hop", "hover-turn", "slalom"), levels=(1,), workers=2)
    tracking = table[table.method == "tracking"]
    status = dict(zip(tracking.mte, tracking.status))
    errors = dict(zip(tracking.mte, tracking.error))
    assert status == {"quick-hop": "ok", "hover-turn": "failed", "slalom": "failed"}
    # the fake case wrote no margin estimate: that row says so; the failed cases failed for both
    margin = table[table.method == "margin"]
    assert dict(zip(margin.mte, margin.status)) == {"quick-hop": "not run", "hover-turn": "failed", "slalom": "failed"}
    assert "crashed (signal 11)" in errors["hover-turn"]
    assert errors["slalom"] == "the FMU said no"
    assert "hover-turn L1: the case's process crashed" in (tmp_path / "s" / "report.md").read_text()


def test_closed_loop_poles_find_the_delay_margin_of_an_integrator():
    # L = K e^(-tau s) / s is stable for K tau < pi/2 (crossover at K, phase margin 90 deg - K tau)
    from cosim.crossover import closed_loop_poles

    tau = 0.15
    for factor, stable in ((0.9, True), (1.1, False)):
        K = factor * (np.pi / 2) / tau
        # pilot Kp (1 + TL s)/(1 + TI s)/(1 + TN s) made a pure gain with TL = TI and a tiny TN
        params = dict(Kp=K, TL=0.3, TI=0.3, tau=tau, TN=1e-6)
        poles = closed_loop_poles(params, [1.0], [1.0, 0.0], 1e-6, 1.0)
        assert (np.max(poles.real) < 0) == stable


@pytest.mark.slow
def test_study_time_limit_writes_what_finished_marked_incomplete(tmp_path, monkeypatch):
    import multiprocessing

    from cosim import executor, study as study_mod

    def slow_case(mte_name, level, case_dir, options=None):
        if mte_name == "slalom":
            time.sleep(60)
        return finished_case(mte_name, level, case_dir)

    monkeypatch.setattr(study_mod, "run_case", slow_case)
    monkeypatch.setattr(executor, "mp_context", lambda: multiprocessing.get_context("fork"))
    out = tmp_path / "s"
    t0 = time.monotonic()
    table = run_study(out, mtes=("hover-turn", "slalom"), levels=(1,), workers=2, timeout_s=2.0)
    assert time.monotonic() - t0 < 30
    tracking = table[table.method == "tracking"]
    assert dict(zip(tracking.mte, tracking.status)) == {"hover-turn": "ok", "slalom": "failed"}
    assert "--timeout" in tracking.error[tracking.mte == "slalom"].iloc[0]
    assert "Incomplete" in (out / "report.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s"]  # nothing written beside the study folder


@pytest.mark.slow
def test_study_on_a_dask_cluster_equals_the_local_run(tmp_path):
    from distributed import Client, LocalCluster

    local = run_study(tmp_path / "local", mtes=("hover-turn",), levels=(3,), workers=1)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dist = run_study(tmp_path / "dask", mtes=("hover-turn",), levels=(3,), scheduler=client)
    pd.testing.assert_frame_equal(local.drop(columns=["wall_s"]), dist.drop(columns=["wall_s"]))
    # the hover yaw plant cannot keep 30 deg of phase margin within the bounds (issue 12)
    assert list(zip(dist.method, dist.status)) == [("tracking", "ok"), ("margin", "infeasible")]


def test_a_case_trims_and_linearises_once(tmp_path, monkeypatch):
    """run_case up to the FMU build: one trim, one linearisation, and the same linear.json and
    plant data as trimming and linearising separately for each (as the study did before)."""
    from cosim import fmubuild, inverse, study as study_mod
    from cosim.heli import Helicopter
    from cosim.heli.outputs import linear_record
    from cosim.heli.plants import plant_records

    inverse.fly("quick-hop", 2)  # the inverse simulation (cached in-process) trims on its own
    calls = {"trim": 0, "linearise": 0}
    for method in calls:
        real = getattr(Helicopter, method)

        def counted(self, *args, _real=real, _name=method, **kwargs):
            calls[_name] += 1
            return _real(self, *args, **kwargs)

        monkeypatch.setattr(Helicopter, method, counted)

    class Built(Exception):
        pass

    def stop(**kwargs):
        raise Built

    monkeypatch.setattr(fmubuild, "build_all", stop)
    with pytest.raises(Built):
        study_mod.run_case("quick-hop", 2, tmp_path)
    assert calls == {"trim": 1, "linearise": 1}

    monkeypatch.undo()
    cond = study_mod.characteristic_condition("quick-hop", 2)
    heli = Helicopter()
    separate = plant_records(heli, speed_kt=cond["speed_kt"], track_deg=cond["track_deg"])["pitch"]
    assert json.loads((tmp_path / "plant" / "pitch.json").read_text()) == json.loads(json.dumps(separate))
    linear, _, _ = linear_record(heli, heli.trim(cond["speed_kt"], track_deg=cond["track_deg"]))
    assert json.loads((tmp_path / "linear.json").read_text()) == json.loads(json.dumps(linear))


def test_the_report_is_made_from_records_alone(tmp_path):
    """No case folder on disk: the table, the histories and the figure names are all it needs."""
    from cosim import report
    from cosim.cases import collect_table
    from cosim.study import StudyOptions

    t = np.linspace(0.0, 5.0, 501)
    records = []
    for level, gain in ((1, 2.0), (2, 1.0)):
        ref = np.radians(gain * np.sin(t))
        hist = master.History(t, ref, 0.9 * ref, 0.1 * ref)
        row = {"mte": "quick-hop", "level": level, "axis": "pitch", "cost": 0.5 / level, "Kp": 0.2, "TL": 0.3,
               "TI": 0.4 + level, "closed_loop_stable": True, "status": "ok", "error": ""}
        records.append(CaseRecord("quick-hop", level, row, hist, (f"quick-hop_L{level}/comparison.png",)))
    records.append(CaseRecord("quick-hop", 3, {"mte": "quick-hop", "level": 3, "status": "failed", "error": "no trim"}))
    table = collect_table(records)
    assert list(table.status) == ["ok", "not run", "ok", "not run", "failed", "failed"]
    assert list(table.method) == ["tracking", "margin"] * 3
    from cosim.study_figures import study_figures

    figures = study_figures(tmp_path, table, records)
    assert figures == ["commands_quick-hop.png", "parameters.png"]
    for f in figures:
        assert (tmp_path / f).stat().st_size > 5000
    from dataclasses import asdict

    report.write_report(tmp_path, table, records, figures, asdict(StudyOptions()))
    md = (tmp_path / "report.md").read_text()
    assert "![comparison](quick-hop_L1/comparison.png)" in md and "quick-hop_L2/comparison.png" in md
    assert "### quick-hop level 3" not in md and "quick-hop L3: no trim" in md
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(figures + ["report.md", "report.html"])


@pytest.mark.slow
def test_the_figures_drawn_on_two_processes_are_those_drawn_here(study):
    """draw_figures on two workers writes the same files, in the same order, as one after the
    other in this process: the jobs split the work, not the content."""
    from cosim.cases import collect_table, load_cases
    from cosim.study_figures import draw_figures

    out, _ = study
    records = load_cases(out, [(m, lv) for m in MTES for lv in (1, 2, 3)])
    table = collect_table(records)
    here = draw_figures(out, table, records, workers=1)
    drawn_here = {name: (out / name).read_bytes() for name in here}
    assert here[:5] == [f"commands_{m}.png" for m in MTES] + ["parameters.png"]
    assert here[5:] == [f"fly_{m}.png" for m in MTES]
    assert draw_figures(out, table, records, workers=2) == here
    assert {name: (out / name).read_bytes() for name in here} == drawn_here


@pytest.mark.slow
def test_the_fly_figures_drawn_early_by_the_helper_are_those_drawn_at_the_end(study, monkeypatch):
    """The study's helper draws each MTE's command and fly figures once its cases are done;
    draw_figures then draws the rest: the same files, the same names in the same order; a
    figure the helper could not draw (its answer None) is drawn at the end."""
    from cosim import warmup
    from cosim.cases import collect_table, load_cases
    from cosim.study_figures import draw_figures

    monkeypatch.setenv("COSIM_OBJECT_CACHE", "off")
    out, _ = study
    records = load_cases(out, [(m, lv) for m in MTES for lv in (1, 2, 3)])
    table = collect_table(records)
    here = draw_figures(out, table, records, workers=1)
    drawn_here = {name: (out / name).read_bytes() for name in here}
    for name in here:
        (out / name).unlink()
    with warmup.drawer() as helper:
        cases = [(m, lv) for m in MTES for lv in (1, 2, 3)]
        drawn, finished = warmup.early_figures(helper, out, cases, cases)
        for case in cases[6:]:
            finished(case)  # the last two MTEs' figures asked for
        assert sorted(drawn) == sorted(MTES[2:])
        drawn[MTES[1]] = lambda: None  # failed there: drawn here
        assert draw_figures(out, table, records, workers=2, drawn=drawn) == here
    assert {name: (out / name).read_bytes() for name in here} == drawn_here


def test_a_case_loads_back_as_its_record(tmp_path):
    from cosim.cases import load_cases

    d = tmp_path / case_dir_name("slalom", 2)
    d.mkdir()
    (d / "case.json").write_text(json.dumps({"mte": "slalom", "level": 2, "status": "ok", "error": "", "cost": 1.5}))
    pd.DataFrame({"time": [0.0, 0.01, 0.02], "reference": [0.0, 1.0, 2.0], "response": [0.0, 0.5, 1.5],
                  "pilot_output": [0.0, -1.0, 3.0]}).to_csv(d / "history.csv", index=False)
    (d / "comparison.png").write_bytes(b"png")
    done, missing = load_cases(tmp_path, [("slalom", 2), ("slalom", 3)])
    assert done.ok and done.name == "slalom_L2" and done.row["cost"] == 1.5
    np.testing.assert_allclose(done.history.reference_rad, np.radians([0.0, 1.0, 2.0]), rtol=1e-15)
    np.testing.assert_allclose(done.history.pilot_output_rad, np.radians([0.0, -1.0, 3.0]), rtol=1e-15)
    assert done.figures == ("slalom_L2/comparison.png",)
    assert not missing.ok and missing.history is None and missing.row["status"] == "not run"


@pytest.mark.parametrize("methods", ["margin", "tracking,margin,tracking", "nothing", ","])
def test_bad_methods_are_one_line_and_exit_2(methods, tmp_path):
    from tests.test_cli import run

    r = run("study", "--methods", methods, "--mte", "side-step", "--levels", "1", "--out", tmp_path / "s")
    assert r.exit_code == 2, r.output
    assert r.output.strip().startswith("error:") and len(r.output.strip().splitlines()) == 1


@pytest.mark.slow
def test_methods_tracking_runs_the_published_estimate_alone(tmp_path):
    from cosim.study import StudyOptions

    table = run_study(tmp_path, mtes=("quick-hop",), levels=(3,), options=StudyOptions(methods=("tracking",)),
                      workers=1)
    assert list(table.method) == ["tracking"] and table.status.iloc[0] == "ok"
    assert not (tmp_path / case_dir_name("quick-hop", 3) / "margin").exists()
    assert len(pd.read_csv(tmp_path / "table.csv")) == 1 and (tmp_path / "report.md").is_file()
    # resumed with both estimates, the tracking-only case is not taken as finished
    both = run_study(tmp_path, mtes=("quick-hop",), levels=(3,), workers=1, resume=True)
    assert list(both.method) == ["tracking", "margin"] and (both.status == "ok").all()
    assert both.cost.iloc[0] == table.cost.iloc[0]
