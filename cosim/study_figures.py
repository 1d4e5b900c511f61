"""The study folder's figures: per MTE its command and its flights on the nonlinear aircraft,
and the estimates against level (:func:`draw_figures` draws them all, on every core).

The report (:mod:`cosim.report`) shows them by name; the case figures are each case's own
(:mod:`cosim.results`, :mod:`cosim.crossover`, :mod:`cosim.landscape`).
"""

from __future__ import annotations

from pathlib import Path

from cosim.report import finished_rows, method_column

__all__ = ["study_figures", "command_figure", "mte_figures", "parameters_figure", "draw_figures"]


def study_figures(out_dir, table, records):
    """commands_<mte>.png (the levels' commands, :func:`command_figure`) and parameters.png
    (:func:`parameters_figure`) in ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Where the figures go.
    table : pandas.DataFrame
        The study table.
    records : sequence of cosim.cases.CaseRecord
        The cases in study order; a case's command is the reference of its history.

    Returns
    -------
    list of str
        The names of the figures written.
    """
    names = [name for mte in dict.fromkeys(r.mte for r in records)
             for name in command_figure(out_dir, mte, [r for r in records if r.mte == mte])]
    return names + parameters_figure(out_dir, table, records)


def command_figure(out_dir, mte, records):
    """commands_<mte>.png in ``out_dir``: the attitude command of each level of MTE ``mte`` (the
    reference of each of ``records``' histories, rad, drawn in deg); the names written (none
    when no record has a history)."""
    from cosim.figlayout import layout
    from cosim.figures import save_png, subplots
    from cosim.mte import axis_of

    fig, ax = subplots(figsize=(8, 4), dpi=100)
    drawn = False
    for r in sorted((r for r in records if r.mte == mte), key=lambda r: r.level):
        if r.history is not None:
            h = r.history.to_frame()
            ax.plot(h.time, h.reference, label=f"level {r.level}")
            drawn = True
    if not drawn:
        return []
    ax.set_title(f"{mte}: {axis_of(mte)} attitude command (inverse simulation)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("attitude change (deg)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    layout(fig, font_heights=True)  # tight_layout's margins, from text metrics (cosim.figlayout)
    name = f"commands_{mte}.png"
    save_png(fig, Path(out_dir) / name)
    return [name]


def mte_figures(out_dir, records):
    """``(commands, flights)``: the names of one MTE's figures in ``out_dir``, its command
    (:func:`command_figure`) and its flights on the nonlinear aircraft
    (:func:`cosim.fly_study.figures`); ``records`` are that MTE's cases."""
    from cosim.fly_study import figures

    mte = records[0].mte if records else None
    return (command_figure(out_dir, mte, records) if mte else []), figures(out_dir, records)


def parameters_figure(out_dir, table, records):
    """parameters.png in ``out_dir``: both estimates of every finished case against its level;
    the names written (none without a finished case)."""
    from cosim.figlayout import layout
    from cosim.figures import log_axes, save_png, subplots

    out = Path(out_dir)
    names = []
    ok = finished_rows(table)
    if len(ok):
        fig, axes = subplots(1, 4, figsize=(14, 3.8), dpi=100)
        for col, ax, label in zip(("Kp", "TL", "TI", "cost"), axes, ("Kp (-)", "TL (s)", "TI (s)", "cost J (deg^2)")):
            for i, (mte, group) in enumerate(ok.groupby("mte", sort=False)):
                for method, style in (("tracking", "o-"), ("margin", "s--")):
                    g = group[method_column(group) == method].sort_values("level")
                    if len(g):
                        ax.plot(g.level, g[col].astype(float), style, color=f"C{i}", label=f"{mte} ({method})")
            ax.set_xlabel("level")
            ax.set_xticks(list(dict.fromkeys(r.level for r in records)))
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=6)
        axes[3].set_yscale("log")
        log_axes(axes[3])
        fig.suptitle("solid: tracking-only estimate (published method); dashed: margin-constrained estimate", fontsize=9)
        layout(fig, font_heights=True)  # tight_layout's margins, from text metrics (cosim.figlayout)
        save_png(fig, out / "parameters.png")
        names.append("parameters.png")
    return names


def draw_figures(out_dir, table, records, workers=1, drawn=None):
    """Every figure of the study folder: per MTE its command and its flights on the nonlinear
    aircraft (:func:`mte_figures`), and parameters.png (:func:`parameters_figure`), as jobs on
    ``workers`` processes (1: here, one after the other); the names written, in the order of
    :func:`study_figures` then the flights'.

    Drawing is most of the time the study spends after its last case; the figures are
    independent of each other, so they are drawn at once on every core. ``drawn`` maps an MTE
    to a callable giving its :func:`mte_figures` drawn already (the study draws them as soon
    as the MTE's cases are done, while its last cases run); a callable that gives None
    (not drawn yet, or drawing failed there) has them drawn here, with the rest.
    """
    from cosim.errors import CosimError
    from cosim.executor import OK, run_jobs

    drawn = drawn or {}
    mtes = list(dict.fromkeys(r.mte for r in records))
    names = {}
    # what the drawer has done already; the rest is drawn here, beside parameters.png, at once
    for mte in mtes:
        if mte in drawn:
            got = drawn[mte]()
            if got is not None:
                names[mte] = got
    jobs = [(None,)] + [(mte,) for mte in mtes if mte not in names]
    for run in run_jobs(_figure_job, jobs, common=(str(out_dir), table, list(records)), workers=workers):
        if run.status != OK:
            raise CosimError(f"drawing the study's figures failed: its process {run.status} ({run.reason})")
        names[jobs[run.index][0]] = run.value
    return ([name for mte in mtes for name in names[mte][0]] + names[None]
            + [name for mte in mtes for name in names[mte][1]])


def _figure_job(out_dir, table, records, mte):
    """One job of :func:`draw_figures`: parameters.png (``mte`` None) or one MTE's figures."""
    if mte is None:
        return parameters_figure(out_dir, table, records)
    return mte_figures(out_dir, [r for r in records if r.mte == mte])
