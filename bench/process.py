"""Whole-process timings (design section 7: a person waits for the process, not the library call).

Each figure is the best of several runs of a fresh interpreter, timed from outside with
``time.perf_counter`` around ``subprocess.run`` (hyperfine is not needed for best-of-N). The
goals of issue 11, item 6 are checked against them:

- ``cosim --help`` and every command's ``--help`` within 1.5x ``python -c "import numpy"``;
- a 64-box ``cosim fit`` of a 30 s command at 0.01 s within 2.5 s wall;
- ``cosim study`` of all 12 cases within 20 s.

The 30 s command is the inverse-simulated attitude of quick-hop level 3 (32.7 s), written to
a CSV (time s, angle deg) so that the process times the fit, not the inverse simulation
(which ``--mte`` would run first, a few seconds of its own).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HELP_GOAL_RATIO = 1.5
FIT_GOAL_S = 2.5
STUDY_GOAL_S = 20.0


def _env(**extra):
    # the command line of this tree, whatever cosim the virtualenv has installed
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), **extra)


def best_wall(argv, repeats, cwd=None, env=None):
    """Best wall time (s) of ``repeats`` runs of ``argv`` (``env``: extra variables); raises if a
    run fails."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        proc = subprocess.run(argv, capture_output=True, text=True, env=_env(**(env or {})), cwd=cwd or ROOT)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(map(str, argv))} failed ({proc.returncode}): {proc.stderr[-2000:]}")
        best = min(best, wall)
    return best


def help_paths():
    """``[]`` (``cosim --help``), every command, and every subcommand of a group."""
    import click

    from cosim.cli import COMMANDS, load_command

    paths = [[]]
    for name in COMMANDS:
        paths.append([name])
        cmd = load_command(name)
        if isinstance(cmd, click.Group):
            paths.extend([name, sub] for sub in sorted(cmd.commands))
    return paths


def help_times(repeats=10):
    """Every ``--help`` against ``python -c "import numpy"``, best of ``repeats`` each."""
    numpy_s = best_wall([sys.executable, "-c", "import numpy"], repeats)
    rows = {}
    for path in help_paths():
        wall = best_wall([sys.executable, "-m", "cosim", *path, "--help"], repeats)
        rows[" ".join(["cosim", *path, "--help"])] = {"wall_s": wall, "ratio_to_numpy": wall / numpy_s}
    worst = max(rows, key=lambda k: rows[k]["ratio_to_numpy"])
    return {
        "python_import_numpy_s": numpy_s,
        "commands": rows,
        "cosim_help_ratio": rows["cosim --help"]["ratio_to_numpy"],
        "worst": worst,
        "worst_ratio": rows[worst]["ratio_to_numpy"],
        "goal_ratio": HELP_GOAL_RATIO,
        "goal_met": rows[worst]["ratio_to_numpy"] <= HELP_GOAL_RATIO,
        "how": f"best of {repeats} fresh processes each, timed around subprocess.run",
    }


def write_command_csv(path, name="quick-hop", level=3):
    """The inverse-simulated attitude of an MTE as a reference CSV (time s, angle deg)."""
    import numpy as np

    from cosim import inverse
    from cosim.units import DEG_PER_RAD

    t, angle_rad, axis = inverse.attitude_reference(name, level)
    np.savetxt(path, np.column_stack([t, angle_rad * DEG_PER_RAD]), delimiter=",", fmt="%.17g",
               header="time_s,angle_deg", comments="")
    return {"mte": name, "level": level, "axis": axis, "duration_s": float(t[-1] - t[0]), "samples": int(t.size)}


def fit_process_vs_library(fmu, repeats=3):
    """A 64-box ``cosim fit`` of a 30 s command as a process, and the same fit in the library
    (this process, the same CSV, every core), with the parameters of both."""
    from cosim.fit import FitOptions, default_workers, fit
    from cosim.plant import PlantSpec
    from cosim.reference import load_csv

    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as tmp:
        csv = Path(tmp) / "command.csv"
        command = write_command_csv(csv)
        out = Path(tmp) / "fit"
        argv = [sys.executable, "-m", "cosim", "fit", "--fmu", str(fmu), "--reference", str(csv), "--out", str(out),
                "--overwrite"]  # each repeat replaces the one before (a folder with a result is refused)
        process_s = best_wall(argv, repeats, cwd=tmp)
        written = json.loads((out / "fit.json").read_text())
        ref = load_csv(csv)
        spec = PlantSpec(str(fmu))
        library_s = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = fit(spec, ref, options=FitOptions(), workers=default_workers())
            library_s = min(library_s, time.perf_counter() - t0)
    same = all(written["parameters"][k] == result.parameters[k] for k in ("Kp", "TL", "TI")) and \
        written["cost"] == result.cost
    return {
        "command": command,
        "argv": "cosim fit --fmu " + str(Path(fmu).relative_to(ROOT)) + " --reference command.csv --out DIR --overwrite",
        "workers": default_workers(),
        "process_wall_s": process_s,
        "library_wall_s": library_s,
        "process_over_library": process_s / library_s,
        "simulations": result.simulations,
        "parameters": {k: result.parameters[k] for k in ("Kp", "TL", "TI")},
        "cost": result.cost,
        "same_result": same,
        "goal_s": FIT_GOAL_S,
        "goal_met": process_s <= FIT_GOAL_S,
        "how": f"best of {repeats} each; the process writes fit.json, history.csv, comparison.png and bode.png, "
               "its workers chosen by cosim.fit.auto_workers (one resident worker for this fit), the library "
               "fit on every core",
    }


def study_process(repeats=3):
    """``cosim study`` of all 12 cases as one process (wall s): the best of ``repeats`` runs each
    with an empty object cache of its own (:mod:`cosim.fmubuild.compiler`: every plant FMU
    compiled from nothing), the goal's figure; the best of ``repeats`` more with the objects
    those runs left; and, with another empty cache, one run after ``cosim build-fmus`` (what
    ``make fmus`` does when a machine is set up), which leaves the objects a plant of each order
    shares (its wrapper and ODE), so that the study compiles each case's own small unit only.
    Best of several, as for the fit: on a shared machine one run can be a third slower than the
    next for no reason of its own (every run's wall is kept in the result)."""
    empty_runs = []
    with tempfile.TemporaryDirectory(prefix="cosim-bench-study-") as tmp:
        argv = [sys.executable, "-m", "cosim", "study", "--out", str(Path(tmp) / "study"), "--overwrite"]
        for k in range(repeats):
            env = {"COSIM_OBJECT_CACHE": str(Path(tmp) / f"objects{k}")}
            empty_runs.append(best_wall(argv, 1, cwd=tmp, env=env))
        warm_runs = [best_wall(argv, 1, cwd=tmp, env=env) for _ in range(repeats)]
    with tempfile.TemporaryDirectory(prefix="cosim-bench-study-") as tmp:
        env = {"COSIM_OBJECT_CACHE": str(Path(tmp) / "objects")}
        best_wall([sys.executable, "-m", "cosim", "build-fmus", "--out", str(Path(tmp) / "fmus")], 1, cwd=tmp, env=env)
        argv = [sys.executable, "-m", "cosim", "study", "--out", str(Path(tmp) / "study"), "--overwrite"]
        set_up = best_wall(argv, 1, cwd=tmp, env=env)
    wall = min(empty_runs)
    return {"wall_s": wall, "wall_s_object_cache_warm": min(warm_runs), "wall_s_after_build_fmus": set_up,
            "runs_s_empty_cache": empty_runs, "runs_s_object_cache_warm": warm_runs, "cases": 12,
            "goal_s": STUDY_GOAL_S, "goal_met": wall <= STUDY_GOAL_S,
            "how": f"best of {repeats} runs of `cosim study --out DIR` (every core), each with an empty object cache "
                   f"of its own (the goal's figure); best of {repeats} more with the cache the last one filled; "
                   "and one run with another empty cache after `cosim build-fmus` into a temporary folder"}
