"""The body of `cosim fit`: options to a fit, its warnings, loop analysis and provenance.

Kept apart from :mod:`cosim.cli.fit` (which only declares the options, so that ``--help``
answers at once); everything heavy is imported inside the functions.
"""

from __future__ import annotations

from pathlib import Path

import click

from cosim.cli.fitloop import (LOOP_NEEDS_MEASURED, LOOP_OMEGA_TEXT, draw_beside, loop_for, loop_line,  # noqa: F401
                               measure_spec, plant_response)
from cosim.cli.plantopts import as_is, named, quiet, time_notices, values  # noqa: F401 - also offered here
from cosim.cli.progress import Progress
from cosim.cli.provenance import RUNTIME, options_from, provenance, sha256  # noqa: F401 - also offered here
from cosim.errors import CosimError

__all__ = ["pairs", "load_reference", "probe", "probe_on", "warm_on", "plant_spec_of", "check_axis", "open_spec",
           "plant_response", "measure_spec", "run_fit", "options_from", "sha256", "RUNTIME", "Progress", "TRIM_SPEED_TOLERANCE_KT", "LOOP_NEEDS_MEASURED",
           "trim_warning", "loop_for", "loop_line", "control_name", "provenance", "LOOP_OMEGA_TEXT"]

#: A plant trimmed further than this from the manoeuvre's speed is said (kt).
TRIM_SPEED_TOLERANCE_KT = 10.0
#: Options whose values are paths: recorded absolute, so that --from finds them from anywhere.
_PATHS = ("fmu", "reference_csv", "measured_csv", "plant_data", "aircraft")
#: Options that say where and how fast, not what: --from takes them from its own command line.


def pairs(items, what):
    """``{name: number}`` of ``NAME=NUMBER`` items (see :func:`cosim.cli.plantopts.named`)."""
    return named(items, what, float, "NAME=NUMBER")


def load_reference(reference_csv, mte, level, units="deg", step_s=None, columns=None, aircraft=None):
    """The command: from a CSV file (``columns`` picks two of a wider one), or from the inverse
    simulation of a manoeuvre (on the flight model of ``aircraft``, a data file; None: the Lynx)."""
    from cosim import reference as ref

    if reference_csv and mte:
        raise CosimError("give either --reference or --mte, not both")
    if reference_csv:
        return ref.load_csv(reference_csv, units=units, columns=columns)
    if mte:
        if level is None:
            raise CosimError("--mte needs --level 1, 2 or 3")
        try:
            from cosim import inverse
        except ImportError:
            raise CosimError("the manoeuvre library is not available in this installation") from None
        return inverse.command(mte, level, step_s, aircraft=aircraft)
    raise CosimError("give a command: --reference CSV or --mte NAME --level N")


def probe(spec, engine):
    """Open the plant once and close it: the resolved spec, its notices (the engine's, the
    validation's) and its output unit ("" for an angle). A bad FMU or variable name fails here,
    before any work starts; and the kind of compiled loop it takes (None: the fmpy loop, see
    :func:`cosim.compiled.loop_kind`)."""
    plant = spec.open()
    try:
        return probe_on(plant, engine)
    finally:
        plant.close()


def probe_on(plant, engine):
    """:func:`probe` of an opened plant (a :class:`cosim.executor.Resident`'s, kept open)."""
    from cosim import master

    resolved, notice = master.resolve_engine(plant, engine)
    kind = None
    if resolved == "compiled":
        from cosim.compiled import loop_kind

        kind = loop_kind(plant)
    return plant.spec, [n for n in (notice, *plant.warnings) if n], plant.output_unit, kind


def warm_on(plant, engine):
    """Ready a resident worker for the boxes while the command prepares them: the compiled
    loop of its plant loaded (numba's cache) and SciPy's optimiser imported."""
    from cosim import master
    from cosim.fit.objective import preload_box

    if master.resolve_engine(plant, engine)[0] == "compiled":
        from cosim.compiled import loop_kind, preload

        preload(*loop_kind(plant))
    preload_box()


def check_axis(mte, spec):
    """A notice when a manoeuvre's axis and our FMU's axis differ (a vendor's names are unknown)."""
    if not mte:
        return
    from cosim import mte as mte_mod
    from cosim.axes import axis_of_output

    axis = axis_of_output(spec.output)
    wanted = mte_mod.axis_of(mte_mod.canonical_name(mte))
    if axis is not None and axis != wanted:
        click.echo(f"notice: {mte} is a {wanted}-axis task but the FMU's output {spec.output} is {axis}", err=True)


def open_spec(fmu, input_name, output_name, sign, holds, params, engine, drives=(), lenient=False,
              output_unit_ok=False, out_dir=None, increments=None):
    """The resolved :class:`cosim.plant.PlantSpec` of the plant options (see :func:`open_plant_spec`)."""
    return open_plant_spec(fmu, input_name, output_name, sign, holds, params, engine, drives, lenient,
                           output_unit_ok, out_dir, increments=increments)[0]


def plant_spec_of(fmu, input_name, output_name, sign, holds, params, drives=(), lenient=False, output_unit_ok=False,
                  out_dir=None, increments=None):
    """The :class:`cosim.plant.PlantSpec` of the plant options, not opened (CosimError for a
    bad option); the FMU's messages go to ``out_dir``/fmu.log when given."""
    from cosim.plant import PlantSpec
    from cosim.drives import parse_drive

    if not fmu:
        raise CosimError("give the plant: --fmu FILE")
    log = str(Path(out_dir) / "fmu.log") if out_dir else None
    return PlantSpec(fmu, input_name, output_name, float(sign),
                     tuple(sorted(values(holds, "--hold").items())), tuple(sorted(values(params, "--param").items())),
                     drives=tuple(parse_drive(d) for d in drives), lenient=lenient, output_unit_ok=output_unit_ok,
                     log_file=log, increments=increments)


def open_plant_spec(fmu, input_name, output_name, sign, holds, params, engine, drives=(), lenient=False,
                    output_unit_ok=False, out_dir=None, increments=None, resident=None, preload_here=True):
    """The resolved :class:`cosim.plant.PlantSpec` and its output unit ("" for an angle); the
    FMU's messages go to ``out_dir``/fmu.log when given. With ``resident`` (a
    :class:`cosim.executor.Resident` of the same spec, given :func:`probe_on` and then
    :func:`warm_on` to do) the probe's answer is taken from there; this process then readies the
    compiled loop only when ``preload_here``, for workers forked from it."""
    from cosim import master  # noqa: F401
    from cosim.executor import run_isolated

    spec = plant_spec_of(fmu, input_name, output_name, sign, holds, params, drives, lenient, output_unit_ok, out_dir,
                         increments)
    # every FMU call of the command line runs in a worker process: an FMU that crashes takes
    # only that process down, and the command says so in one line
    if resident is not None:
        # submitted when it started (run_fit), with warm_on after it (answered before the boxes)
        spec, notices, unit, kind = resident.result(f"{fmu}: loading")
        if kind is not None and preload_here:
            from cosim.compiled import preload

            preload(*kind)  # for the other workers, forked from this process
    else:
        # Everything a worker needs is imported here, before the first worker is forked: the
        # workers (the probe, the boxes, the winner's re-run) then start with it loaded instead
        # of importing it each (numba alone is about 0.3 s a process).
        if engine != "fmpy":
            import cosim.compiled  # noqa: F401
        spec, notices, unit, kind = run_isolated(f"{fmu}: loading", probe, spec, engine)
        if kind is not None:
            from cosim.compiled import preload

            preload(*kind)  # loaded here once, inherited by every worker forked from now on
    if unit:
        notices.append(f"the output {spec.output} is in {unit}, not an angle: the reference is read as is, in {unit}, "
                       f"and the files say {unit}")
    for notice in notices:
        click.echo(f"notice: {notice}", err=True)
    return spec, unit


def _pilot_options(opts):
    """FitOptions from --free, --fix, --splits and the pilot settings."""
    from cosim.fit import FitOptions, parse_free, parse_splits
    from cosim.settings import PilotSettings

    fixed = pairs(opts["fix"], "--fix")
    free = parse_free(opts["free"], fixed)
    tau_s, tn_s = opts["tau_s"], opts["tn_s"]
    explicit = set(opts.get("_explicit", ()))
    for name, key, flag in (("tau", "tau_s", "--tau"), ("TN", "tn_s", "--tn")):
        if name in fixed:
            if key in explicit and opts[key] != fixed[name]:
                raise CosimError(f"{name} is given twice: {flag} {opts[key]:g} and --fix {name}={fixed[name]:g}")
            if name == "tau":
                tau_s = fixed.pop(name)
            else:
                tn_s = fixed.pop(name)
        elif name in free and key in explicit:
            raise CosimError(f"{name} is free (--free), so {flag} has no effect: drop one of them")
    splits = parse_splits(opts["splits"], free)
    return FitOptions(pilot=PilotSettings(tau_s=tau_s, TN_s=tn_s, step_s=opts["step_s"]), splits=splits,
                      engine=opts["engine"], free=free, fixed=tuple(sorted(fixed.items())))


def trim_warning(mte, level, record, trim=None):
    """The warning when the plant (``record``: its plant data, with ``condition.speed_kt``) is
    trimmed more than :data:`TRIM_SPEED_TOLERANCE_KT` from where manoeuvre ``mte`` at ``level``
    is linearised under ``trim`` (:func:`cosim.trimchoice.trim_condition`); None otherwise or
    when either is unknown."""
    if not mte or record is None or "speed_kt" not in record.get("condition", {}):
        return None
    from cosim.trimchoice import DEFAULT_TRIM, trim_condition

    cond = trim_condition(mte, level, DEFAULT_TRIM if trim is None else trim)
    want = cond["speed_kt"]
    have = float(record["condition"]["speed_kt"])
    if abs(want - have) > TRIM_SPEED_TOLERANCE_KT:
        return (f"the plant is trimmed at {have:g} kt but {mte} level {level} with trim '{cond['choice']}' is "
                f"linearised at {want:g} kt: its linear model may not describe the aircraft in this manoeuvre (the "
                f"study builds a plant at {want:g} kt for this case; cosim heli plants --speed {want:g} --track "
                f"{cond['track_deg']:g} and cosim build-fmus build it here)")
    return None


def run_fit(opts):
    """Run `cosim fit` with its parsed options; returns the exit status (3: incomplete).

    The FMU's worker process (a :class:`cosim.executor.Resident`) starts first, as soon as the
    plant options are read: it probes the FMU, readies itself for the boxes and runs them (and
    the winner's re-run) with the FMU opened once, while this process reads the command and
    imports what writes the results; with ``--workers N`` or a large fit
    (:func:`cosim.fit.auto_workers`) it is the first of the box workers.
    """
    from cosim.executor import Resident

    for k in _PATHS:
        if opts.get(k):
            opts[k] = str(Path(opts[k]).resolve())
    resident = None
    try:
        spec = plant_spec_of(opts["fmu"], opts["input_name"], opts["output_name"], opts["sign"], opts["holds"],
                             opts["params"], opts.get("drives") or (), opts.get("lenient", False),
                             opts.get("output_unit_ok", False), opts["out_dir"], opts.get("increments"))
    except CosimError:
        spec = None  # said where the options are checked, in the order they always were
    try:
        if spec is not None:
            # forked before the library's imports: both processes import what they need at once,
            # on two cores; the probe's answer (or error) is taken where the FMU was probed before
            resident = Resident(spec)
            resident.submit(probe_on, opts["engine"])
            resident.submit(warm_on, opts["engine"])
        return _run_fit(opts, resident)
    finally:
        if resident is not None:
            resident.close()


def _run_fit(opts, resident):
    from cosim import reference as ref
    from cosim.fit import auto_workers, box_count, check_resources, fit, parse_bounds
    from cosim.plantinfo import plant_record

    bounds_ = parse_bounds(opts["bounds"])
    options = _pilot_options(opts)
    # too many boxes, or too little memory for the workers: refused before any work
    check_resources(box_count(options.splits, options.free), 0 if opts["scheduler"] else opts["workers"] or 1)
    values(opts["holds"], "--hold"), values(opts["params"], "--param")  # a bad or repeated one refused before any work
    units, columns = opts["units"], opts["columns"]
    command = load_reference(opts["reference_csv"], opts["mte"], opts["level"], units, columns=columns,
                             aircraft=opts.get("aircraft"))
    measured = ref.load_csv(opts["measured_csv"], units=units, columns=columns) if opts["measured_csv"] else None
    fmu = opts["fmu"]
    workers = opts["workers"]
    if workers is None and not opts["scheduler"]:
        from cosim import master

        workers = auto_workers(box_count(options.splits, options.free), master.grid(command, options.pilot.step_s).size)
    # one worker: the resident alone readies its loop; more: this process readies it, and forks them
    spec, unit = open_plant_spec(fmu, opts["input_name"], opts["output_name"], opts["sign"], opts["holds"],
                                 opts["params"], opts["engine"], opts.get("drives") or (), opts.get("lenient", False),
                                 opts.get("output_unit_ok", False), opts["out_dir"], increments=opts.get("increments"),
                                 resident=resident, preload_here=workers != 1)
    if unit:
        command, measured = as_is(command, units), as_is(measured, units)
    coverage = None
    if measured is not None:
        command, coverage = ref.covered_part(command, measured, options.pilot.step_s)
        if coverage:
            click.echo(f"notice: {coverage['note']}", err=True)
    time_notices(command, options.pilot.step_s)
    check_axis(opts["mte"], spec)
    record = plant_record(fmu, spec.params, spec.sign, opts["plant_data"])
    # the margin-constrained estimate (issue 12)
    min_pm, min_gm = opts.get("min_pm_deg"), opts.get("min_gm_db")
    for value, name in ((min_pm, "--min-phase-margin"), (min_gm, "--min-gain-margin")):
        if value is not None and not (0.0 <= value < 90.0):
            raise CosimError(f"{name} must be a number in [0, 90), got {value:g}")
    if min_gm is not None and min_pm is None:
        min_pm = 0.0  # a gain margin alone: the phase margin only kept positive
    response = plant_response(spec, opts["plant_data"], opts["engine"], pilot=options.pilot,
                              measure=min_pm is not None or opts["plant_data"] is not None)
    if min_pm is not None:
        import dataclasses

        from cosim.fit import MarginConstraints

        options = dataclasses.replace(options, constraints=MarginConstraints(min_pm, min_gm, response))
    out_dir = opts["out_dir"]
    if opts["resume"] and not out_dir:
        raise CosimError("--resume needs --out, the folder of the interrupted run")
    checkpoint = Path(out_dir) / "boxes.jsonl" if out_dir else None
    kept = 0
    if checkpoint is not None and checkpoint.exists():
        if opts["resume"]:
            # said before the work starts: the fit reads the same boxes (the same fingerprint)
            from cosim.fit.checkpoint import fingerprint, read_checkpoint

            before = max(0, len(checkpoint.read_text().splitlines()) - 1)
            kept = len(read_checkpoint(checkpoint, fingerprint(spec, command, measured, bounds_, options)))
            click.echo(f"resume: reused {kept} finished boxes of {checkpoint}, discarded {before - kept} (of another "
                       f"fit or cut short)", err=True)
        else:
            checkpoint.unlink()
    if checkpoint is not None and opts.get("overwrite"):
        (Path(out_dir) / "fit.json").unlink(missing_ok=True)  # the earlier result goes only with --overwrite
    from cosim.cli.session import time_left

    timeout_s = time_left(opts.get("timeout_s"), opts.get("_started"))
    n_boxes = box_count(options.splits, options.free)
    with Progress(n_boxes, f"fitting {n_boxes} boxes") as bar:

        def progress(outcome):
            # the first finished box imports the writers and matplotlib's Agg figure: this
            # process waits for the workers then, so the import costs no wall time of its own
            import matplotlib.backends.backend_agg  # noqa: F401
            import matplotlib.figure  # noqa: F401

            import cosim.results  # noqa: F401
            import pandas  # noqa: F401 - history.csv

            # the checkpoint's boxes come first (cosim.fit.fit): reused, not in the time estimate
            bar.update(failed=outcome.message.startswith("failed"), reused=bar.done < kept)

        result = fit(spec, command, measured=measured, bounds=bounds_, options=options,
                     progress=progress, workers=workers, scheduler=opts["scheduler"],
                     checkpoint=checkpoint, timeout_s=timeout_s, isolate=True, plant_response=response,
                     sim_timeout_s=opts.get("sim_timeout_s"), limit_s=opts.get("timeout_s"), resident=resident)
    trim = trim_warning(opts["mte"], opts["level"], record, opts.get("trim"))
    if trim:
        result.warnings.append(trim)
    for w in result.warnings:
        click.echo(f"warning: {w}", err=True)
    from cosim import crossover
    from cosim.results import summary_table, write_fit

    analysis, loop = loop_for(result.parameters, record, spec, opts["engine"], options.pilot, response)
    click.echo(summary_table(result))
    click.echo(loop_line(loop))
    if out_dir:
        from cosim.cli import session
        from cosim.outdir import write_or_rescue

        extra = {"measured": opts["measured_csv"], "loop": loop, "provenance": provenance(opts, spec),
                 "fmu_start_time_s": float(command.time_s[0])}
        if measured is not None:
            extra["coverage"] = coverage or {"command_s": [float(command.time_s[0]), float(command.time_s[-1])],
                                             "fitted_s": [float(command.time_s[0]), float(command.time_s[-1])],
                                             "share": 1.0, "note": "the measured response covers the whole command"}

        def write(where):
            # the Bode figure is drawn by a child on the other core while this one writes the rest
            bode = (draw_beside(crossover.plot_bode, analysis, Path(where) / "bode.png", "pilot x plant:")
                    if analysis is not None else (lambda: None))
            try:
                write_fit(result, where, fmu, command.name, extra=extra, measured=measured, control=control_name(spec))
            finally:
                bode()

        # a write that fails now keeps the result elsewhere and says where
        write_or_rescue("fit", write, out_dir, "fit.json", base=session.system_tmp())
        click.echo(f"wrote {Path(out_dir) / 'fit.json'}, history.csv, comparison.png"
                   + (", bode.png" if analysis is not None else ""))
    if not result.feasible:
        b = result.best_reachable
        at = f"Kp = {b['Kp']:.4g}, TL = {b['TL']:.4g} s, TI = {b['TI']:.4g} s"
        if b.get("limited_by") == "stability":
            click.echo(f"infeasible: no pilot within the bounds keeps the margins and a stable pilot loop; the least "
                       f"unstable that keeps them has its rightmost pole at {b['pilot_loop_max_real_1_per_s']:+.3g} 1/s "
                       f"(phase margin {b['phase_margin_deg']:.1f} deg, gain margin {b['gain_margin_dB']:.1f} dB) at "
                       f"{at}", err=True)
        else:
            click.echo(f"infeasible: no pilot within the bounds keeps the margins; the best reachable is a phase "
                       f"margin of {b['phase_margin_deg']:.1f} deg and gain margin of {b['gain_margin_dB']:.1f} dB "
                       f"at {at}", err=True)
        return 4
    if not result.complete:
        click.echo(f"incomplete: {len(result.boxes)} of {result.boxes_total} boxes finished before the time limit", err=True)
        return 3
    return 0


def control_name(spec):
    """The FMU input the pilot drives, with the helicopter control it is where known."""
    from cosim.axes import AXES, axis_of_output

    axis = axis_of_output(spec.output)
    return f"{spec.input} ({AXES[axis].control})" if axis in AXES else str(spec.input)
