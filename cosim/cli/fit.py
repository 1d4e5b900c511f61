"""`cosim fit` and `cosim simulate`: parse options, call the library, print a table."""

from __future__ import annotations

from pathlib import Path

import click

from cosim.cli.fitrun import (check_axis, load_reference, open_plant_spec, open_spec, pairs,  # noqa: F401
                              plant_response, probe, quiet, time_notices)
from cosim.cli.plantopts import as_is, values
from cosim.cli.options import (AIRCRAFT, ENGINE, OUT_DIR, OVERWRITE, PILOT_SETTINGS, SCHEDULER, SIM_TIMEOUT, WORKERS,
                               positive_seconds)
from cosim.errors import CosimError

# the library (numpy, scipy, pandas, matplotlib, numba, fmpy) loads inside the commands, so
# that `cosim --help` and `cosim fit --help` answer at once


def plant_options(f):
    for option in reversed(
        [
            click.option("--fmu", "fmu", default=None, type=click.Path(dir_okay=False), help="Plant FMU (FMI 2.0 or 3.0 co-simulation; required)."),
            click.option("--input", "input_name", default=None, help="FMU input driven by the pilot (default: its only input)."),
            click.option("--output", "output_name", default=None, help="FMU output that is the attitude (default: its only output)."),
            click.option("--sign", type=click.Choice(["1", "-1"]), default="1", show_default=True, help="Orientation of the plant input."),
            click.option("--hold", "holds", multiple=True, metavar="NAME=VALUE",
                         help="Hold another input at a value (FMU units; u[2]=0 for an element, true/false, [a, b])."),
            click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
                         help="Set an FMU parameter, structural ones too (FMU units; A=[a, b, ...] row-major)."),
            click.option("--drive", "drives", multiple=True, metavar="NAME=FILE.csv",
                         help="Drive another input from a CSV time history (time s, value in FMU units)."),
            click.option("--increments", is_flag=False, flag_value="start", default=None, metavar="[VARIABLE]",
                         help="An FMU that starts trimmed, with absolute values: the pilot's output is an increment on "
                              "the input's trim (its start value, or VARIABLE's value after initialisation, e.g. "
                              "trim_theta_1s) and the attitude is the output's change from its value there."),
            click.option("--lenient", is_flag=True, help="Run an FMU whose model description fails validation."),
            click.option("--output-unit-ok", is_flag=True,
                         help="Accept an output that is not an angle (the loop then runs in the FMU's unit)."),
            click.option("--units", type=click.Choice(["deg", "rad"]), default="deg", show_default=True, help="Angle unit of reference/measured CSVs."),
            *PILOT_SETTINGS,
            ENGINE,
        ]
    ):
        f = option(f)
    return f


def _simulate(spec, command, kp, tl_s, ti_s, tau_s, tn_s, step_s, engine):
    from cosim import master

    plant = spec.open()
    try:
        return master.simulate(plant, command, kp, tl_s, ti_s, tau_s=tau_s, TN_s=tn_s, step_s=step_s, engine=engine)
    finally:
        plant.close()


@click.command("fit")
@plant_options
@click.option("--reference", "reference_csv", type=click.Path(dir_okay=False), help="Command CSV: time (s), angle.")
@click.option("--mte", default=None, help="Manoeuvre whose inverse-simulated attitude is the command.")
@click.option("--level", type=click.IntRange(1, 3), default=None,
              help="Level of --mte: 1 the most aggressive task, 3 the gentlest (not ADS-33's HQ Levels).")
@click.option("--measured", "measured_csv", type=click.Path(dir_okay=False), help="Measured response CSV: identification mode.")
@click.option("--trim", default=None, metavar="top|mean|hover|KT",
              help="With --mte: where the manoeuvre's plant should be trimmed [default: mean]; the FMU is yours and "
                   "is not rebuilt: a warning says when its plant data were trimmed elsewhere.")
@AIRCRAFT
@click.option("--columns", default=None, metavar="TIME,ANGLE", help="Columns of the CSVs to use (names or 1-based numbers).")
@click.option("--free", "free", multiple=True, metavar="NAME[,NAME]", help="Also estimate these (tau, TN; Kp, TL, TI are free by default).")
@click.option("--fix", "fix", multiple=True, metavar="NAME=VALUE", help="Hold a pilot parameter at a value (Kp, TL, TI, tau s, TN s).")
@click.option("--bounds", default="", help="e.g. Kp=0.1:0.3,TL=0.1:0.6,TI=0.1:1.2,tau=0.05:0.4,TN=0.02:0.3")
@click.option("--splits", default="4", show_default=True, help="Sub-ranges per free parameter: N, or e.g. Kp=4,TL=4,TI=4,tau=2.")
@click.option("--plant-data", "plant_data", type=click.Path(dir_okay=False), default=None,
              help="Plant data JSON (num, den, actuator_tau_s, sign) for the loop analysis and the margins "
                   "(default: a cosim-built FMU's own; the margins' is measured through the FMU).")
@click.option("--min-phase-margin", "min_pm_deg", type=float, default=None,
              help="Every box keeps the loop's phase margin at least this (deg); exit status 4 if none can.")
@click.option("--min-gain-margin", "min_gm_db", type=float, default=None,
              help="Every box keeps the loop's gain margin at least this (dB).")
@click.option("--workers", type=WORKERS, default=None,
              help="Local processes for the boxes [default: one for a small fit, more for every further 2 s of "
                   "estimated work, at most all cores].")
@click.option("--scheduler", type=SCHEDULER, default=None, help="dask.distributed scheduler address: run the boxes there.")
@click.option("--timeout", "timeout_s", type=float, default=None, callback=positive_seconds,
              help="Wall-clock limit (s) from the command's start: stop and write the best so far, marked "
                   "incomplete (exit status 3).")
@SIM_TIMEOUT
@click.option("--resume", is_flag=True, help="Keep the finished boxes of an interrupted run in --out (boxes.jsonl).")
@OVERWRITE
@click.option("--from", "from_json", type=click.Path(dir_okay=False), default=None,
              help="Rerun the fit a fit.json records (its options and files), into --out.")
@click.option("--out", "out_dir", type=OUT_DIR, default=None,
              help="Write fit.json, history.csv, comparison.png, bode.png (and boxes.jsonl as boxes finish).")
@click.pass_context
def fit_command(ctx, **opts):
    """Fit the pilot's Kp, TL, TI (or any free set: --free, --fix) with SLSQP in every sub-box of the bounds."""
    import time

    from cosim.cli.fitrun import RUNTIME, options_from, run_fit

    # the time limit counts from here: the command's inverse simulation and the FMU's probe too
    started = time.monotonic()
    if opts["trim"] is not None and (opts["from_json"] or not opts["mte"]):
        raise CosimError("--trim needs --mte (and no --from): it says where the manoeuvre's plant is trimmed")
    if opts["aircraft"] is not None and not (opts["mte"] or opts["from_json"]):
        raise CosimError("--aircraft needs --mte: it names the flight model the manoeuvre is inverse-simulated on")
    if opts["from_json"]:
        # only the options this fit has; --from reruns whatever the record holds
        for key in ("drives", "lenient", "output_unit_ok", "increments"):
            if ctx.get_parameter_source(key).name == "DEFAULT":
                opts.pop(key)
        given = [k for k in opts if k not in RUNTIME and ctx.get_parameter_source(k).name != "DEFAULT"]
        if given:
            raise CosimError(f"--from reruns a recorded fit: give only --out (and --workers), not --{given[0]}")
        opts = options_from(opts["from_json"], opts)
    else:
        explicit = {k for k in opts if ctx.get_parameter_source(k).name != "DEFAULT"}
        opts["_explicit"] = sorted(explicit)
    opts["_started"] = started
    with quiet(opts["out_dir"]):
        status = _claimed(opts, run_fit)
    from cosim.cli import session

    # every file is written and closed, the lock released: no interpreter teardown after this
    session.exit_now(status)


def _claimed(opts, run):
    """``run(opts)`` with --out claimed for this run (an earlier result refused unless --resume or
    --overwrite; a live run's folder refused) and the interruption's hint set."""
    from cosim.cli import session

    out_dir = opts["out_dir"]
    if (opts["resume"] or opts["overwrite"]) and not out_dir:
        raise CosimError(f"{'--resume' if opts['resume'] else '--overwrite'} needs --out, the folder of the earlier run")
    if not out_dir:
        session.set_hint("nothing was kept; give --out DIR to keep finished boxes, and --resume to go on")
        return run(opts)
    from cosim.outdir import claim

    with claim(out_dir, resume=opts["resume"], overwrite=opts["overwrite"], earlier=("fit.json", "boxes.jsonl")):
        session.set_hint(f"the finished boxes are kept in {Path(out_dir) / 'boxes.jsonl'}; "
                         "run the same command with --resume to go on")
        return run(opts)


@click.command("simulate")
@plant_options
@click.option("--reference", "reference_csv", type=click.Path(dir_okay=False), help="Command CSV: time (s), angle.")
@click.option("--mte", default=None, help="Manoeuvre whose inverse-simulated attitude is the command.")
@click.option("--level", type=click.IntRange(1, 3), default=None, help="Aggression level of --mte.")
@click.option("--kp", type=float, required=True, help="Pilot gain (-).")
@click.option("--tl", "tl_s", type=float, required=True, help="Lead time constant (s).")
@click.option("--ti", "ti_s", type=float, required=True, help="Lag time constant (s).")
@SIM_TIMEOUT
@click.option("--plant-data", "plant_data", type=click.Path(dir_okay=False), default=None,
              help="Plant data JSON (num, den, actuator_tau_s, sign) for the loop analysis (default: a cosim-built "
                   "FMU's own; else the plant's response is measured through the FMU).")
@click.option("--out", "out_dir", type=OUT_DIR, default=None,
              help="Write simulate.json, history.csv, comparison.png and bode.png.")
def simulate_command(**opts):
    """Fly the closed loop once with given pilot parameters."""
    with quiet(opts["out_dir"]):
        _simulate_once(**opts)


def _simulate_once(fmu, input_name, output_name, sign, holds, params, drives, lenient, output_unit_ok, units, tau_s,
                   tn_s, step_s, engine, reference_csv, mte, level, kp, tl_s, ti_s, plant_data, out_dir,
                   sim_timeout_s=None, increments=None):
    from cosim import master
    from cosim.cli.fitrun import control_name, loop_for, loop_line
    from cosim.executor import run_isolated
    from cosim.plantinfo import plant_record
    from cosim.results import write_simulation
    from cosim.settings import PilotSettings

    values(holds, "--hold"), values(params, "--param")  # a bad or repeated one refused before any work
    pilot = PilotSettings(tau_s=tau_s, TN_s=tn_s, step_s=step_s)  # bad settings fail before any work
    command = load_reference(reference_csv, mte, level, units)
    spec, unit = open_plant_spec(fmu, input_name, output_name, sign, holds, params, engine, drives, lenient,
                                 output_unit_ok, out_dir, increments=increments)
    if unit:
        command = as_is(command, units)
    time_notices(command, step_s)
    check_axis(mte, spec)
    record = plant_record(fmu, spec.params, spec.sign, plant_data)  # a bad --plant-data fails before the run
    from cosim.watchdog import default_sim_timeout

    if sim_timeout_s is None:
        sim_timeout_s = default_sim_timeout(master.grid(command, step_s).size)
    hist = run_isolated(f"{fmu}: simulation", _simulate, spec, command, kp, tl_s, ti_s, tau_s, tn_s, step_s, engine,
                        sim_timeout_s=sim_timeout_s)
    j = master.cost(hist.time_s, hist.reference_rad, hist.response_rad)
    vaf = master.vaf(hist.reference_rad, hist.response_rad)
    click.echo(f"cost J = {j:.6g} deg^2, VAF = {vaf:.2f} %")
    parameters = {"Kp": kp, "TL": tl_s, "TI": ti_s, "tau": tau_s, "TN": tn_s}
    analysis, loop = None, None
    if record is None and not out_dir:
        # measuring a vendor plant's response costs seconds: done for the files (--out) only
        click.echo("notice: no loop analysis: the FMU carries no plant data; give --out (its response is then "
                   "measured through the FMU) or --plant-data", err=True)
    else:
        analysis, loop = loop_for(parameters, record, spec, engine, pilot)
        click.echo(loop_line(loop))
    if out_dir:
        from cosim.cli import session
        from cosim.outdir import write_or_rescue

        written = []

        def write(where):
            written[:] = write_simulation(hist, where, parameters, j, vaf, str(Path(fmu).resolve()), command.name,
                                          loop, analysis, control=control_name(spec))

        # a write that fails now keeps the simulation elsewhere and says where
        write_or_rescue("simulate", write, out_dir, "history.csv", base=session.system_tmp())
        click.echo(f"wrote {Path(out_dir) / 'simulate.json'}, " + ", ".join(written))


def register(main):
    main.add_command(fit_command)
    main.add_command(simulate_command)
