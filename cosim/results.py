"""Result folders: fit.json, history.csv and comparison.png (design section 8).

Every file is written to a temporary name and renamed into place, so an interrupted run
never leaves a half-written file behind.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from cosim.columns import FIT_FILES, SIMULATE_FILES, columns_entry
from cosim.csvfile import write_frame
from cosim.figlayout import layout
from cosim.figures import figure, release, save_png, thin
from cosim.units import DEG_PER_RAD

__all__ = ["write_fit", "write_simulation", "write_history", "plot_comparison", "summary_table", "atomic_write_text",
           "COLUMNS"]


def atomic_write_text(path, text):
    """Write ``text`` to ``path`` through a temporary file and an atomic rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


#: fit.json's ``columns``: every column of history.csv and boxes.jsonl and every key of fit.json,
#: with its unit (:mod:`cosim.columns`).
COLUMNS = columns_entry(FIT_FILES)


def write_history(history, path, measured=None):
    """history.csv: time (s), reference, response, pilot_output (deg), and ``measured`` (deg,
    interpolated onto the grid) when a measured response is given."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    frame = history.to_frame()
    if measured is not None:
        frame["measured"] = measured.sample(history.time_s) * DEG_PER_RAD
    write_frame(frame, tmp, "%.10g")  # pandas' bytes, without its per-value formatting
    os.replace(tmp, path)


def plot_comparison(history, path, title="", measured=None, control=""):
    """comparison.png: reference against response (and the measured response), and the pilot's
    control demand (``control`` names it), in degrees."""
    frame = history.to_frame()
    # columns by position: a plant whose output is not an angle names them with its unit
    time, reference, response, pilot = (frame[c] for c in frame.columns[:4])
    unit = getattr(history, "output_unit", "")
    fig, (ax1, ax2) = figure("comparison")
    ax1.plot(*thin(time, reference), "k--", label="reference (command)")
    if measured is not None:
        ax1.plot(*thin(time, measured.sample(history.time_s) * DEG_PER_RAD), "C2", lw=0.8, label="measured")
    ax1.plot(*thin(time, response), "C0", label="response (fitted pilot)" if measured is not None else "response")
    ax1.set_ylabel(f"output ({unit})" if unit else "attitude change (deg)")
    ax1.legend(loc="best")
    ax1.grid(True, alpha=0.3)
    if title:
        ax1.set_title(title)
    ax2.plot(*thin(time, pilot), "C1")
    unit_in = "FMU input unit" if unit else "deg"
    ax2.set_ylabel(f"pilot demand on {control} ({unit_in})" if control else f"pilot control demand ({unit_in})")
    ax2.set_xlabel("time (s)")
    ax2.grid(True, alpha=0.3)
    layout(fig)  # tight_layout's margins, from text metrics (cosim.figlayout)
    save_png(fig, path)
    release(fig)  # for the next figure of its kind in this process


def write_fit(result, out_dir, fmu, reference_name, extra=None, measured=None, control=""):
    """Write fit.json, history.csv and comparison.png of a :class:`cosim.fit.FitResult`
    (``measured``: the measured response of an identification, drawn and written too)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = result.to_json()
    data["fmu"] = str(fmu)
    data["reference"] = str(reference_name)
    if extra:
        data.update(extra)
    data["columns"] = COLUMNS
    write_history(result.history, out / "history.csv", measured=measured)
    p = result.parameters
    free = [n for n in ("tau", "TN") if n in result.free]
    more = "".join(f", {n} = {p[n]:.3f} s" for n in free)
    plot_comparison(
        result.history,
        out / "comparison.png",
        title=f"Kp = {p['Kp']:.4f}, TL = {p['TL']:.3f} s, TI = {p['TI']:.3f} s{more}, J = {result.cost:.4g} deg^2",
        measured=measured, control=control,
    )
    # fit.json last: its presence marks a finished result
    atomic_write_text(out / "fit.json", json.dumps(_json_safe(data), indent=2) + "\n")
    return out


def write_simulation(history, out_dir, parameters, cost, vaf, fmu, reference_name, loop, analysis=None, control=""):
    """`cosim simulate`'s folder: simulate.json (the pilot, cost, VAF, the loop analysis and the
    columns), history.csv, comparison.png and, with an ``analysis``
    (:func:`cosim.loop.analyse_loop`), bode.png; returns the names written after simulate.json."""
    from cosim import crossover

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_history(history, out / "history.csv")
    p = parameters
    plot_comparison(history, out / "comparison.png", control=control,
                    title=f"Kp = {p['Kp']:g}, TL = {p['TL']:g} s, TI = {p['TI']:g} s, J = {cost:.4g} deg^2")
    written = ["history.csv", "comparison.png"]
    if analysis is not None:
        crossover.plot_bode(analysis, out / "bode.png", title="pilot x plant:")
        written.append("bode.png")
    data = {"parameters": dict(parameters), "cost": cost, "vaf": vaf, "fmu": str(fmu), "reference": str(reference_name),
            "control": control, "loop": loop, "columns": columns_entry(SIMULATE_FILES)}
    atomic_write_text(out / "simulate.json", json.dumps(_json_safe(data), indent=2) + "\n")
    return written


def _quality_rows(result):
    """The summary's loop-quality lines (issue 12), when the fit knew the plant's response."""
    rows = []
    if result.constraints:
        c = result.constraints
        text = f"PM >= {c['min_phase_margin_deg']:g} deg" + (
            f", GM >= {c['min_gain_margin_dB']:g} dB" if c.get("min_gain_margin_dB") is not None else "")
        rows.append(("constraints", text + ("" if result.feasible else " (infeasible)"), ""))
    if result.margins:
        m = result.margins
        pm, gm = m.get("phase_margin_deg"), m.get("gain_margin_dB")
        rows.append(("phase margin", "none" if pm is None or pm != pm else f"{pm:.1f}", "deg"))
        rows.append(("gain margin", "none" if gm is None or gm != gm else f"{gm:.1f}", "dB"))
        rows.append(("loop quality", f"{result.loop_quality} ({m['plant_response']})", ""))
    return rows


def summary_table(result):
    """A small plain-text table of a fit result for the terminal."""
    p = result.parameters
    sd = result.uncertainty or {}

    def pm(name):
        return "" if sd.get(name) is None else f" +- {sd[name]:.2g}"

    free = getattr(result, "free", ["Kp", "TL", "TI"])

    def row(name, unit, digits):
        label = name if name in free else f"{name} (fixed)"
        return (label, f"{p[name]:.{digits}f}{pm(name)}", unit)

    rows = [
        row("Kp", "-", 4), row("TL", "s", 4), row("TI", "s", 4), row("tau", "s", 3), row("TN", "s", 3),
        ("cost J", f"{result.cost:.5g}", "deg^2"),
        ("VAF", f"{result.vaf:.2f}", "%"),
        ("active bounds", ", ".join(result.active_bounds) or "none", ""),
        ("boxes ok", f"{sum(b['success'] for b in result.boxes)}/{result.boxes_total or len(result.boxes)}"
                     + ("" if result.complete else " (incomplete)"), ""),
        ("simulations", str(result.simulations), ""),
        *_quality_rows(result),
        ("wall time", f"{result.wall_time_s:.1f}", "s"),
    ]
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{name:<{width}}  {value} {unit}".rstrip() for name, value, unit in rows)
