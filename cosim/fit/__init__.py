"""Estimate the pilot's free parameters (Kp, TL, TI by default): SLSQP in every sub-box.

Design section 2. The cost is ``J = int_0^1 (target - y)^2 dt*`` in degrees squared
(:func:`cosim.master.cost`). A single SLSQP run stops in local minima, so each parameter range
is cut into ``splits`` equal sub-ranges and SLSQP runs inside every box of the product
(4 x 4 x 4 = 64 by default, the published method), started at the box's centre and bounded
by the box; the lowest cost wins. Any of Kp, TL, TI, tau and TN can be free or fixed
(:attr:`FitOptions.free`); the boxes split the free parameters only.

Two modes:

- ``tracking`` (the published method): the target is the command itself; the fitted pilot
  is the one whose closed loop follows the command best.
- ``identification``: the target is a measured response to the same command; the fitted
  pilot is the one whose closed loop reproduces the measurement.

The rooms: :mod:`~cosim.fit.bounds` (bounds and boxes), :mod:`~cosim.fit.objective` (options,
the cost of a box and SLSQP in it), :mod:`~cosim.fit.checkpoint` (boxes.jsonl),
:mod:`~cosim.fit.uncertainty` (the curvature), :mod:`~cosim.fit.result`; where the boxes run
is :mod:`cosim.executor`'s.

Example
-------
>>> from cosim.plant import PlantSpec                       # doctest: +SKIP
>>> from cosim.reference import builtin
>>> result = fit(PlantSpec("fmus/heli_pitch.fmu"), builtin())
>>> sorted(result.parameters)
['Kp', 'TI', 'TL', 'TN', 'tau']
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
import time
from dataclasses import asdict

from cosim import master
from cosim.errors import CosimError
from cosim.executor import CRASHED, HUNG, OK, Lent, default_workers, mode, run_isolated, run_jobs
from cosim.fit.bounds import (DEFAULT_BOUNDS, DEFAULT_FREE, PARAMS, Bounds, box_centre, box_count, parse_bounds,
                              parse_free, parse_splits)
from cosim.fit.checkpoint import Checkpoint, fingerprint, read_checkpoint
from cosim.fit.objective import FitOptions, MarginConstraints, Objective, preload_box, run_box
from cosim.fit.result import BoxOutcome, FitResult
from cosim.fit.suspect import suspect_warnings
from cosim.fit.uncertainty import curvature_uncertainty

__all__ = ["fit", "FitOptions", "MarginConstraints", "FitResult", "BoxOutcome", "Bounds", "parse_bounds", "parse_free", "parse_splits",
           "DEFAULT_BOUNDS", "DEFAULT_FREE", "PARAMS", "box_count", "box_centre", "run_box", "fingerprint",
           "curvature_uncertainty", "default_workers", "auto_workers", "check_resources", "finish_on", "MAX_BOXES",
           "PARALLEL_FROM_S"]

CRASHED_BOX = "failed: the worker process crashed ({}; the FMU may have crashed it)"
#: Boxes at most in one fit (hours of work on a laptop already).
MAX_BOXES = 4096
#: Memory a worker process may take (bytes; about 150 MB measured with numba and fmpy loaded)
#: and one box's record in this process, for the check before a fit starts.
WORKER_BYTES = 250e6
BOX_BYTES = 4e3


def check_resources(n_boxes, workers):
    """CosimError (one line) when ``n_boxes`` boxes on ``workers`` local processes are more
    boxes than allowed or need more memory than is available, before anything starts."""
    if n_boxes > MAX_BOXES:
        raise CosimError(f"{n_boxes} boxes are too many (at most {MAX_BOXES}): give fewer --splits")
    need = workers * WORKER_BYTES + n_boxes * BOX_BYTES
    try:
        with open("/proc/meminfo") as f:
            avail = next(int(line.split()[1]) * 1024 for line in f if line.startswith("MemAvailable:"))
    except (OSError, StopIteration, ValueError, IndexError):
        return  # not Linux: nothing to check against
    if need > avail:
        raise CosimError(f"{n_boxes} boxes on {workers} workers need about {need / 1e9:.1f} GB of memory; "
                         f"{avail / 1e9:.1f} GB are available (fewer --workers)")


#: Estimated box work (s of one core) below which :func:`fit` with ``workers=None`` runs the
#: boxes in one process: a further worker costs about half a second to start (fork, numba's
#: loop, SciPy, opening the FMU) on the same cores, more than it saves on less work than this.
PARALLEL_FROM_S = 2.0
#: One closed-loop step's share of a box's work (s): about 30 simulations a box (1949 for the
#: 64 boxes of quick-hop level 3) of 70 ns a step in the compiled loop, overhead included.
BOX_STEP_S = 30 * 0.1e-6


def auto_workers(n_boxes, n_steps, cores=None):
    """Local processes for ``n_boxes`` boxes of ``n_steps`` communication steps: one while the
    estimated work ``n_boxes * n_steps * BOX_STEP_S`` is under :data:`PARALLEL_FROM_S`, and
    one more for every further :data:`PARALLEL_FROM_S`, at most every core (``cores``, default
    :func:`default_workers`). Where the boxes run never changes the result, only the time;
    ``--workers N`` (``workers=N``) overrides the choice.

    Example
    -------
    >>> auto_workers(64, 3272, cores=2), auto_workers(64, 20000, cores=2)
    (1, 2)
    """
    cores = default_workers() if cores is None else int(cores)
    work_s = n_boxes * n_steps * BOX_STEP_S
    return max(1, min(cores, 1 + int(work_s // PARALLEL_FROM_S)))


def fit(plant_spec, reference, measured=None, bounds=None, options=None, progress=None, workers=1, scheduler=None,
        checkpoint=None, timeout_s=None, isolate=False, plant_response=None, sim_timeout_s=None, limit_s=None,
        resident=None, plant=None):
    """Fit the free pilot parameters with SLSQP in every box; the lowest cost wins.

    Parameters
    ----------
    plant_spec : cosim.plant.PlantSpec
        How to open the plant FMU (each worker opens its own instance).
    reference : cosim.reference.Reference
        The command (rad).
    measured : cosim.reference.Reference, optional
        A measured response to the same command: identification mode. Without it: tracking.
    bounds : Bounds, optional
        Parameter bounds (design section 2 by default); those of the free parameters are used.
    options : FitOptions, optional
        Which parameters are free, the fixed ones' values, the splits and SLSQP's settings.
    progress : callable, optional
        Called with each :class:`BoxOutcome` as it finishes.
    workers : int or None
        Local worker processes for the boxes; 1 runs them here, None chooses by the work
        (:func:`auto_workers`: one process for a small fit, every core for a large one).
    scheduler : str or distributed.Client, optional
        A dask.distributed scheduler address (or client): the boxes run on that cluster.
    checkpoint : path, optional
        A boxes.jsonl file: every finished box is appended as it finishes, and the boxes
        already in it (from an interrupted run of the same fit) are not run again.
    timeout_s : float, optional
        Wall-clock limit (s). When it passes, running boxes are stopped and the result is the
        best of the boxes that finished, with ``complete`` False.
    isolate : bool
        Run the boxes in worker processes even with one worker, so that an FMU that crashes
        its process fails its box instead of this process (the command line does this).
    plant_response : cosim.margins.PlantResponse, optional
        The plant as the pilot sees it: the winner's margins and loop quality are reported
        (``options.constraints`` carries its own, which is used when this is None).
    sim_timeout_s : float, optional
        Wall-clock limit (s) of one simulation in a worker process: an FMU whose doStep does
        not return fails its box, and the fit goes on (default
        :func:`cosim.watchdog.default_sim_timeout` of the command's steps).
    limit_s : float, optional
        The limit (s) the messages name when ``timeout_s`` is what is left of a longer one (the
        command line's ``--timeout``, which counts the preparation too); default ``timeout_s``.
    resident : cosim.executor.Resident, optional
        A worker process holding ``plant_spec`` open (the command line's, which probed the FMU
        there): the boxes' first worker, and where the winner is re-run while it lives.
    plant : cosim.plant.Plant, optional
        ``plant_spec`` opened already: when the boxes run here (one worker, no scheduler, not
        isolated, no resident) they and the winner's re-run fly it, and it is left open (a study
        case fits twice and draws its landscape on one plant); elsewhere each worker opens its own.

    Returns
    -------
    FitResult
        Identical, bit for bit, whichever way the boxes ran.
    """
    bounds = bounds or Bounds()
    options = options or FitOptions()
    if workers is None:
        workers = auto_workers(box_count(options.splits, options.free), master.grid(reference, options.pilot.step_s).size)
    workers = int(workers)
    if workers < 1:
        raise CosimError(f"workers must be >= 1, got {workers}")
    if timeout_s is not None and not timeout_s > 0:
        raise CosimError(f"timeout must be a positive number of seconds, got {timeout_s}")
    _check_covers(reference, measured, options.pilot.step_s)
    progress = progress or (lambda outcome: None)
    t0 = time.perf_counter()
    deadline = None if timeout_s is None else time.monotonic() + float(timeout_s)
    free = options.free
    check_resources(box_count(options.splits, free), 0 if scheduler is not None else workers)
    boxes = bounds.boxes(options.splits, free)
    if sim_timeout_s is None:
        from cosim.watchdog import default_sim_timeout

        sim_timeout_s = default_sim_timeout(master.grid(reference, options.pilot.step_s).size)

    # 1. the boxes an interrupted run of the same fit finished already
    done, store = {}, None
    if checkpoint is not None:
        print_ = fingerprint(plant_spec, reference, measured, bounds, options)
        done = read_checkpoint(checkpoint, print_)
        store = Checkpoint(checkpoint, print_, done)
    reused = len(done)
    for outcome in done.values():
        progress(outcome)

    # 2. SLSQP in every other box, here, in local processes or on a cluster
    todo = [i for i in range(len(boxes)) if i not in done]
    # local workers extract their FMUs under one folder that is removed here, even when a
    # worker crashed and could not clean up after itself
    scratch = None
    if scheduler is not None:
        resident = None
    where = mode(len(todo), workers, scheduler, isolate)
    if where == "processes" and (resident is None or workers > 1):
        scratch = tempfile.mkdtemp(prefix="cosim-fit-")
        plant_spec_here = dataclasses.replace(plant_spec, scratch_dir=scratch)
        preload_box()  # imported once here, before the workers fork, not once in each
    else:
        plant_spec_here = plant_spec
    if where != "serial" or resident is not None:
        plant = None
    elif plant is not None:
        plant_spec_here = Lent(plant)
    runs = run_jobs(run_box, [(i, boxes[i]) for i in todo], common=(reference, measured, options),
                    resource=plant_spec_here, workers=workers, scheduler=scheduler, deadline=deadline,
                    isolate=isolate, sim_timeout_s=sim_timeout_s, resident=resident)
    try:
        for run in runs:
            if run.status == OK:
                outcome = run.value
            elif run.status == CRASHED:
                i = todo[run.index]
                outcome = BoxOutcome.failed(i, boxes[i], CRASHED_BOX.format(run.reason))
            elif run.status == HUNG:
                i = todo[run.index]
                outcome = BoxOutcome.failed(i, boxes[i], f"failed: {run.reason}")
            else:
                continue  # stopped by the time limit: not finished
            done[outcome.index] = outcome
            if store is not None:
                store.add(outcome)
            progress(outcome)
    finally:
        # an interrupt that struck between two outcomes (in progress() or the checkpoint's
        # write) left the generator suspended: its workers are killed before their folder goes
        runs.close()
        if store is not None:
            store.close()
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)

    # 3. the lowest cost wins; its history and the curvature there
    outcomes = sorted(done.values(), key=lambda o: o.index)
    finite = [o for o in outcomes if math.isfinite(o.cost)]
    if not finite:
        if not outcomes:
            raise CosimError(f"the time limit of {limit_s or timeout_s:g} s passed before any box finished")
        reasons = sorted({o.message for o in outcomes})
        first = reasons[0]
        # a box's message starts with "failed: "; the sentence says it once
        raise CosimError(f"every box failed: {first[len('failed: '):] if first.startswith('failed: ') else first}")
    limits = options.constraints
    feasible = [o for o in finite if o.feasible]
    reachable = None
    if feasible:
        best = min(feasible, key=lambda o: (o.cost, o.index))
        end, best_cost = best.end, best.cost
    else:
        # no box meets the margins: the answer is the pilot closest to meeting them
        from cosim.fit.constraints import best_reachable

        reachable = best_reachable(limits, bounds, options.pilot)
        end, best_cost = [reachable["Kp"], reachable["TL"], reachable["TI"]], None
    active = bounds.active(end, free)
    finish = (reference, measured, options, end, best_cost, bounds, active)
    if resident is not None and resident.alive:
        # on the plant the boxes ran on (a reset makes every run start alike): no fresh process
        history, sigma, extra = resident.call(f"{plant_spec.path}: the winner's re-run", finish_on, *finish,
                                              sim_timeout_s=sim_timeout_s)
    elif isolate:
        history, sigma, extra = run_isolated(f"{plant_spec.path}: the winner's re-run", _finish, plant_spec, *finish,
                                             sim_timeout_s=sim_timeout_s)
    elif plant is not None:
        history, sigma, extra = finish_on(plant, *finish)
    else:
        history, sigma, extra = _finish(plant_spec, *finish)
    target = history.reference_rad if measured is None else measured.sample(history.time_s)
    if best_cost is None:
        best_cost = master.cost(history.time_s, target, history.response_rad)
    parameters = options.parameters(end)
    response = plant_response if plant_response is not None else (limits.plant if limits is not None else None)
    margins, quality = None, None
    if response is not None:
        from cosim.fit.constraints import winner_margins

        margins, quality = winner_margins(parameters, response)
    warnings = suspect_warnings(free, options.splits_list(), bounds.as_list(free), outcomes,
                                best if reachable is None else None, active,
                                history.reference_rad, len(boxes))
    return FitResult(
        parameters=parameters,
        cost=best_cost,
        vaf=master.vaf(target, history.response_rad),
        active_bounds=active,
        boxes=[asdict(o) for o in outcomes],
        # every box's simulations, the re-run of the winner for its history and the curvature's
        simulations=sum(o.simulations for o in outcomes) + extra,
        uncertainty=sigma,
        mode="tracking" if measured is None else "identification",
        bounds=bounds.as_dict(free),
        options=options.as_dict(),
        wall_time_s=time.perf_counter() - t0,
        complete=len(outcomes) == len(boxes),
        boxes_total=len(boxes),
        history=history,
        constraints=None if limits is None else limits.as_dict(),
        margins=margins,
        loop_quality=quality,
        feasible=reachable is None,
        best_reachable=reachable,
        free=list(free),
        fixed=options.fixed_values(),
        warnings=warnings,
        reused_boxes=reused,
    )


def _check_covers(reference, measured, step_s):
    """CosimError unless the measured response covers the command's whole time grid (to half a
    step: a record sampled differently is interpolated onto the grid, held at its ends)."""
    if measured is None:
        return
    t = master.grid(reference, step_s)
    slack = 0.5 * step_s + 1e-9 * max(1.0, abs(t[-1]))
    if measured.time_s[0] > t[0] + slack or measured.time_s[-1] < t[-1] - slack:
        raise CosimError(f"the measured response covers {measured.time_s[0]:g}-{measured.time_s[-1]:g} s, "
                         f"shorter than the command's {t[0]:g}-{t[-1]:g} s")


def _finish(plant_spec, *finish):
    """:func:`finish_on` on a plant opened for it (and closed)."""
    plant = plant_spec.open()
    try:
        return finish_on(plant, *finish)
    finally:
        plant.close()


def finish_on(plant, reference, measured, options, end, cost, bounds, active):
    """The winner's history and the curvature at it, on an opened plant; returns ``(history,
    sigma, simulations)``. The boxes report costs only, so the history is flown again here."""
    objective = Objective(plant, reference, measured, options)
    history = objective.history(end)
    if cost is None:  # the best reachable point of an infeasible fit: not run in any box
        cost = objective(end)
    sigma = curvature_uncertainty(objective, end, cost, history.time_s.size, bounds, active, options.free)
    # the history's re-run and the curvature's simulations
    return history, sigma, 1 + objective.simulations
