"""The loop analysis of `cosim fit` and `cosim simulate` (:mod:`cosim.loop`): the plant's
response (plant data, or measured through the FMU in a worker process), the one-line summary,
and the Bode figure drawn beside the other files (:func:`draw_beside`)."""

from __future__ import annotations

import os
import sys
import threading
from pathlib import Path

import click

from cosim.errors import CosimError

__all__ = ["measure_spec", "loop_for", "plant_response", "loop_line", "draw_beside", "LOOP_NEEDS_MEASURED",
           "LOOP_OMEGA_TEXT"]

LOOP_NEEDS_MEASURED = ("the FMU carries no plant data (no num/den/T_act/sign parameters) and none was given "
                       "(--plant-data), and measuring its response through the FMU failed")
#: The grid of a plant response measured for the loop analysis alone (rad/s, LOW:HIGH:N): pilot
#: crossovers lie at 1-6 rad/s; below 0.2 rad/s each dwell would cost minutes of simulated time.
LOOP_OMEGA_TEXT = "0.2:30:50"


def measure_spec(spec, omega, pilot, engine):
    """The plant's frequency response measured through the FMU (:func:`cosim.bode.measure`), in a fresh plant."""
    from cosim.bode import measure

    plant = spec.open()
    try:
        return measure(plant, omega, step_s=pilot.step_s, engine=engine, pilot=pilot)
    finally:
        plant.close()


def loop_for(parameters, record, spec, engine, pilot, response=None):
    """The loop analysis of pilot ``parameters`` (:func:`cosim.loop.analyse_loop`): on the plant
    data ``record`` when there is one, else on the response measured through the FMU
    (``response`` when the margins measured it already, else measured here on
    :data:`LOOP_OMEGA_TEXT`). Returns ``(analysis or None, summary)``; a measurement that fails
    leaves a summary that says why (one notice), never fails the command."""
    from cosim.loop import analyse_loop

    if record is not None:
        return analyse_loop(parameters, record=record)
    if response is None or response.record is not None:
        from cosim.bode import parse_omega
        from cosim.executor import run_isolated
        from cosim.margins import PlantResponse

        try:
            m = run_isolated(f"{spec.path}: frequency response for the loop analysis", measure_spec, spec,
                             parse_omega(LOOP_OMEGA_TEXT), pilot, engine)
        except CosimError as exc:
            click.echo(f"notice: no loop analysis: {LOOP_NEEDS_MEASURED}: {exc}", err=True)
            return None, {"plant_data": None, "plant_response": None, "needs": f"{LOOP_NEEDS_MEASURED}: {exc}"}
        response = PlantResponse.from_measurement(m.omega_rad_s, m.response)
    return analyse_loop(parameters, response=response)


def plant_response(spec, plant_data, engine, pilot, measure):
    """The plant as the pilot sees it, for the margins: from ``plant_data`` (a JSON file, the
    orientation ``spec.sign`` applied on top) or, when ``measure``, measured through the FMU
    (:mod:`cosim.bode`); None otherwise (the published method needs none)."""
    import json

    from cosim.margins import PlantResponse

    if plant_data:
        try:
            record = json.loads(Path(plant_data).read_text())
            record = {**record, "sign": float(record["sign"]) * float(spec.sign)}
            return PlantResponse.from_record(record)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise CosimError(f"--plant-data {plant_data}: not a plant data file ({exc})") from None
    if not measure:
        return None
    from cosim.bode import parse_omega
    from cosim.executor import run_isolated

    m = run_isolated(f"{spec.path}: frequency response", measure_spec, spec, parse_omega("0.05:60:80"), pilot, engine)
    return PlantResponse.from_measurement(m.omega_rad_s, m.response)


def loop_line(loop):
    """One line of the loop analysis for the terminal."""
    if loop.get("needs"):
        return f"loop analysis: {loop['needs']}"
    if loop["closed_loop_poles"] is None:
        lo, hi = loop["measured_band_rad_s"]
        return (f"loop (plant measured through the FMU, {lo:.3g}-{hi:.3g} rad/s): crossover "
                f"{loop['crossover_rad_s']:.3g} rad/s, phase margin {loop['phase_margin_deg']:.3g} deg, gain margin "
                f"{loop['gain_margin_dB']:.3g} dB; closed-loop poles not known (no plant model)")
    poles = loop["closed_loop_poles"]
    slowest = min(poles, key=lambda p: p["damping_ratio"]) if poles else None
    worst = (f"; least damped closed-loop pole {slowest['natural_frequency_rad_s']:.3g} rad/s, damping "
             f"{slowest['damping_ratio']:.3g}") if slowest else ""
    return (f"loop: crossover {loop['crossover_rad_s']:.3g} rad/s, phase margin {loop['phase_margin_deg']:.3g} deg, "
            f"gain margin {loop['gain_margin_dB']:.3g} dB, closed loop "
            f"{'stable' if loop['closed_loop_stable'] else 'UNSTABLE'}{worst}")


def draw_beside(draw, *args):
    """``draw(*args)`` (a figure written to a file) in a forked child while this process writes
    the other files; returns ``join()``, which waits for it and raises the OSError it met.

    A 64-box fit's Bode figure takes about 0.4 s to draw, as long as its other files together,
    on a machine with a core to spare. Where forking is not safe (threads alive, not Linux) it
    is drawn here, before ``join`` is returned (which raises its OSError). The child ends with :func:`os._exit`: nothing of
    this process (its workers' pipes, its temporary folder, its lock) is touched there.
    """
    if not (sys.platform.startswith("linux") and threading.active_count() == 1):
        try:
            draw(*args)
        except OSError as exc:
            failed = exc

            def join():
                raise failed  # as the child's: when joined
            return join
        return lambda: None
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child; its exit status and pipe are checked below
        os.close(read)
        code = 0
        try:
            draw(*args)
        except OSError as exc:
            os.write(write, f"{exc.errno or 0}\0{exc.strerror or exc}\0{exc.filename or ''}".encode())
            code = 1
        except BaseException as exc:  # noqa: BLE001 - said in the parent as one error
            os.write(write, f"0\0{type(exc).__name__}: {exc}\0".encode())
            code = 2
        os._exit(code)  # house: allow os-exit
    os.close(write)

    def join():
        with os.fdopen(read, "rb") as f:
            said = f.read().decode(errors="replace")
        _, status = os.waitpid(pid, 0)
        if status == 0:
            return
        errno, text, filename = (said.split("\0") + ["", "", ""])[:3]
        if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 1:
            raise OSError(int(errno or 0), text, filename or None)
        raise CosimError(f"drawing {args[1] if len(args) > 1 else 'a figure'} failed: {text or status}")

    return join
