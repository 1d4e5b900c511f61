"""`cosim bode`: the frequency response of a plant FMU, measured through the FMU."""

from __future__ import annotations

from pathlib import Path

import click

from cosim.cli.options import OUT_DIR

from cosim.cli.fit import plant_options
from cosim.cli.fitrun import measure_spec  # noqa: F401 - also offered here


@click.command("bode")
@plant_options
@click.option("--omega", "omega_text", default="0.1:30:60", show_default=True,
              help="Frequency grid LOW:HIGH:N (rad/s, log-spaced).")
@click.option("--out", "out_dir", type=OUT_DIR, required=True, help="Write bode.csv and bode.png here.")
def bode_command(fmu, input_name, output_name, sign, holds, params, drives, increments, lenient, output_unit_ok, units,
                 tau_s, tn_s,
                 step_s, engine, omega_text,
                 out_dir):
    """Measure a plant FMU's frequency response through the master and write bode.csv and bode.png."""
    from cosim.bode import parse_omega, write_bode
    from cosim.cli.fit import open_spec
    from cosim.executor import run_isolated
    from cosim.settings import PilotSettings

    omega = parse_omega(omega_text)
    pilot = PilotSettings(tau_s=tau_s, TN_s=tn_s, step_s=step_s)
    spec = open_spec(fmu, input_name, output_name, sign, holds, params, engine, drives, lenient, output_unit_ok,
                     increments=increments)
    from cosim.watchdog import default_sim_timeout

    # a hanging FMU is killed after the limit of a long manoeuvre's simulation (cosim.watchdog)
    m = run_isolated(f"{fmu}: frequency response", measure_spec, spec, omega, pilot, engine,
                     sim_timeout_s=default_sim_timeout(round(120.0 / step_s)))
    path = write_bode(m, out_dir, title=f"{Path(fmu).name}: {spec.input} -> {spec.output}, measured")
    worst = float(m.residual.max())
    w = m.omega_rad_s
    click.echo(f"{w.size} frequencies {w[0]:g}-{w[-1]:g} rad/s, {m.simulations} simulations, "
               f"largest relative residual {worst:.2g}")
    if w.size < omega.size:
        click.echo(f"notice: {omega.size - w.size} frequencies below {w[0]:g} rad/s left out: the probe loop's "
                   f"slow mode grows too far in the dwell they need (cosim.bode.MAX_GROWTH)", err=True)
    if worst > 1e-3:
        click.echo("notice: the residual is large: the plant is not linear and time-invariant at this amplitude", err=True)
    click.echo(f"wrote {path}, bode.png")


def register(main):
    main.add_command(bode_command)

