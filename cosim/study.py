"""The study: every manoeuvre and level flown, its plant built, the pilot fitted, reported.

For each case (an MTE at a level), in its own folder:

1. inverse simulation of the manoeuvre (``inverse.csv``, ``inverse.png``); the attitude
   change of the MTE's axis is the command;
2. trim and linearisation of the flight model at the case's trim choice (design section 5,
   :mod:`cosim.trimchoice`: top, mean or hover speed along the MTE's track, or a given speed;
   the hover-turn is always trimmed in the hover) (``linear.json``), and that axis' plant
   data (``plant/<axis>.json``); the command's ripple and the path constraint's zero pairs
   (:mod:`cosim.ripple`) and how well the linear model predicts the inverse simulation
   (:func:`cosim.trimchoice.linear_prediction`) go into the row;
3. the plant FMU built from it through Modelica (``heli_<axis>.fmu``);
4. the 64-box fit (``fit.json``, ``history.csv``, ``comparison.png``): the published
   tracking-only estimate, method ``tracking``;
5. the crossover analysis of the fitted pilot (``bode.png``);
6. the same fit with the margins held (issue 12, :class:`cosim.fit.MarginConstraints`: phase
   margin >= 30 deg and gain margin >= 6 dB by default, on the plant data's exact-delay
   response), method ``margin``, in ``margin/``; a case where no pilot within the bounds keeps
   them has status ``infeasible`` and reports the best reachable margin;
7. the cost landscape over Kp, TL, the stability boundary, both optima (``landscape.png``);
8. ``case.json``, written last: the case is finished when it is there (the ``margin`` row in it).

Cases run in worker processes (one per core by default), longest first; a case whose FMU crashes
its worker runs again alone in a fresh process, so that a crash fails that case only. Helper
processes fill the core the study leaves idle (:mod:`cosim.warmup`): the nonlinear FMU's check
and the cases' plant FMUs built ahead into the object cache while the parent readies, and each
MTE's figure of flights drawn once its cases are done. A stopped
study keeps its finished cases; ``resume=True`` skips them. At the end every case comes back from
its folder as a :class:`cosim.cases.CaseRecord` (finished now or in an earlier run alike), and the
table (``table.csv``, ``table.md``), the figures and ``report.md``/``report.html`` are made from
those records: the report reads no case file.
"""

from __future__ import annotations

import dataclasses
import gc
import json
import math
import shutil
import tempfile
import time
import traceback
from dataclasses import asdict, dataclass, replace
from functools import partial
from pathlib import Path

from cosim.caseplant import build_case_fmu, case_plant, characteristic_condition
from cosim.cases import (METHODS, STATUS_INFEASIBLE, STATUS_OK, case_dir_name, case_finished, case_status, collect_table,
                         load_cases, longest_first, parse_methods, sensitivity_table)
from cosim.errors import CosimError
from cosim import preflight
from cosim.executor import CRASHED, HUNG, STOPPED, run_jobs
from cosim.fit.bounds import Bounds
from cosim.margins import ADEQUATE_GAIN_MARGIN_DB, ADEQUATE_PHASE_MARGIN_DEG
from cosim.results import atomic_write_text
from cosim.settings import PilotSettings
from cosim.trimchoice import DEFAULT_TRIM, TRIM_CHOICES, trim_condition, trim_label
from cosim.warmup import checked_fmu, drawer, early_figures, prebuild, preload

__all__ = ["StudyOptions", "run_study", "run_case", "case_dir_name", "collect_table", "MTES", "LEVELS",
           "characteristic_condition"]

MTES = ("quick-hop", "side-step", "hover-turn", "slalom")
LEVELS = (1, 2, 3)


@dataclass(frozen=True)
class StudyOptions:
    """What every case is fitted with: the pilot's fixed settings (s), the bounds, the splits per
    parameter and the loop's engine (see :class:`cosim.fit.FitOptions`), the margins the ``margin``
    estimate keeps (deg, dB; the thresholds of ``adequate`` in :mod:`cosim.margins` by default), where
    each case's plant is trimmed (``trim``: top, mean, hover or a speed in knots, see
    :mod:`cosim.trimchoice`), and the inverse simulation's path (``path_smoothing_s`` > 0: the
    pilot-like smoothed path, :func:`cosim.ripple.smoothed_path`), and which estimates each case runs
    (``methods``, see :func:`cosim.cases.parse_methods`)."""

    pilot: PilotSettings = PilotSettings()
    bounds: Bounds = Bounds()
    splits: int = 4
    engine: str = "auto"
    min_phase_margin_deg: float = ADEQUATE_PHASE_MARGIN_DEG
    min_gain_margin_dB: float = ADEQUATE_GAIN_MARGIN_DB
    trim: str = DEFAULT_TRIM
    path_smoothing_s: float = 0.0  # > 0: the pilot-like smoothed path (cosim.ripple.smoothed_path)
    aircraft: str | None = None  # aircraft data file of the flight model (None: the Lynx, cosim/data/lynx.json)
    nonlinear_fmu: str | None = None  # the nonlinear FMU the estimates fly (cosim.fly_study; None: found)
    methods: tuple = METHODS

    def __post_init__(self):
        self.fit_options()  # bad splits fail here, before any case runs
        from cosim.fit.objective import check_margins
        from cosim.trimchoice import parse_trim

        check_margins(self.min_phase_margin_deg, self.min_gain_margin_dB)  # bad margins too
        parse_trim(self.trim)  # so does a bad trim or smoothing
        if not (math.isfinite(float(self.path_smoothing_s)) and float(self.path_smoothing_s) >= 0.0):
            raise CosimError(f"path smoothing must be a time >= 0 s, got {self.path_smoothing_s!r}")
        if self.aircraft is not None:
            from cosim.heli.aircraft import load_aircraft
            from cosim.inverse import aircraft_key

            object.__setattr__(self, "aircraft", aircraft_key(self.aircraft))
            load_aircraft(self.aircraft)  # a missing or bad data file fails here too
        object.__setattr__(self, "methods", parse_methods(self.methods))

    def fit_options(self):
        """The :class:`cosim.fit.FitOptions` of every case's fit."""
        from cosim.fit import FitOptions

        return FitOptions(pilot=self.pilot, splits=self.splits, engine=self.engine)


def run_case(mte_name, level, case_dir, options=None):
    """Run one case into ``case_dir``; returns its row (also written as case.json)."""
    from cosim import axes, crossover, inverse, inversefiles, landscape, mte
    from cosim.fit import MarginConstraints, fit
    from cosim.margins import PlantResponse
    from cosim.plant import PlantSpec
    from cosim.results import write_fit
    from cosim.ripple import RIPPLE_BAND_RAD_S, path_zeros, ripple_measures
    from cosim.trimchoice import linear_prediction

    options = options or StudyOptions()
    t0 = time.perf_counter()
    out = Path(case_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = mte.canonical_name(mte_name)
    axis = mte.axis_of(name)

    preflight.take(name, level, options.path_smoothing_s, options.aircraft)  # flown ahead, if it was
    flown = inverse.fly(name, level, smoothing_s=options.path_smoothing_s, aircraft=options.aircraft)
    inversefiles.write(flown, out)
    ripple = ripple_measures(flown)
    model = inverse.default_model(aircraft=options.aircraft)
    zeros = path_zeros(partial(inverse.augmented_derivative, model), flown.states[0], flown.controls_rad[0])
    command = flown.reference()

    # one trim and one linearisation give both linear.json and the axis' plant data
    made = case_plant(name, level, axis, options.trim, options.aircraft)
    cond, heli, A, plant = made.condition, made.heli, made.A, made.plant
    atomic_write_text(out / "linear.json", json.dumps(made.linear, indent=2) + "\n")
    prediction_deg = linear_prediction(flown, A, made.B)
    fmu = build_case_fmu(plant, axis, out)

    response = PlantResponse.from_record(plant)
    spec = PlantSpec(str(fmu))
    opened = spec.open()  # both fits and the landscape fly this one instance (cosim.jobs.Lent)
    try:
        result = fit(spec, command, bounds=options.bounds, options=options.fit_options(), workers=1,
                     plant_response=response, plant=opened)
        write_fit(result, out, fmu, command.name, control=axes.AXES[axis].control)
        ana = crossover.analyse(result.parameters, plant)
        crossover.plot_bode(ana, out / "bode.png", title=f"{name} L{level} {axis}:")
        base = {"mte": name, "level": int(level), "axis": axis,
                "trim_choice": cond["choice"], "trim_speed_kt": cond["speed_kt"], "trim_track_deg": cond["track_deg"],
                "mean_speed_kt": cond["mean_kt"], "top_speed_kt": cond["top_kt"],
                "linear_prediction_deg": prediction_deg,
                "inverse_max_path_error_m": float(flown.path_error_m.max()),
                "path_smoothing_s": float(options.path_smoothing_s),
                "ripple_deg": ripple["band_rms_deg"], "ripple_qs_rms_deg": ripple["rms_deg"],
                "ripple_peak_rad_s": ripple["peak_rad_s"],
                "path_zero_pairs": " ".join(f"{z.real:+.2f}{z.imag:+.2f}j" for z in zeros
                                            if z.imag > 0.1 and RIPPLE_BAND_RAD_S[0] <= abs(z) <= RIPPLE_BAND_RAD_S[1])}
        row = {**_row(base, result, ana, command), "wall_s": time.perf_counter() - t0}
        estimates, margin_row = {"tracking": result.parameters}, None
        if "margin" in options.methods:
            # the margin-constrained estimate of the same case
            t1 = time.perf_counter()
            limits = MarginConstraints(options.min_phase_margin_deg, options.min_gain_margin_dB, response)
            held = fit(spec, command, bounds=options.bounds, options=dataclasses.replace(options.fit_options(),
                                                                                         constraints=limits), workers=1,
                       plant=opened)
            write_fit(held, out / "margin", fmu, command.name, control=axes.AXES[axis].control)
            margin_row = {**_row(base, held, crossover.analyse(held.parameters, plant), command, "margin"),
                          "wall_s": time.perf_counter() - t1}
            landscape.write(spec, command, options.fit_options(), options.bounds, response, result, held,
                            out / "landscape.png", title=f"{name} L{level} ({axis})", plant=opened)
            estimates["margin"] = held.parameters
    finally:
        opened.close()
    # the estimates flown on the nonlinear aircraft (issue 15): their own columns
    from cosim import fly_study

    fmu_nl = options.nonlinear_fmu or fly_study.study_fmu(out, aircraft=options.aircraft)  # of the case's aircraft
    nonlinear = fly_study.fly_case(flown, estimates, out, fmu_nl, options.pilot, options.engine)
    row.update(nonlinear["tracking"])
    if margin_row is None:
        row["methods"] = list(options.methods)  # the tracking estimate alone (--methods tracking)
    else:
        margin_row.update(nonlinear["margin"])
        row["margin"] = _finite(margin_row)
    if options.aircraft is not None:  # case.json says which flight model it was (the table has no column for it)
        row["aircraft"] = {"file": options.aircraft, "name": heli.aircraft.name}
    atomic_write_text(out / "case.json", json.dumps(_finite(row), indent=2) + "\n")
    return row


def _row(base, result, ana, command, method="tracking"):
    """A case's row of the study table for one estimate (``tracking`` or ``margin``)."""
    p, m = result.parameters, result.margins or {}
    reach = result.best_reachable or {}
    return {
        **{k: base[k] for k in ("mte", "level", "axis", "trim_choice", "trim_speed_kt", "trim_track_deg",
                                "mean_speed_kt", "top_speed_kt", "linear_prediction_deg")},
        "method": method,
        "duration_s": command.duration_s, "cost": result.cost,
        "Kp": p["Kp"], "TL": p["TL"], "TI": p["TI"],
        "active_bounds": " ".join(result.active_bounds),
        "vaf": result.vaf,
        "crossover_rad_s": ana["crossover_rad_s"], "phase_margin_deg": ana["phase_margin_deg"],
        "gain_margin_dB": m.get("gain_margin_dB", math.nan),
        "loop_quality": result.loop_quality or "",
        "closed_loop_stable": bool(ana["closed_loop_stable"]),
        "closed_loop_max_real_1_per_s": ana["closed_loop_max_real_1_per_s"],
        "closed_loop_unstable_poles": ana["closed_loop_unstable_poles"],
        "plant_own_unstable_poles": m.get("plant_own_unstable_poles", ""),
        "best_reachable_phase_margin_deg": reach.get("phase_margin_deg", math.nan),
        "best_reachable_gain_margin_dB": reach.get("gain_margin_dB", math.nan),
        "best_reachable_max_real_1_per_s": math.nan if reach.get("pilot_loop_max_real_1_per_s") is None
        else reach["pilot_loop_max_real_1_per_s"],
        "simulations": result.simulations,
        **{k: base[k] for k in ("inverse_max_path_error_m", "path_smoothing_s", "ripple_deg", "ripple_qs_rms_deg",
                                "ripple_peak_rad_s", "path_zero_pairs")},
        "status": STATUS_OK if result.feasible else STATUS_INFEASIBLE, "error": "",
    }


def _finite(row):
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def _case_process(mte_name, level, case_dir, options, scratch=None):
    """Body of a case's process: the case, or a failure record with its one-line reason."""
    if scratch is not None:
        tempfile.tempdir = scratch  # removed by the study even when this process is killed
    try:
        run_case(mte_name, level, case_dir, options)
    except BaseException as exc:  # noqa: BLE001 - every failure is recorded, the study goes on
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if not isinstance(exc, CosimError):
            reason = f"{type(exc).__name__}: {reason}"
            (Path(case_dir) / "error.txt").write_text(traceback.format_exc())
        _write_failure(mte_name, level, case_dir, reason)


def _write_failure(mte_name, level, case_dir, reason):
    from cosim import mte

    name = mte.canonical_name(mte_name)
    Path(case_dir).mkdir(parents=True, exist_ok=True)
    row = {"mte": name, "level": int(level), "axis": mte.axis_of(name), "status": "failed", "error": reason}
    atomic_write_text(Path(case_dir) / "case.json", json.dumps(row, indent=2) + "\n")


def run_study(out_dir, mtes=MTES, levels=LEVELS, options=None, workers=1, scheduler=None, resume=False,
              progress=None, timeout_s=None, trim_sensitivity=False, sim_timeout_s=None, reused=None):
    """Run every case, then write table, figures and report; returns the table (DataFrame).

    Parameters
    ----------
    out_dir : path
        The study folder; one sub-folder per case.
    mtes, levels : sequences
        Which manoeuvres and levels (default all four and 1, 2, 3).
    options : StudyOptions
    workers : int
        Cases run at once, each in its own process.
    scheduler : str, optional
        A dask.distributed scheduler address: cases run on that cluster.
    resume : bool
        Skip cases whose case.json says finished.
    progress, reused : callable, optional
        ``progress(done, total, case_name, failed)`` after each case run now; with ``resume``,
        ``reused(folder, kept, to_run)`` (case names) for each folder before its cases run.
    timeout_s : float, optional
        Wall-clock limit: when it passes, running cases are stopped, and the table and report
        are written from what finished, marked incomplete.
    trim_sensitivity : bool
        Also fly every case under the other trim choices (top, mean, hover), each in
        ``out_dir/trim-<choice>``, and write ``sensitivity.csv``/``sensitivity.md`` and the
        report's sensitivity table (:func:`cosim.cases.sensitivity_table`).
    """
    from cosim import mte
    from cosim.fit.objective import one_blas_thread
    from cosim.fly_study import study_fmu

    options = options or StudyOptions()
    for name in mtes:
        mte.canonical_name(name)  # unknown names fail before any work
    for level in levels:
        if level not in LEVELS:
            raise CosimError(f"level must be 1, 2 or 3, got {level}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cases = [(mte.canonical_name(n), int(lv)) for n in mtes for lv in levels]
    runs = [(out, options, cases)]
    if trim_sensitivity:
        runs += _sensitivity_runs(out, cases, options)
    todos = [[c for c in run_cases if not (resume and case_finished(folder / case_dir_name(*c), opts.methods))]
             for folder, opts, run_cases in runs]
    deadline = None if timeout_s is None else time.monotonic() + float(timeout_s)
    # BLAS on one thread in the study's processes (forked from here), as in a fit's boxes: its
    # matrices are small, and BLAS threads spin on a core a case needs (0.5 -> 0.2 s of CPU)
    blas = one_blas_thread()
    blas.__enter__()
    helper = draw = None
    try:
        # the idle core's work (cosim.warmup): the GUID check and the pre-build beside preload
        helper = prebuild(runs, todos, options, ahead=max(1, int(workers))) if scheduler is None else None
        if scheduler is None and any(todos):
            preload(options.engine)
        if options.nonlinear_fmu is None:  # one nonlinear FMU for every case (built here if stale)
            fmu = (helper and checked_fmu(helper)) or study_fmu(out, aircraft=options.aircraft)
            options = replace(options, nonlinear_fmu=fmu)
            runs = [(folder, replace(opts, nonlinear_fmu=fmu), c) for folder, opts, c in runs]
        if helper is not None:  # the cases start: they take its flights (cosim.preflight), it takes idle CPU
            preflight.use(helper.scratch)
            helper.idle()
        if scheduler is None and todos[0]:
            draw = drawer()
        progress = progress or (lambda done, total, name, failed: None)
        total = sum(len(c) for _, _, c in runs)
        done, incomplete = 0, False
        drawn, finished = early_figures(draw, out, cases, todos[0])
        for (folder, opts, run_cases), todo in zip(runs, todos):
            folder.mkdir(parents=True, exist_ok=True)
            if resume and reused is not None:
                reused(folder, [case_dir_name(*c) for c in run_cases if c not in todo], [case_dir_name(*c) for c in todo])
            if not resume:
                for c in todo:
                    stale = folder / case_dir_name(*c) / "case.json"
                    if stale.exists():
                        stale.unlink()
            done += len(run_cases) - len(todo)
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            incomplete = _run_cases(todo, folder, opts, max(1, int(workers)), scheduler, progress, done, total,
                                    left, sim_timeout_s, finished if folder == out else None) or incomplete
            done += len(todo)
        gc.unfreeze()  # preload's freeze was for the forks: this process collects them again
        table = _write_all(out, cases, runs, options, incomplete, trim_sensitivity, drawn,
                           1 if scheduler is not None else max(1, int(workers)))
    finally:
        preflight.use(None)
        gc.unfreeze()
        for process in (helper, draw):
            if process is not None:
                process.close()
        blas.__exit__(None, None, None)
    return table


def _write_all(out, cases, runs, options, incomplete, trim_sensitivity, drawn, workers):
    """The end of :func:`run_study`: every case's record, the table, the sensitivity table, the
    figures (those of ``drawn`` made already, :func:`cosim.study_figures.draw_figures`) and the report."""
    records = load_cases(out, cases)
    table = collect_table(records)
    sensitivity = None
    if trim_sensitivity:
        by_choice = {trim_label(options.trim): records}
        for folder, opts, run_cases in runs[1:]:
            sub = {c: r for c, r in zip(run_cases, load_cases(folder, run_cases))}
            # a case whose trim is the same under this choice (the hover-turn) is the main run's
            by_choice[trim_label(opts.trim)] = [sub.get((r.mte, r.level), r) for r in records]
            collect_table(by_choice[trim_label(opts.trim)]).to_csv(folder / "table.csv", index=False, float_format="%.6g")
        sensitivity = sensitivity_table(by_choice)
    write_outputs(out, table, records, options, incomplete=incomplete, sensitivity=sensitivity, workers=workers,
                  drawn=drawn)
    table.attrs["incomplete"] = incomplete
    return table


def _sensitivity_runs(out, cases, options):
    """The extra runs of a trim sensitivity: one folder ``trim-<choice>`` per choice of
    :data:`cosim.trimchoice.TRIM_CHOICES` other than the study's own, holding only the cases
    whose trim speed differs from the study's (the others are the same computation)."""
    runs = []
    main = trim_label(options.trim)
    for choice in TRIM_CHOICES:
        if choice == main:
            continue
        differ = [c for c in cases if trim_condition(*c, choice)["speed_kt"] != trim_condition(*c, options.trim)["speed_kt"]]
        runs.append((out / f"trim-{choice}", replace(options, trim=choice), differ))
    return runs


def _run_cases(todo, out, options, workers, scheduler, progress, done, total, timeout_s, sim_timeout_s=None,
               finished=None):
    """Every case in a worker process (or on the cluster); whether the time limit cut the study
    short. A case that does not finish says why; one whose FMU hangs past ``sim_timeout_s``
    (default: the limit of a 120 s manoeuvre's simulation) fails alone. ``finished(case)`` is
    told of each case that ends (its case.json written)."""
    if sim_timeout_s is None:
        from cosim.watchdog import default_sim_timeout

        sim_timeout_s = default_sim_timeout(round(120.0 / options.pilot.step_s))
    deadline = None if timeout_s is None else time.monotonic() + float(timeout_s)
    todo = longest_first(todo)
    # the cases' temporary files (their FMUs' extraction) go where this removes them, even
    # when a case's process is killed (a time limit, a hanging FMU)
    scratch = tempfile.mkdtemp(prefix="cosim-study-")
    jobs = [(*case, str(out / case_dir_name(*case)), options, scratch if scheduler is None else None)
            for case in todo]
    seen, stopped = set(), 0
    runs = run_jobs(_case_process, jobs, workers=workers, scheduler=scheduler, deadline=deadline, isolate=True,
                    sim_timeout_s=sim_timeout_s)
    try:
        for run in runs:
            case = todo[run.index]
            case_dir = out / case_dir_name(*case)
            seen.add(run.index)
            if run.status == STOPPED:
                _write_failure(*case, case_dir, "stopped by the study's --timeout while it ran")
                stopped += 1
                continue
            if run.status == HUNG:
                _write_failure(*case, case_dir, run.reason)
            elif run.status == CRASHED or not (case_dir / "case.json").is_file():
                _write_failure(*case, case_dir, f"the case's process crashed ({run.reason or 'no case.json'})")
            done += 1
            progress(done, total, case_dir_name(*case), case_status(case_dir) not in (STATUS_OK, STATUS_INFEASIBLE))
            if finished is not None:
                finished(case)
    finally:
        runs.close()  # an interrupt in this loop's body: the cases still running are killed first
        shutil.rmtree(scratch, ignore_errors=True)
    for index in sorted(set(range(len(todo))) - seen):
        _write_failure(*todo[index], out / case_dir_name(*todo[index]), "not started: the study's --timeout passed first")
    return stopped + len(todo) - len(seen) > 0


def write_outputs(out_dir, table, records, options, incomplete=False, sensitivity=None, workers=1, drawn=None):
    """table.csv, table.md, figures (drawn on ``workers`` processes, but for those of ``drawn``,
    see :func:`cosim.study_figures.draw_figures`) and the report, from the table and the case records
    (:class:`cosim.cases.CaseRecord`, in study order); with a ``sensitivity`` table
    (:func:`cosim.cases.sensitivity_table`) also sensitivity.csv and sensitivity.md."""
    from cosim import report, study_figures

    out = Path(out_dir)
    tmp = out / ".table.csv.tmp"
    table.to_csv(tmp, index=False, float_format="%.6g")
    tmp.replace(out / "table.csv")
    atomic_write_text(out / "table.md", report.markdown_table(table) + "\n")
    if sensitivity is not None:
        sensitivity.to_csv(out / "sensitivity.csv", index=False, float_format="%.6g")
        atomic_write_text(out / "sensitivity.md", report.sensitivity_markdown(sensitivity) + "\n")
    figures = study_figures.draw_figures(out, table, records, workers, drawn=drawn)
    report.write_report(out, table, records, figures, asdict(options), incomplete=incomplete, sensitivity=sensitivity)
