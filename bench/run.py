"""Benchmarks (`make bench`): speed measured as ratios within one run, written to bench/results.json
(``python bench/run.py --soak``: the soak alone, merged into the last results).

1. Per-step cost of the lockstep loop on fmus/heli_pitch.fmu: the plain fmpy loop and the
   compiled loop, each the best of several repeats of the same closed-loop run, in this
   process, one after the other; their ratio.
2. One full 64-box fit of the quick-hop level 1 pitch case (the inverse-simulated command),
   serial and on all local cores; the same for quick-hop level 3, a 32.7 s manoeuvre.
3. The whole study, when `cosim.study` is present: the tracking estimate alone, then both
   estimates (issue 12), one after the other in this run. Beside item 2: the margin-constrained
   64-box fit against the tracking-only fit of the same case (quick-hop L1 pitch, side-step L1
   roll), one after the other, and the time spent in the constraints.
4. Soak (bench/soak.py): 10,000 load-run-free cycles of our FMU and the fault FMU in one
   process, both engines: resident memory growth and open file descriptors (issue 16).
5. The nonlinear helicopter FMU (fmus/heli_nonlinear.fmu, issue 15) as a vendor-style plant:
   the pitch pilot on theta_1s -> theta about the FMU's trim (``--increments``), the other
   controls driven by the quick-hop level 3 inverse simulation (``--drive``): steps per second
   under the compiled and the fmpy engines, the compiled loop alone and the FMU's doStep
   alone (where the time goes), and the wall time of a 64-box fit of that 32.7 s command on
   it (``bench/run.py --nonlinear-fit``; the per-step figures are always measured).
   ``python bench/run.py --nonlinear`` runs this part alone.
6. Whole-process figures beside those (bench/process.py): every `--help` against
   `python -c "import numpy"`, a 64-box `cosim fit` of a 30 s command as a process against
   the same fit in the library, and `cosim study` as a process; with the goals of issue 11,
   item 6 and the machine's load average (the machine is shared: a busy one slows every
   figure, the ratios less than the seconds).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim import master  # noqa: E402
from cosim.fit import FitOptions, default_workers, fit  # noqa: E402
from cosim.plant import Plant, PlantSpec  # noqa: E402
from cosim.reference import from_arrays  # noqa: E402

FMU = ROOT / "fmus" / "heli_pitch.fmu"


def best_of(fn, repeats):
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def mte_reference(name, level):
    from cosim import inverse

    t, angle, axis = inverse.attitude_reference(name, level)
    return from_arrays(t, angle, name=f"{name} level {level} ({axis})")


def per_step(ref):
    with Plant(FMU) as plant:
        steps = master.grid(ref, 0.01).size - 1
        run = {e: (lambda e=e: master.simulate(plant, ref, 0.2, 0.35, 0.5, engine=e)) for e in ("fmpy", "compiled")}
        run["compiled"]()  # compile outside the timing
        a, b = run["fmpy"](), run["compiled"]()
        equal = float(abs(a.response_rad - b.response_rad).max())
        fmpy_s = best_of(run["fmpy"], 5)
        compiled_s = best_of(run["compiled"], 50)
    return {
        "fmu": str(FMU.relative_to(ROOT)),
        "steps_per_run": steps,
        "fmpy_us_per_step": 1e6 * fmpy_s / steps,
        "compiled_us_per_step": 1e6 * compiled_s / steps,
        "ratio": fmpy_s / compiled_s,
        "max_history_difference_rad": equal,
        "how": "best of 5 (fmpy) and 50 (compiled) runs of the same closed loop, one process, one after the other",
    }


def full_fit(ref):
    spec = PlantSpec(str(FMU))
    out = {}
    for label, workers in (("serial", 1), ("parallel", default_workers())):
        t0 = time.perf_counter()
        result = fit(spec, ref, options=FitOptions(), workers=workers)
        out[label] = {
            "workers": workers,
            "wall_s": time.perf_counter() - t0,
            "simulations": result.simulations,
            "cost": result.cost,
            "parameters": result.parameters,
        }
    out["same_result"] = out["serial"]["parameters"] == out["parallel"]["parameters"]
    out["case"] = ref.name
    out["duration_s"] = ref.duration_s
    return out


def study_case_plant(name, level, out_dir):
    """The plant FMU and plant data of a study case (trimmed where the study trims it), built into
    ``out_dir``: ``(PlantSpec, record)``."""
    from cosim.fmubuild import build_all
    from cosim.heli import Helicopter
    from cosim.heli.outputs import linear_record
    from cosim.heli.plants import plant_record
    from cosim.mte import axis_of, canonical_name
    from cosim.study import characteristic_condition

    cond = characteristic_condition(name, level)
    heli = Helicopter()
    trim = heli.trim(cond["speed_kt"], track_deg=cond["track_deg"])
    _, A, B = linear_record(heli, trim)
    axis = axis_of(canonical_name(name))
    record = plant_record(heli, trim, A, B, axis)
    plants = Path(out_dir) / "plant"
    plants.mkdir(parents=True, exist_ok=True)
    (plants / f"{axis}.json").write_text(json.dumps(record))
    built = build_all(plants_dir=plants, out_dir=out_dir, modelica_dir=Path(out_dir) / "modelica", fmi_versions=("2",),
                      reference=False)
    return PlantSpec(str(built[0].path)), record


def margin_fit(ref, axis="pitch", case=None):
    """Issue 12: the 64-box fit with the margin constraints (PM >= 30 deg, GM >= 6 dB and a
    stable pilot loop, plant data) against the same fit without, serial, one after the other in
    this process; the goal is at most 3x. ``constraint_s`` is the time the margin fit spends in
    the constraints (SLSQP's margins, the end points' stability, the box screen, the best
    reachable search when no box is feasible), measured by wrapping them."""
    from cosim.fit import MarginConstraints
    from cosim.margins import PlantResponse

    import tempfile

    tmp = tempfile.TemporaryDirectory()
    if case is None:
        spec = PlantSpec(str(ROOT / "fmus" / f"heli_{axis}.fmu"))
        record = json.loads((ROOT / "models" / "plants" / f"{axis}.json").read_text())
        plant = f"models/plants/{axis}.json"
    else:
        spec, record = study_case_plant(*case, tmp.name)
        plant = f"the study's {case[0]} L{case[1]} plant ({record['condition']['speed_kt']:g} kt)"
    response = PlantResponse.from_record(record)
    limits = MarginConstraints(30.0, 6.0, response)
    from cosim.fit import constraints as reach

    # the time inside the margin fit spent on the constraints: SLSQP's margins and the end
    # points' stability (values, violation), the box screen, and the best reachable search
    targets = [(MarginConstraints, "values"), (MarginConstraints, "violation"), (MarginConstraints, "box_best_slack"),
               (reach, "best_reachable")]
    originals = [getattr(owner, name) for owner, name in targets]
    spent = {name: [0.0, 0] for _, name in targets}
    depth = [0]

    def timed(name, fn):
        def wrapper(*args, **kwargs):
            t = time.perf_counter()
            depth[0] += 1
            try:
                return fn(*args, **kwargs)
            finally:
                depth[0] -= 1
                if depth[0] == 0:  # nested calls (best_reachable's own) count once, in the outer one
                    spent[name][0] += time.perf_counter() - t
                spent[name][1] += 1
        return wrapper

    out = {"case": ref.name, "plant": plant}
    for label, options in (("tracking", FitOptions()), ("margin", FitOptions(constraints=limits))):
        if label == "margin":
            for (owner, name), fn in zip(targets, originals):
                setattr(owner, name, timed(name, fn))
        t0 = time.perf_counter()
        try:
            result = fit(spec, ref, options=options, workers=1, plant_response=response)
        finally:
            for (owner, name), fn in zip(targets, originals):
                setattr(owner, name, fn)
        out[label] = {"wall_s": time.perf_counter() - t0, "simulations": result.simulations, "cost": result.cost,
                      "loop_quality": result.loop_quality, "feasible": result.feasible}
    out["margin"]["constraint_s"] = {name: round(v[0], 4) for name, v in spent.items()}
    out["margin"]["constraint_calls"] = {name: v[1] for name, v in spent.items()}
    out["ratio"] = out["margin"]["wall_s"] / out["tracking"]["wall_s"]
    out["goal_met"] = out["ratio"] <= 3.0
    tmp.cleanup()
    return out


NONLINEAR_FMU = ROOT / "fmus" / "heli_nonlinear.fmu"


def nonlinear_plant_spec(name="quick-hop", level=3):
    """The nonlinear FMU as a vendor-style pitch plant: theta_1s in, theta out, about the FMU's
    own trim (``--increments``), the other controls driven by the MTE's inverse simulation
    (``--drive``); with the MTE's attitude command (``cosim fit --mte``)."""
    from cosim import inverse
    from cosim.axes import CONTROLS

    inv = inverse.fly(name, level)
    t = tuple(float(a) for a in inv.time_s) + (float(inv.time_s[-1]) + 0.05,)
    drives = tuple((c, t, tuple(float(a) for a in inv.controls_rad[:, i]) + (float(inv.controls_rad[-1, i]),))
                   for i, c in enumerate(CONTROLS) if c != "theta_1s")
    spec = PlantSpec(str(NONLINEAR_FMU), input="theta_1s", output="theta", drives=drives, increments="start")
    return spec, inv.reference()


def nonlinear(with_fit=False):
    """Steps per second of the nonlinear FMU in both engines, where a compiled run's time goes
    (the FMU's C against the rest of master.simulate), and a 64-box fit's wall time."""
    spec, ref = nonlinear_plant_spec()
    pilot = (0.2, 0.4, 0.3)
    out = {"fmu": str(NONLINEAR_FMU.relative_to(ROOT)), "case": ref.name, "duration_s": ref.duration_s}
    with spec.open() as plant:
        steps = master.grid(ref, 0.01).size - 1
        run = {e: (lambda e=e: master.simulate(plant, ref, *pilot, engine=e)) for e in ("fmpy", "compiled")}
        a, b = run["compiled"](), run["fmpy"]()
        compiled_s, fmpy_s = best_of(run["compiled"], 3), best_of(run["fmpy"], 2)
        # the compiled loop alone (pilot, FMI calls and the model's C; no Python per step)
        loop = plant.compiled_loop()
        t = master.grid(ref, 0.01)
        r = ref.sample(t)

        def loop_only():
            plant.reset(float(t[0]))
            loop.run(t, r, *pilot, 0.15, 0.1, 0.01)

        loop_s = best_of(loop_only, 3)
        fmu = plant.fmu
        plant.reset(float(t[0]))
        t0 = time.perf_counter()
        for k in range(steps):  # the FMU's doStep alone (fmpy call overhead about 2 us included)
            fmu.doStep(currentCommunicationPoint=float(t[k]), communicationStepSize=0.01)
        dostep_s = time.perf_counter() - t0
    out.update(steps_per_run=steps, compiled_steps_per_s=steps / compiled_s, fmpy_steps_per_s=steps / fmpy_s,
               compiled_us_per_step=1e6 * compiled_s / steps, compiled_loop_us_per_step=1e6 * loop_s / steps,
               fmu_dostep_us_per_step_open_loop=1e6 * dostep_s / steps,
               max_history_difference_rad=float(abs(a.response_rad - b.response_rad).max()))
    if with_fit:
        t0 = time.perf_counter()
        result = fit(spec, ref, options=FitOptions(), workers=default_workers())
        out["fit_64_boxes"] = {"workers": default_workers(), "wall_s": time.perf_counter() - t0,
                               "simulations": result.simulations, "cost": result.cost,
                               "parameters": result.parameters, "goal_s": 30.0}
    return out


def study():
    """The whole study twice in one run: the tracking estimate alone (``methods=("tracking",)``,
    the published method's figure), then both estimates (the default); their ratio."""
    try:
        from cosim import study as study_mod
    except ImportError:
        return None
    import tempfile

    out = {"workers": default_workers(), "cases": 12}
    for label, methods in (("tracking_only", ("tracking",)), ("both", ("tracking", "margin"))):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            table = study_mod.run_study(out_dir=tmp, workers=default_workers(),
                                        options=study_mod.StudyOptions(methods=methods))
            wall = time.perf_counter() - t0
        # the rows' own wall times split the run by estimate (issue 12)
        out[label] = {"wall_s": wall, "rows": len(table), "methods": list(methods),
                      "case_seconds_by_method": {m: float(table[table.method == m].wall_s.sum()) for m in methods}}
    out["wall_s"] = out["both"]["wall_s"]
    out["ratio_both_to_tracking_only"] = out["both"]["wall_s"] / out["tracking_only"]["wall_s"]
    return out


def soak_figures(cycles=10_000):
    """bench/soak.py in a fresh process over heli_pitch.fmu and the fault FMU (built here)."""
    import subprocess
    import tempfile

    sys.path.insert(0, str(ROOT))
    from tests.conftest import build_fault_fmu

    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as tmp:
        fault = build_fault_fmu(Path(tmp))
        done = subprocess.run([sys.executable, "-m", "bench.soak", "--cycles", str(cycles), str(FMU), str(fault)],
                              cwd=ROOT, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _commit():
    """The git commit measured (with "+changes" when the tree differs from it), or "unknown"."""
    import subprocess

    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head.stdout.strip() + ("+changes" if dirty.stdout.strip() else "")


def machine_speed_s(repeats=5):
    """Best wall time (s) of a fixed pure-Python loop: a yardstick of the machine at that moment.

    The numbers of one run are comparable with another run's only when this is alike: on a
    shared machine it has been seen to differ by half from one minute to the next."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        sum(i * i for i in range(2_000_000))
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    if "--nonlinear" in sys.argv:
        print(json.dumps(nonlinear(with_fit="--nonlinear-fit" in sys.argv), indent=2))
        return
    from bench import process

    if "--soak" in sys.argv[1:]:
        # the soak alone, merged into the results of the last full run
        path = ROOT / "bench" / "results.json"
        results = json.loads(path.read_text()) if path.is_file() else {}
        results["soak"] = dict(soak_figures(), load_average_1min=os.getloadavg()[0])
        path.write_text(json.dumps(results, indent=2) + "\n")
        print(json.dumps(results["soak"], indent=2))
        return

    load_before = os.getloadavg()
    ref = mte_reference("quick-hop", 1)
    results = {
        "commit": _commit(),
        "machine": {"python": platform.python_version(), "processor": platform.machine(), "cores": default_workers(),
                    "load_average_1min_at_start": load_before[0], "speed_s_at_start": machine_speed_s()},
        "per_step": per_step(ref),
        "fit_64_boxes": full_fit(ref),
        # a manoeuvre of about 30 s (issue 6: a 30 s manoeuvre's 64-box fit in under 5 s on 2 cores)
        "fit_64_boxes_30s": full_fit(mte_reference("quick-hop", 3)),
        "fit_64_boxes_margin": margin_fit(ref),
        # the study's hardest margin case: 20 kt sideways, a slow unstable pair held by a right-half-plane zero
        "fit_64_boxes_margin_side_step": margin_fit(mte_reference("side-step", 1), "roll", ("side-step", 1)),
    }
    s = study()
    if s is not None:
        results["study"] = s
    if NONLINEAR_FMU.is_file():
        results["nonlinear"] = nonlinear(with_fit="--nonlinear-fit" in sys.argv)
    results["process"] = {
        "help": process.help_times(),
        "fit_64_boxes_30s": process.fit_process_vs_library(FMU),
    }
    if s is not None:
        results["machine"]["speed_s_before_study_process"] = machine_speed_s()
        results["process"]["study"] = dict(process.study_process(), library_wall_s=s["wall_s"])
        results["machine"]["speed_s_after_study_process"] = machine_speed_s()
    results["soak"] = soak_figures()
    results["machine"]["load_average_1min_at_end"] = os.getloadavg()[0]
    results["machine"]["speed_s_at_end"] = machine_speed_s()
    results["machine"]["speed_how"] = "best of 5 walls of sum(i * i for i in range(2_000_000)) (s): the machine's speed then"
    results["goals_item_6"] = {key: results["process"][key]["goal_met"] for key in results["process"]}
    path = ROOT / "bench" / "results.json"
    path.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
