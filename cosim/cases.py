"""A study's cases as data: the folder of a case, its typed record, and the study table.

A case is one MTE at one level. It runs in its own process (:func:`cosim.study.run_case`)
and leaves a folder whose ``case.json`` is its row of the study table and whose
``history.csv`` is the fitted closed loop. The study's parent process, and a study resumed
from an earlier run, get each case back from its folder as a :class:`CaseRecord`; the report
takes those records and the table as objects and reads no case file itself.

This module sits between the fit and the report in the pipeline (mte -> inverse ->
reference -> fit -> study rows -> report): it imports neither the study that runs the cases
nor the report that shows them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.errors import CosimError

__all__ = ["CaseRecord", "case_dir_name", "load_case", "load_cases", "collect_table", "TABLE_COLUMNS",
           "STATUS_OK", "STATUS_INFEASIBLE", "METHODS", "parse_methods", "case_finished", "case_status", "CASE_FIGURES", "sensitivity_table", "SENSITIVITY_COLUMNS",
           "longest_first"]

STATUS_OK = "ok"
#: A ``margin`` estimate whose margins no pilot within the bounds keeps (issue 12).
STATUS_INFEASIBLE = "infeasible"

#: The study table's columns, in order.
TABLE_COLUMNS = ["mte", "level", "axis", "method", "trim_choice", "trim_speed_kt", "duration_s", "cost", "Kp", "TL", "TI",
                 "active_bounds", "vaf", "crossover_rad_s", "phase_margin_deg", "gain_margin_dB", "loop_quality",
                 "closed_loop_stable", "closed_loop_max_real_1_per_s", "closed_loop_unstable_poles",
                 "plant_own_unstable_poles", "best_reachable_phase_margin_deg", "best_reachable_gain_margin_dB",
                 "best_reachable_max_real_1_per_s",
                 "ripple_deg", "ripple_peak_rad_s", "path_zero_pairs", "simulations",
                 # the estimate flown on the nonlinear aircraft (cosim.fly_study)
                 "nonlinear_cost", "nonlinear_max_path_dev_m", "nonlinear_completed", "wall_s", "status", "error"]
_TEXT_COLUMNS = ("status", "error", "active_bounds", "axis", "closed_loop_unstable_poles", "method", "loop_quality",
                 "plant_own_unstable_poles", "trim_choice", "path_zero_pairs")
#: The two estimates of every case (issue 12): the published tracking-only one, and the one
#: that keeps the stability margins.
METHODS = ("tracking", "margin")

#: The per-case figures the report links to, when the case wrote them.
CASE_FIGURES = ("comparison.png", "margin/comparison.png", "bode.png", "landscape.png")


def parse_methods(methods):
    """The estimates a study runs: :data:`METHODS` (both, the default) or ``("tracking",)``, the
    published one alone (e.g. to time it); the margin estimate is reported beside the tracking
    one, never alone. CosimError otherwise."""
    methods = tuple(methods)
    if methods not in (("tracking",), METHODS):
        raise CosimError(f"methods must be tracking or tracking,margin (the margin estimate is reported beside "
                         f"the tracking one), got {','.join(map(str, methods)) or 'none'}")
    return methods


def case_finished(case_dir, methods=METHODS):
    """Whether ``case_dir`` holds a finished case (case.json with status ok) that ran ``methods``:
    a case run with the tracking estimate alone is not finished for a study of both."""
    path = Path(case_dir) / "case.json"
    if not path.is_file():
        return False
    try:
        row = json.loads(path.read_text())
    except (ValueError, OSError):
        return False
    return row.get("status") == STATUS_OK and tuple(row.get("methods", METHODS)) in (tuple(methods), METHODS)


def case_status(case_dir):
    """The status a case folder's case.json records ("ok", "infeasible", "failed"; "" when
    there is none or it is unreadable)."""
    try:
        return json.loads((Path(case_dir) / "case.json").read_text()).get("status", "")
    except (ValueError, OSError, AttributeError):
        return ""


def case_dir_name(mte_name, level):
    """The folder of a case inside the study folder: ``quick-hop_L1``."""
    return f"{mte_name}_L{level}"


@dataclass(frozen=True)
class CaseRecord:
    """One case of a study, as data.

    Attributes
    ----------
    mte : str
        Canonical manoeuvre name.
    level : int
        Handling qualities level, 1 to 3.
    row : dict
        The case's row of the study table (the content of ``case.json``); a case that did
        not run has ``status`` ``"not run"``.
    history : cosim.master.History or None
        The closed loop of the fitted pilot (time in s, angles in rad), None when the case
        did not finish.
    figures : tuple of str
        The case's figures (of :data:`CASE_FIGURES`), relative to the study folder.
    """

    mte: str
    level: int
    row: dict
    history: object = None
    figures: tuple = ()

    @property
    def name(self):
        """The case's folder name (:func:`case_dir_name`)."""
        return case_dir_name(self.mte, self.level)

    @property
    def ok(self):
        return self.row.get("status") == STATUS_OK

    @property
    def rows(self):
        """The case's rows of the study table, one per estimate of :data:`METHODS` (a case that
        did not finish has one row per method with its status)."""
        first = {k: v for k, v in self.row.items() if k != "margin"}
        first.setdefault("method", "tracking")
        if first.pop("methods", None) == ["tracking"]:
            return [first]  # a study run with the tracking estimate alone (``--methods tracking``)
        second = self.row.get("margin") or {**{k: first.get(k) for k in ("mte", "level", "axis", "status", "error")},
                                           "method": "margin"}
        if "margin" not in self.row:
            # a finished case without a margin estimate (a study from before it existed) did
            # not run that estimate; a case that failed failed for both
            second["status"] = first.get("status") if not self.ok else "not run"
        return [first, {**second, "method": "margin"}]


def _history(path):
    """A :class:`cosim.master.History` from a history.csv (degrees on disk, rad inside)."""
    import pandas as pd

    from cosim.master import History
    from cosim.units import RAD_PER_DEG

    frame = pd.read_csv(path)
    return History(frame["time"].to_numpy(dtype=float),
                   *(frame[c].to_numpy(dtype=float) * RAD_PER_DEG for c in ("reference", "response", "pilot_output")))


def load_case(out_dir, mte_name, level):
    """The :class:`CaseRecord` of one case from its folder in the study folder ``out_dir``.

    A case without ``case.json`` has not run (or was stopped before it finished): its row
    says ``"not run"``. The history is read only for a finished case.
    """
    d = Path(out_dir) / case_dir_name(mte_name, level)
    path = d / "case.json"
    if not path.is_file():
        return CaseRecord(mte_name, int(level), {"mte": mte_name, "level": int(level), "status": "not run", "error": ""})
    row = json.loads(path.read_text())
    history = None
    if row.get("status") == STATUS_OK and (d / "history.csv").is_file():
        history = _history(d / "history.csv")
    figures = tuple(f"{d.name}/{f}" for f in CASE_FIGURES if (d / f).is_file())
    return CaseRecord(mte_name, int(level), row, history, figures)


def load_cases(out_dir, cases):
    """:func:`load_case` of every ``(mte, level)`` in ``cases``, in that order."""
    return [load_case(out_dir, name, level) for name, level in cases]


def collect_table(records):
    """The study table (a pandas DataFrame, :data:`TABLE_COLUMNS`), one row per record and
    method, in order (each case's ``tracking`` row, then its ``margin`` row)."""
    import pandas as pd

    frame = pd.DataFrame([row for r in records for row in r.rows])
    for col in TABLE_COLUMNS:
        if col not in frame:
            frame[col] = "" if col in _TEXT_COLUMNS else np.nan
    return frame[TABLE_COLUMNS]


#: The trim sensitivity table's columns, in order.
SENSITIVITY_COLUMNS = ["mte", "level", "axis", "trim_choice", "trim_speed_kt", "linear_prediction_deg", "cost", "Kp",
                       "TL", "TI", "phase_margin_deg", "vaf", "closed_loop_stable", "status"]


def sensitivity_table(by_choice):
    """How a study's estimates (the published tracking-only one) move with the trim choice.

    Parameters
    ----------
    by_choice : dict
        Trim choice label (``"top"``, ``"mean"``, ``"hover"``) -> the :class:`CaseRecord` of
        every case flown under it, in the same case order for every choice.

    Returns
    -------
    pandas.DataFrame
        :data:`SENSITIVITY_COLUMNS`, one row per case and choice, grouped by case. The
        choice column is the one asked for: the hover-turn's row says ``"top"`` although its
        trim is the hover (it is flown over the spot).
    """
    import pandas as pd

    choices = list(by_choice)
    rows = []
    for i, first in enumerate(by_choice[choices[0]]):
        for choice in choices:
            r = by_choice[choice][i]
            row = {c: r.row.get(c) for c in SENSITIVITY_COLUMNS}
            row.update(mte=first.mte, level=first.level, trim_choice=choice)
            rows.append(row)
    return pd.DataFrame(rows, columns=SENSITIVITY_COLUMNS)


def longest_first(cases):
    """The cases ``(mte, level)`` in the order a pool of workers finishes them soonest: the
    longest manoeuvre first (Graham's longest-processing-time rule, "Bounds on multiprocessing
    timing anomalies", SIAM J. Appl. Math. 17, 1969), equal lengths in the given order.

    A case's work grows with its command's duration (simulations of it in every box), so the
    slalom level 3 (74 s) starts first and no long case is left to run alone at the end. The
    order changes nothing in a case's results; the table keeps the study's order.

    Example
    -------
    >>> longest_first([("hover-turn", 1), ("slalom", 3), ("quick-hop", 1)])
    [('slalom', 3), ('quick-hop', 1), ('hover-turn', 1)]
    """
    from cosim import mte

    def duration_s(case):
        try:
            return float(mte.path(*case).duration_s)
        except CosimError:
            return 0.0

    return sorted(cases, key=lambda case: -duration_s(case))
