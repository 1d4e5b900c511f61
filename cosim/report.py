"""The study's table, figures and report (report.md and report.html), from data.

The report takes the study table (a pandas DataFrame, one row per case) and the cases as
records (:class:`cosim.cases.CaseRecord`: the row, the fitted closed loop's history, the
case's figures) and writes files; it reads nothing back from the case folders, and it
imports neither the study nor the cases module (the last stage of the pipeline).
"""

from __future__ import annotations

import html
import math
import platform
from importlib import metadata
from pathlib import Path

from cosim.report_inputs import (RIPPLE_TEXT, SENSITIVITY_FIELDS, SENSITIVITY_TEXT, path_setting, ripple_lines,
                                 sensitivity_markdown, trim_setting)
from cosim.report_inputs import format_cell as _fmt
from cosim.results import atomic_write_text

__all__ = ["markdown_table", "write_report", "finished_rows", "method_column", "trends", "published_trends", "two_estimates",
           "software_versions", "sensitivity_markdown", "ripple_lines"]

_SHOW = [("mte", "MTE", "{}"), ("level", "level", "{:.0f}"), ("axis", "axis", "{}"), ("method", "method", "{}"),
         ("trim_choice", "trim", "{}"), ("trim_speed_kt", "trim speed (kt)", "{:.1f}"),
         ("duration_s", "duration (s)", "{:.2f}"),
         ("cost", "cost J (deg^2)", "{:.4g}"), ("Kp", "Kp", "{:.4f}"), ("TL", "TL (s)", "{:.3f}"),
         ("TI", "TI (s)", "{:.3f}"), ("active_bounds", "active bounds", "{}"), ("vaf", "VAF (%)", "{:.1f}"),
         ("crossover_rad_s", "omega_c (rad/s)", "{:.2f}"), ("phase_margin_deg", "PM (deg)", "{:.1f}"),
         ("gain_margin_dB", "GM (dB)", "{:.1f}"), ("loop_quality", "loop quality", "{}"),
         ("closed_loop_max_real_1_per_s", "max Re(closed-loop pole) (1/s)", "{:+.3f}"),
         ("ripple_deg", "command ripple (deg)", "{:.3f}"), ("simulations", "simulations", "{:.0f}"),
         ("wall_s", "wall (s)", "{:.1f}"), ("status", "status", "{}")]


def _rows(table):
    return [[_fmt(r[col], fmt) for col, _, fmt in _SHOW] for _, r in table.iterrows()]


def markdown_table(table):
    """The study table as a markdown table (one row per case, units in the headers)."""
    head = [h for _, h, _ in _SHOW]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row) + " |" for row in _rows(table)]
    return "\n".join(lines)


def method_column(table):
    """The table's ``method`` column (``tracking`` for a table without one)."""
    return table["method"] if "method" in table else "tracking"


def finished_rows(table):
    """The rows with a result: ``ok``, and ``infeasible`` margin rows (their best reachable pilot)."""
    return table[table.status.isin(["ok", "infeasible"])]


def trends(table, method="tracking"):
    """One sentence per MTE: how cost, Kp, TL and TI move from the lowest to the highest level
    (for one estimate, ``method``)."""
    lines = []
    ok = finished_rows(table)
    ok = ok[method_column(ok) == method]
    for mte, group in ok.groupby("mte", sort=False):
        g = group.sort_values("level")
        if len(g) < 2:
            continue
        first, last = g.iloc[0], g.iloc[-1]
        parts = []
        for col, unit in (("cost", " deg^2"), ("Kp", ""), ("TL", " s"), ("TI", " s")):
            a, b = float(first[col]), float(last[col])
            bound = _on_bound(g, col)
            if bound is not None:
                side, value, levels = bound
                where = "at every level" if len(levels) == len(g) else "at " + ", ".join(f"L{v:.0f}" for v in levels)
                parts.append(f"{col} sits on its {side} bound ({value:.4g}{unit}) {where}, so it is bound-limited, "
                             f"not a finding")
                continue
            # an end that sits on a bound is the bounds' value, not the data's: said where it is
            at_a, at_b = _bound_side(first, col), _bound_side(last, col)
            if b > a * (1 + 1e-3) or b < a * (1 - 1e-3):
                word = "rises" if b > a else "falls"
                parts.append(f"{col} {word} from {a:.4g}{unit} (L{first.level:.0f}{at_a}) to {b:.4g}{unit} "
                             f"(L{last.level:.0f}{at_b})")
            elif at_a or at_b:
                where = ", ".join(f"L{r.level:.0f}" for r in (first, last) if _bound_side(r, col))
                parts.append(f"{col} stays at {a:.4g}{unit}, its {(at_a or at_b).split()[-2]} bound at {where}: "
                             f"bound-limited there, not a finding")
            else:
                parts.append(f"{col} stays at {a:.4g}{unit}")
        lines.append(f"- {mte}: " + "; ".join(parts) + ".")
    return lines


def published_trends(table, method):
    """Which of the published trends (cost falls, gain rises, lead falls from level 1 to 3; lag
    at its lower bound) the estimate ``method`` reproduces, one line each."""
    ok = finished_rows(table)
    ok = ok[method_column(ok) == method]
    checks = [("cost falls", "cost", lambda a, b: b < a), ("gain rises", "Kp", lambda a, b: b > a),
              ("lead falls", "TL", lambda a, b: b < a)]
    lines = []
    groups = [(m, g.sort_values("level")) for m, g in ok.groupby("mte", sort=False) if len(g) >= 2]
    for text, col, holds in checks:
        yes = [m for m, g in groups if holds(float(g.iloc[0][col]), float(g.iloc[-1][col]))]
        lines.append(f"- {text} from level 1 to 3: {len(yes)} of {len(groups)} MTEs ({', '.join(yes) or 'none'}).")
    low = ok[ok.active_bounds.astype(str).str.contains("TI=low")]
    lines.append(f"- lag at its lower bound: {len(low)} of {len(ok)} cases.")
    return lines


def two_estimates(table):
    """The report's comparison of the two estimates, case by case: cost paid, parameters
    moved, loop quality, and the cases whose margins cannot be met."""
    if "method" not in table or not (table.method == "margin").any():
        return []
    lines = []
    done = finished_rows(table)
    for (mte, level), g in done.groupby(["mte", "level"], sort=False):
        t, m = g[g.method == "tracking"], g[g.method == "margin"]
        if not len(t) or not len(m):
            continue
        t, m = t.iloc[0], m.iloc[0]
        moved = [f"{c} {float(t[c]):.3g} -> {float(m[c]):.3g}" for c in ("Kp", "TL", "TI")
                 if abs(float(m[c]) - float(t[c])) > 1e-3 * max(abs(float(t[c])), 1e-9)]
        text = (f"- {mte} L{level:.0f}: cost {float(t.cost):.4g} -> {float(m.cost):.4g} deg^2 "
                f"(x{float(m.cost) / float(t.cost):.2f}); {', '.join(moved) or 'no parameter moves'}; "
                f"loop {t.loop_quality} -> {m.loop_quality} (PM {float(t.phase_margin_deg):.1f} -> "
                f"{float(m.phase_margin_deg):.1f} deg)")
        if m.status == "infeasible":
            text += f"; **infeasible**: {infeasible_text(m)}"
        lines.append(text + ".")
    return lines


def infeasible_text(row):
    """Why a ``margin`` row is infeasible and what is reachable, in one clause."""
    worst = row.get("best_reachable_max_real_1_per_s", math.nan)
    pm, gm = float(row.best_reachable_phase_margin_deg), float(row.best_reachable_gain_margin_dB)
    if worst is not None and math.isfinite(float(worst)) and float(worst) >= 0.0:
        return (f"no pilot within the bounds keeps both the margins and a stable pilot loop; the pilot shown "
                f"(phase margin {pm:.1f} deg, gain margin {gm:.1f} dB) is the least unstable one that keeps the "
                f"margins, its pilot loop's rightmost pole at a real part of {float(worst):+.3f} 1/s")
    return (f"no pilot within the bounds keeps the margins, the best reachable phase margin is {pm:.1f} deg "
            f"(gain margin {gm:.1f} dB), the pilot shown is that one")


EXPLAIN = [
    "Every case is estimated twice. The **tracking** estimate is the published method: the pilot whose "
    "closed loop follows the command best, whatever its stability margins. Tracking error alone rewards "
    "a pilot at the edge of stability (high gain and lead until the phase margin is nearly gone), which "
    "no real pilot flies like. The **margin** estimate asks the same question among the pilots whose loop "
    "keeps a phase margin and a gain margin at least as large as the thresholds below, the margins "
    "computed from the plant's frequency response with the pilot's delay exact, and whose pilot loop is "
    "stable (its closed-loop poles in the left half plane: with an unstable plant, margins alone do not "
    "make a loop stable). It pays some tracking "
    "cost for a loop a pilot could actually fly. `loop_quality` says how good a pilot each estimate is: "
    "adequate (margins at or above the thresholds and a stable pilot loop), marginal (stable, below the "
    "thresholds) or unstable. Slow unstable poles that the attitude loop cannot move or stabilise are "
    "listed apart and do not count against the pilot: the hover phugoid in roll and yaw, and in sideways "
    "flight the lateral pair whose root locus runs from the plant's unstable pole to its right-half-plane "
    "zero pair, so that no roll gain takes it to the left half plane (the pilot holds those modes with "
    "his position loop, which the single-axis model leaves out).",
]
def _bound_side(row, col):
    """``", on its upper bound"`` (or lower) when the row's active bounds hold ``col``, else ``""``."""
    active = str(getattr(row, "active_bounds", "") or "").split()
    for key, side in (("high", "upper"), ("low", "lower")):
        if f"{col}={key}" in active:
            return f", on its {side} bound"
    return ""


def _on_bound(group, col):
    """``(side, value, levels)`` when ``col`` lies on the same bound at more than one level of
    ``group`` (from the rows' active bounds), else None."""
    if "active_bounds" not in group:
        return None
    # the three columns alone: itertuples would box every column of the wide table per row
    rows = list(zip(group["active_bounds"], group[col], group["level"]))
    for key, side in (("high", "upper"), ("low", "lower")):
        on = [(value, level) for bounds, value, level in rows if f"{col}={key}" in str(bounds or "").split()]
        if len(on) >= 2 and len(on) >= len(group) - 1:
            return side, float(on[0][0]), [level for _, level in on]
    return None


LEVEL_CONVENTION = ("level: the source's aggression level of the task (1 = the most aggressive, 3 = the gentlest "
                    "preset), not ADS-33's handling-qualities Levels (where Level 1 is the best rating)")




def stability_notes(table):
    """What the closed-loop poles say, for the loops that are not stable."""
    ok = table[table.status == "ok"]
    if "method" in ok:
        ok = ok[ok.method == "tracking"]
    if "closed_loop_stable" not in ok or not len(ok):
        return []
    bad = ok[~ok.closed_loop_stable.astype(bool)]
    if not len(bad):
        return ["- Every fitted loop is stable (all closed-loop poles in the left half plane)."]
    lines = [f"- {r.mte} L{r.level:.0f}: unstable closed-loop poles {r.closed_loop_unstable_poles} (1/s), "
             f"doubling time {math.log(2) / r.closed_loop_max_real_1_per_s:.1f} s" for r in bad.itertuples()]
    lines.append("- A pole near 0.4 rad/s is the phugoid family of the open-loop plant that a single-axis "
                 "pilot cannot move far (the pedals least of all); a pole near the crossover frequency is "
                 "the pilot loop itself, unstable when the phase margin is negative. The tracking cost, "
                 "integrated over the manoeuvre only, does not see a slow divergence.")
    return lines


def software_versions():
    out = {"python": platform.python_version()}
    for pkg in ("cosim", "fmpy", "numpy", "scipy", "pandas", "pymoca", "casadi", "numba", "pythonfmu"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def write_report(out_dir, table, records, figures, options, incomplete=False, sensitivity=None):
    """report.md and report.html: settings, table, trends, figures, per-case plots.

    ``records`` are the cases (:class:`cosim.cases.CaseRecord`) in study order, ``figures``
    the study figures' names (:func:`study_figures`), ``options`` the study's
    :class:`cosim.study.StudyOptions` as a dict (:func:`dataclasses.asdict`: ``pilot`` with
    tau_s, TN_s, step_s, ``bounds`` with Kp, TL, TI as ``(low, high)``, ``splits``, ``trim``,
    ``path_smoothing_s``), ``sensitivity`` the trim sensitivity table when the study made one
    (:func:`cosim.cases.sensitivity_table`). Returns the paths of the two files.
    """
    from cosim.fit.bounds import box_count

    out = Path(out_dir)
    p, b = options["pilot"], options["bounds"]
    versions = software_versions()
    settings = [
        f"pilot delay tau = {p['tau_s']:g} s and neuromuscular lag TN = {p['TN_s']:g} s (fixed)",
        f"communication step h = {p['step_s']:g} s",
        f"bounds Kp {b['Kp'][0]:g}-{b['Kp'][1]:g}, TL {b['TL'][0]:g}-{b['TL'][1]:g} s, "
        f"TI {b['TI'][0]:g}-{b['TI'][1]:g} s, {options['splits']}^3 = {box_count(options['splits'])} SLSQP boxes",
        trim_setting(options.get("trim", "top")),
        path_setting(float(options.get("path_smoothing_s", 0.0) or 0.0)),
        *([f"flight model: aircraft data file {options['aircraft']}"] if options.get("aircraft") else []),
        LEVEL_CONVENTION,
        "software: " + ", ".join(f"{k} {v}" for k, v in versions.items()),
    ]
    failed = table[~table.status.isin(["ok", "infeasible"])]
    md = ["# cosim study report", ""]
    if incomplete:
        md += ["**Incomplete: the study stopped at its time limit; the table holds what finished.**", ""]
    md += ["## Settings", ""] + [f"- {s}" for s in settings] + ["", "## Results", "", markdown_table(table), ""]
    if len(failed):
        md += ["Failed cases:", ""] + [f"- {r.mte} L{r.level}: {r.error}" for r in failed.itertuples()] + [""]
    md += ["## Two estimates: tracking only, and with stability margins", ""] + EXPLAIN + [""]
    if "min_phase_margin_deg" in options:
        md += [f"Thresholds of the margin estimate: phase margin >= {options['min_phase_margin_deg']:g} deg, "
               f"gain margin >= {options['min_gain_margin_dB']:g} dB, and a stable pilot loop. The defaults, 30 deg "
               f"and 6 dB, are the thresholds of `adequate`: MIL-F-9490D asks 6 dB and 45 deg of automatic "
               f"flight-control loops, the textbook rule (Ogata) is 30-60 deg and over 6 dB, and McRuer's "
               f"crossover model with this pilot's delay and lag gives 33-61 deg at 2-4 rad/s crossovers; a pilot "
               f"in an aggressive task takes the lower end (sources in cosim/margins.py).", ""]
    md += two_estimates(table) + [""]
    md += ["## Trends from level 1 (most aggressive) to level 3", ""]
    for method in ("tracking", "margin"):
        md += [f"{method} estimate:", ""] + trends(table, method) + [""]
        md += [f"Published trends, {method} estimate:", ""] + published_trends(table, method) + [""]
    ripple = ripple_lines(table)
    if ripple:
        md += ["## Command ripple: the zero dynamics of flying the path exactly", "", RIPPLE_TEXT, ""] + ripple + [""]
    if sensitivity is not None:
        md += ["## Sensitivity to the trim point", "", SENSITIVITY_TEXT, "", sensitivity_markdown(sensitivity), ""]
    stability = stability_notes(table)
    if stability:
        md += ["## Closed-loop stability of the fitted single-axis loops", ""] + stability + [""]
    from cosim.fly_study import report_lines

    nonlinear = report_lines(table)
    if nonlinear:
        md += ["## The fitted pilots on the nonlinear aircraft", ""] + nonlinear + [""]
    md += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    md += ["## Cases", ""]
    for r in records:
        if r.figures:
            md += [f"### {r.mte} level {r.level}", ""] + [f"![{Path(f).stem}]({f})" for f in r.figures] + [""]
    atomic_write_text(out / "report.md", "\n".join(md) + "\n")

    esc = html.escape
    rows = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>" for row in _rows(table))
    head = "".join(f"<th>{esc(h)}</th>" for _, h, _ in _SHOW)
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>cosim study report</title>",
             "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:collapse;"
             "font-size:13px}td,th{border:1px solid #999;padding:3px 6px;text-align:right}img{max-width:100%}</style>",
             "</head><body><h1>cosim study report</h1>"]
    if incomplete:
        parts.append("<p><b>Incomplete: the study stopped at its time limit; the table holds what finished.</b></p>")
    parts.append("<h2>Settings</h2><ul>" + "".join(f"<li>{esc(s)}</li>" for s in settings) + "</ul>")
    parts.append(f"<h2>Results</h2><table><tr>{head}</tr>{rows}</table>")
    if len(failed):
        parts.append("<p>Failed cases:</p><ul>" + "".join(f"<li>{esc(r.mte)} L{r.level}: {esc(str(r.error))}</li>"
                                                        for r in failed.itertuples()) + "</ul>")
    parts.append("<h2>Two estimates: tracking only, and with stability margins</h2>"
                 + "".join(f"<p>{esc(t)}</p>" for t in EXPLAIN)
                 + "<ul>" + "".join(f"<li>{esc(t[2:])}</li>" for t in two_estimates(table)) + "</ul>")
    for method in ("tracking", "margin"):
        parts.append(f"<h2>Trends from level 1 to level 3, {method} estimate</h2><ul>"
                     + "".join(f"<li>{esc(t[2:])}</li>" for t in trends(table, method) + published_trends(table, method))
                     + "</ul>")
    if ripple:
        parts.append("<h2>Command ripple: the zero dynamics of flying the path exactly</h2>"
                     f"<p>{esc(RIPPLE_TEXT)}</p><ul>" + "".join(f"<li>{esc(t[2:])}</li>" for t in ripple) + "</ul>")
    if sensitivity is not None:
        srows = "".join("<tr>" + "".join(f"<td>{esc(_fmt(r[c], f))}</td>" for c, _, f in SENSITIVITY_FIELDS) + "</tr>"
                        for _, r in sensitivity.iterrows())
        parts.append(f"<h2>Sensitivity to the trim point</h2><p>{esc(SENSITIVITY_TEXT)}</p><table><tr>"
                     + "".join(f"<th>{esc(h)}</th>" for _, h, _ in SENSITIVITY_FIELDS) + f"</tr>{srows}</table>")
    if stability:
        parts.append("<h2>Closed-loop stability of the fitted single-axis loops</h2><ul>"
                     + "".join(f"<li>{esc(t[2:])}</li>" for t in stability) + "</ul>")
    if nonlinear:
        parts.append("<h2>The fitted pilots on the nonlinear aircraft</h2>" + "".join(f"<p>{esc(t)}</p>" for t in nonlinear))
    parts.append("<h2>Figures</h2>" + "".join(f"<p><img src='{esc(f)}'></p>" for f in figures))
    parts.append("<h2>Cases</h2>")
    for r in records:
        if r.figures:
            parts.append(f"<h3>{esc(r.mte)} level {r.level}</h3>" + "".join(f"<img src='{esc(f)}'>" for f in r.figures))
    parts.append("</body></html>")
    atomic_write_text(out / "report.html", "\n".join(parts) + "\n")
    return out / "report.md", out / "report.html"
