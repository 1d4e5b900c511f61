"""The study's fitted pilots flown on the nonlinear aircraft (issue 15, item 4).

Each case's two estimates (``tracking`` and ``margin``) were fitted on one axis' linear
transfer function at one trim point. Here each is flown once more, by :func:`cosim.fly.fly`,
on the nonlinear helicopter FMU through the whole manoeuvre, with the other three controls
from the case's own inverse simulation. The study gets, per estimate:

- the columns ``nonlinear_cost`` (the attitude cost J of the fit, deg^2, over the part flown),
  ``nonlinear_max_path_dev_m`` (the largest distance from the desired path, m) and
  ``nonlinear_completed`` (whether the flight stayed within the envelope to the end);
- ``fly/`` (``margin/fly/`` for the margin estimate) in the case folder: history.csv and
  fly.json of :func:`cosim.fly.write` (no per-case figure: one figure per MTE instead,
  :func:`figures`, ``fly_<mte>.png``);
- a paragraph of the report comparing the linear and nonlinear costs (:func:`report_lines`),
  written from the table's numbers.

The nonlinear FMU is built once per study (:func:`study_fmu`): ``fmus/heli_nonlinear.fmu``
when its GUID, a hash of its generated sources, is that of the current flight model, else a
fresh build in the study folder.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from cosim.csvfile import write_frame
from cosim.errors import CosimError

__all__ = ["COLUMNS", "study_fmu", "current_fmu", "fly_case", "figures", "report_lines", "FLY_DIRS"]

#: The study table's columns of this module.
COLUMNS = ("nonlinear_cost", "nonlinear_max_path_dev_m", "nonlinear_completed")
#: Where each estimate's flight is written, in the case folder.
FLY_DIRS = {"tracking": "fly", "margin": "margin/fly"}


def study_fmu(out_dir, fmu=None, aircraft=None):
    """The nonlinear FMU (FMI 2.0) the study flies: ``fmu`` (default fmus/heli_nonlinear.fmu)
    when it is the current build of the flight model of ``aircraft`` (a data file; None: the
    Lynx) (same GUID: the GUID follows the model's data, :func:`current_fmu`), else one built
    into ``out_dir``."""
    from cosim.fmubuild.nonlinear import build_nonlinear_fmu
    from cosim.heli import Helicopter

    current = current_fmu(fmu, aircraft)
    if current is not None:
        return current
    heli = Helicopter(aircraft=aircraft) if aircraft is not None else None
    return str(build_nonlinear_fmu(Path(out_dir) / "heli_nonlinear.fmu", heli=heli))


def current_fmu(fmu=None, aircraft=None):
    """``fmu`` (default fmus/heli_nonlinear.fmu, as a str) if it is the current build of the
    flight model of ``aircraft`` (its GUID is that of the sources generated now), else None."""
    import fmpy

    from cosim.fly import DEFAULT_FMU
    from cosim.fmubuild.nonlinear import current_guid
    from cosim.heli import Helicopter

    heli = Helicopter(aircraft=aircraft) if aircraft is not None else None
    path = Path(fmu or DEFAULT_FMU)
    want = current_guid(heli=heli)
    if path.is_file():
        try:
            if fmpy.read_model_description(str(path)).guid == want:
                return str(path)
        except Exception:  # noqa: BLE001 - an unreadable FMU is rebuilt, as a stale one is
            pass
    return None


def fly_case(flown, estimates, case_dir, fmu, pilot, engine="auto"):
    """Fly every estimate of a case on the nonlinear FMU; ``{method: columns}``.

    Parameters
    ----------
    flown : cosim.inverse.InverseResult
        The case's inverse simulation (the reference and the other controls).
    estimates : dict
        Method -> fitted parameters (``Kp``, ``TL``, ``TI``).
    case_dir : path
        The case folder; each flight goes to its :data:`FLY_DIRS` folder.
    fmu : path
        The nonlinear FMU (:func:`study_fmu`).
    pilot : cosim.settings.PilotSettings
        The fixed pilot settings of the study.
    engine : {"auto", "compiled", "fmpy"}
        The fly loop (:func:`cosim.fly.fly`).
    """
    from cosim import fly

    out = {}
    for method, p in estimates.items():
        folder = Path(case_dir) / FLY_DIRS[method]
        folder.mkdir(parents=True, exist_ok=True)
        try:
            res = fly.fly(flown.name, flown.level, p["Kp"], p["TL"], p["TI"], tau_s=pilot.tau_s, TN_s=pilot.TN_s,
                          step_s=pilot.step_s, fmu_path=fmu, flown=flown, engine=engine)
        except CosimError as exc:  # a flight that cannot start is recorded, the study goes on
            (folder / "fly.json").write_text(json.dumps({"error": str(exc)}) + "\n")
            out[method] = {"nonlinear_cost": math.nan, "nonlinear_max_path_dev_m": math.nan,
                           "nonlinear_completed": False}
            continue
        write_frame(res.frame(), folder / "history.csv")
        s = res.summary()
        (folder / "fly.json").write_text(json.dumps(s, indent=2) + "\n")
        out[method] = {"nonlinear_cost": s["cost"], "nonlinear_max_path_dev_m": s["max_path_deviation_m"],
                       "nonlinear_completed": bool(s["completed"])}
    return out


def _history(case_dir, method):
    import pandas as pd

    path = Path(case_dir) / FLY_DIRS[method] / "history.csv"
    if not path.is_file():
        return None
    h = pd.read_csv(path, usecols=["time", "reference", "response", "path_deviation"])
    return h.iloc[::max(1, len(h) // 1500)]  # a figure's width holds no more points


def figures(out_dir, records):
    """fly_<mte>.png per MTE: each level's attitude on the nonlinear aircraft against its
    reference, and the distance from the desired path, for both estimates; the names written."""
    from cosim.axes import AXES
    from cosim.figlayout import layout
    from cosim.figures import log_axes, save_png, subplots

    out = Path(out_dir)
    names = []
    for mte in dict.fromkeys(r.mte for r in records):
        cases = sorted((r for r in records if r.mte == mte and r.ok), key=lambda r: r.level)
        flights = [(r, m, _history(out / r.name, m)) for r in cases for m in FLY_DIRS]
        flights = [f for f in flights if f[2] is not None]
        if not flights:
            continue
        fig, (a1, a2) = subplots(2, 1, figsize=(10, 7))
        for r, method, h in flights:
            color, style = f"C{r.level - 1}", "-" if method == "tracking" else "--"
            if method == "tracking":
                a1.plot(h.time, h.reference, ":", color=color, lw=1, label=f"level {r.level} reference")
            a1.plot(h.time, h.response, style, color=color, label=f"level {r.level}, {method} pilot")
            a2.plot(h.time, h.path_deviation, style, color=color, label=f"level {r.level}, {method} pilot")
        axis = cases[0].row.get("axis", "")
        state = AXES[axis].state if axis in AXES else "attitude"
        a1.set_title(f"{mte}: the fitted pilots on the nonlinear aircraft (solid tracking, dashed margin)")
        a1.set_xlabel("time (s)")
        a1.set_ylabel(f"{state} change (deg)")
        # beside the axes ("best" would search every point, and the curves fill the axes)
        a1.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="x-small")
        a2.set_xlabel("time (s)")
        a2.set_ylabel("distance from the desired path (m)")
        a2.set_yscale("symlog", linthresh=1.0)
        log_axes(a2)
        a2.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="x-small")
        layout(fig)  # tight_layout's margins, from text metrics (cosim.figlayout)
        name = f"fly_{mte}.png"
        save_png(fig, out / name)
        names.append(name)
    return names


def report_lines(table):
    """The report's paragraph comparing each estimate's linear and nonlinear cost (markdown
    lines; empty when the table has no nonlinear flights)."""
    if "nonlinear_cost" not in table:
        return []
    rows = table[table.status.isin(["ok", "infeasible"]) & table.nonlinear_cost.notna()]
    if not len(rows):
        return []
    ratio = rows.nonlinear_cost.astype(float) / rows.cost.astype(float)
    done = rows.nonlinear_completed.astype(bool)
    lines = [f"Each fitted pilot was flown on the nonlinear aircraft (fmus/heli_nonlinear.fmu) through the "
             f"whole manoeuvre, the other three controls from the inverse simulation: {int(done.sum())} of "
             f"{len(rows)} flights stayed within the flight envelope to the end (a flight that left it is "
             "scored over the part flown)."]
    for method in ("tracking", "margin"):
        sel = (rows.method == method) & done
        if sel.any():
            r = ratio[sel]
            dev = rows.nonlinear_max_path_dev_m[sel].astype(float)
            worst = rows.loc[dev.idxmax()]
            lines.append(f"{method} estimate: the nonlinear cost is {np.median(r):.2g} times the linear cost in the "
                         f"median ({r.min():.2g} to {r.max():.2g}), higher in {int((r > 1).sum())} of {int(sel.sum())} "
                         f"completed flights; the largest path deviation is {dev.max():.3g} m ({worst.mte} "
                         f"L{int(worst.level)}).")
    for r in rows[~done].itertuples():
        lines.append(f"{r.mte} L{r.level} {r.method}: left the envelope (cost {r.nonlinear_cost:.3g} over the part flown,"
                     f" path deviation {r.nonlinear_max_path_dev_m:.3g} m).")
    both = rows[done].pivot_table(index=["mte", "level"], columns="method", values="nonlinear_cost")
    if {"tracking", "margin"} <= set(both.columns):
        both = both.dropna()
        better = int((both.margin < both.tracking).sum())
        lines.append(f"On the nonlinear aircraft the margin estimate tracks better than the tracking estimate in "
                     f"{better} of {len(both)} cases where both completed.")
    return lines
