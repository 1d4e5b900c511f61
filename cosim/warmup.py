"""A study's warm-up: what its parent readies before the cases fork (:func:`preload`), and the
helper processes that fill the idle core (:class:`Helper`).

A study on two cores leaves one core idle at its start (the parent readies what every case
needs, :func:`preload`, in one process) and at its end (the last case runs alone). Two
helpers use it:

- the **pre-build** (:func:`prebuild`), started first thing: the nonlinear FMU's GUID check
  (:func:`cosim.fly_study.current_fmu`: its sources are generated again to be hashed,
  0.3-0.4 s), whose answer the parent reads after preload; then the inverse simulations of the
  first cases, flown while the parent is still busy (:mod:`cosim.preflight`: one 1.0-1.3 s
  flight fits in that time); then each case's plant made and
  its FMU built into a scratch folder, in the order the cases will run
  (:func:`cosim.caseplant.case_plant` and :func:`cosim.caseplant.build_case_fmu`, what the
  case itself calls), so that each case finds every compiled object of its FMU in the object
  cache (:mod:`cosim.fmubuild.compiler`). The FMUs built are thrown away: only the cache is
  kept, and no result depends on it. The check runs at the study's priority (the parent
  waits for it), the builds at the lowest (``nice 19``: they take only CPU nothing else
  wants, so they never slow the parent's preload on a busy machine). It compiles without the
  cache's locks, so that no case ever waits for an object a starved process is compiling (it
  compiles its own), and it passes over a case whose own build has started;
- the **drawer** (:func:`drawer`), forked after preload at the lowest priority: each MTE's
  figures, its command and its flights on the nonlinear aircraft
  (:func:`cosim.study_figures.mte_figures`), drawn as soon as that MTE's cases are done, while the last cases run (:func:`early_figures`); one it
  has not drawn by the time the study wants it is drawn by the study itself.

A helper runs in a process group of its own, so that it and the compilers it starts are
killed together when the study ends (:meth:`Helper.close`, in a ``finally``: normally, on an
error, on an interrupt); on Linux it also dies with its parent, should that be killed.
"""

from __future__ import annotations

import gc
import os
import shutil
import signal
import tempfile
import time
from collections import deque
from pathlib import Path

__all__ = ["preload", "Helper", "prebuild", "checked_fmu", "drawer", "early_figures", "FIGURE_WAIT_S"]

#: How long (s) the study waits for the drawer's answer once it wants its figures (after its
#: last case): none. What the drawer has not drawn by then (starved at nice 19 while the last
#: cases ran) is drawn by the study itself, beside its other figures, on every core, which is
#: sooner than waiting for one figure and drawing the others after it.
FIGURE_WAIT_S = 0.0


def preload(engine="auto"):
    """Import what a case needs, and ready the compiled loop, in this process.

    The cases run in worker processes forked from this one: done here once, before the
    first fork, every worker starts with it (a few seconds of imports and numba's cache a case
    otherwise spends on its own). The results do not depend on it.
    """
    import importlib

    # each one is a module run_case imports (pandas: every case writes its histories with it)
    for name in ("cosim.crossover", "cosim.fit", "cosim.fmubuild", "cosim.heli.outputs", "cosim.heli.plants",
                 "cosim.inverse", "cosim.landscape", "cosim.results", "cosim.ripple", "cosim.trimchoice", "pandas"):
        importlib.import_module(name)
    from cosim.scipysignal import signal

    signal()  # every case's transfer function and ripple filter; without scipy.stats (0.4 s)
    import cosim.fmubuild
    cosim.fmubuild.preload()  # each case builds its plant FMU: pymoca, its parser and first parse
    cosim.inverse.default_model()  # the Lynx flight model: its data file's schema check is 0.4 s a case
    from cosim.figures import preload as ready_figures

    ready_figures()  # every case draws figures: matplotlib's first figure is readied here, once

    if engine != "fmpy":
        from cosim.compiled import preload as ready_loop

        ready_loop(2)  # the study's plant FMUs are FMI 2 with Float64 input and output
        from cosim.fly_loop import preload as ready_fly

        ready_fly()  # and so is the nonlinear FMU that every case's estimates fly (cosim.fly_study)
    # what is loaded now lives as long as the process: kept out of every collection a case makes
    # (no gc.collect first: it found some 70 unreachable objects of 275,000 for 0.14-0.24 s)
    gc.freeze()


def prebuild(runs, todos, options, ahead=2):
    """The pre-build :class:`Helper` of a study: the GUID check when the study finds its
    nonlinear FMU (``options.nonlinear_fmu`` None; :func:`checked_fmu` gives the answer), the
    inverse simulations of the cases to run (:func:`cosim.preflight.fly_ahead`: the first
    ``ahead``, those the workers start with, at the study's priority until :meth:`Helper.idle`),
    and the pre-build of every case to run when there is an object cache to fill
    (:func:`cosim.fmubuild.compiler.cache_dir`), all in the order the cases run; None when it
    has nothing to do. ``runs`` are the study's ``(folder, options, cases)``, ``todos`` the
    cases of each to run. The cases take the flights from :attr:`Helper.scratch`
    (:func:`cosim.preflight.use`)."""
    from cosim import mte
    from cosim.cases import case_dir_name, longest_first
    from cosim.fmubuild.compiler import cache_dir

    build = cache_dir() is not None
    jobs = [(*c, mte.axis_of(c[0]), opts.trim, str(Path(folder) / case_dir_name(*c)), k == 0, build)
            for k, ((folder, opts, _), todo) in enumerate(zip(runs, todos)) for c in longest_first(todo)]
    check = options.nonlinear_fmu is None
    if not (jobs or check):
        return None
    scratch = tempfile.mkdtemp(prefix="cosim-prebuild-")
    helper = Helper(_prebuild_main, jobs, options.aircraft, options.path_smoothing_s, check, int(ahead), scratch,
                    scratch=scratch)
    if check:
        helper.ask("fmu")
    return helper


def checked_fmu(helper):
    """The pre-build's answer of :func:`cosim.fly_study.current_fmu` (the FMU's path when it is
    current); None when it is stale or missing, or when the check failed there (the caller then
    builds, or fails, as without a helper)."""
    return helper.answer("fmu")


def drawer():
    """The drawer :class:`Helper`, at the lowest priority: it draws the figures it is asked
    for (:func:`early_figures`)."""
    return Helper(_draw_main, nice=19)


def early_figures(helper, out, cases, todo):
    """``(drawn, finished)``: ``finished(case)``, told of each case of ``todo`` that ends, asks
    the drawer ``helper`` for the MTE's figures (:func:`cosim.study_figures.mte_figures`, of
    all its ``cases`` in the study folder ``out``) once the last of them is done; ``drawn``
    maps those MTEs to a callable giving the names drawn, or None when the drawer failed or did
    not answer within :data:`FIGURE_WAIT_S` (then it is stopped: the caller draws them), for
    :func:`cosim.study_figures.draw_figures`."""
    drawn, waiting = {}, {}
    for case in todo:
        waiting.setdefault(case[0], set()).add(case)

    def finished(case):
        left = waiting.get(case[0])
        if helper is None or left is None:
            return
        left.discard(case)
        if not left:
            request = ("fly", str(out), case[0], tuple(lv for name, lv in cases if name == case[0]))
            helper.ask(request)
            drawn[case[0]] = lambda: helper.answer(request, timeout_s=FIGURE_WAIT_S)

    return drawn, finished


class Helper:
    """A helper process of the study (module docstring): ``target(conn, *args)`` in a process
    group of its own at niceness ``nice``, answering the requests sent to it in order.

    Parameters
    ----------
    target : callable
        A module-level function; ``conn`` is its end of the pipe.
    *args
        Its arguments.
    nice : int
        Niceness increment of the process (0: as the study's).
    scratch : str, optional
        A folder of the helper's, removed when it is closed.
    """

    def __init__(self, target, *args, nice=0, scratch=None):
        from cosim.executor import mp_context

        ctx = mp_context()
        self.scratch = scratch
        self._conn, child = ctx.Pipe()
        self._asked = deque()  # the requests whose answers are still to come, in order
        self._answers = {}
        self._proc = ctx.Process(target=_run, args=(target, child, nice, os.getpid(), *args), daemon=True)
        self._proc.start()
        child.close()
        try:  # here as in the child: whichever runs first, the group exists before any kill
            os.setpgid(self._proc.pid, self._proc.pid)
        except OSError:
            pass

    pid = property(lambda self: self._proc.pid, doc="The helper's process id (and its process group's).")

    def idle(self):
        """From now on the helper (and what it started) takes only CPU no one else wants (``nice 19``)."""
        try:
            os.setpriority(os.PRIO_PGRP, self.pid, 19)
        except (OSError, AttributeError):
            pass

    def ask(self, request):
        """Send ``request`` (a ``("fly", ...)`` request is sent; ``"fmu"`` is what it does first)."""
        if request != "fmu":
            try:
                self._conn.send(request)
            except OSError:
                return
        self._asked.append(request)

    def answer(self, request, timeout_s=None):
        """The answer to ``request``, waiting for it (at most ``timeout_s``: then the helper is
        closed); None when the helper is gone or failed at it."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while request not in self._answers:
            if not self._asked:
                return None
            wait_s = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                if not self._conn.poll(wait_s):
                    self.close()
                    return None
                ok, value = self._conn.recv()
            except (EOFError, OSError):
                self._asked.clear()
                return None
            self._answers[self._asked.popleft()] = value if ok else None
        return self._answers[request]

    def close(self):
        """Kill the helper and every process it started, and remove its scratch folder."""
        if self._conn.closed:
            return
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except OSError:  # the group is gone, or was never made: the process alone
            self._proc.kill()
        self._proc.join()
        # its compilers, killed too, are gone once the system has reaped them (moments)
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            try:
                os.killpg(self.pid, signal.SIGKILL)
            except OSError:
                break
            time.sleep(0.005)
        self._conn.close()
        self._asked.clear()
        if self.scratch is not None:
            shutil.rmtree(self.scratch, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _run(target, conn, nice, parent, *args):
    try:
        os.setpgid(0, 0)
    except OSError:
        pass
    _die_with(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides, and kills this group
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if nice:
        os.nice(nice)
    target(conn, *args)


def _prebuild_main(conn, jobs, aircraft, smoothing_s, check_fmu, ahead, scratch):
    from cosim.fmubuild.compiler import use_locks

    tempfile.tempdir = scratch  # the builds' temporary folders: removed with it, even if killed
    started = time.time()
    if check_fmu:
        from cosim.fly_study import current_fmu as check

        try:
            answer = (True, check(aircraft=aircraft))
        except Exception:  # noqa: BLE001 - the parent checks again, and fails as it would have
            answer = (False, None)
        conn.send(answer)
    # the check is work the parent waits for; so are the first cases' flights, on the core the
    # parent's preload leaves idle (it lowers this process with Helper.idle when the cases start)
    flights = [job for job in jobs if job[5]]
    for job in flights[:ahead]:
        _fly_ahead(job, scratch, smoothing_s, aircraft)
    # the rest is a head start on CPU no one wants
    os.nice(19)
    use_locks(False)  # no case waits on a lock held by a process that may get no CPU
    for k, (mte, level, axis, trim, case_dir, main, build) in enumerate(jobs):
        if main and k >= ahead:
            _fly_ahead(jobs[k], scratch, smoothing_s, aircraft)
        if build:
            _prebuild(mte, level, axis, trim, case_dir, aircraft=aircraft, scratch=scratch, started=started)


def _fly_ahead(job, scratch, smoothing_s, aircraft):
    from cosim.preflight import fly_ahead

    try:
        fly_ahead(scratch, job[0], job[1], smoothing_s, aircraft)
    except Exception:  # noqa: BLE001 - a head start only: the case flies (and fails) on its own
        pass


def _draw_main(conn):
    from cosim.cases import load_cases
    from cosim.study_figures import mte_figures

    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):
            return
        if request is None:
            return
        _, out_dir, mte, levels = request
        try:
            answer = (True, mte_figures(out_dir, load_cases(out_dir, [(mte, lv) for lv in levels])))
        except Exception:  # noqa: BLE001 - the parent draws them itself
            answer = (False, None)
        conn.send(answer)


def _prebuild(mte, level, axis, trim, case_dir, aircraft, scratch, started):
    """Build one case's plant FMU into the scratch folder, for the objects it leaves in the cache."""
    from cosim.caseplant import build_case_fmu, case_plant

    own = Path(case_dir) / "plant" / f"{axis}.json"
    try:
        if own.is_file() and own.stat().st_mtime >= started:
            return  # the case is building its own: what this would compile, it compiles
    except OSError:
        pass
    folder = Path(scratch) / Path(case_dir).name
    try:
        made = case_plant(mte, level, axis, trim, aircraft)
        build_case_fmu(made.plant, axis, folder)
    except Exception:  # noqa: BLE001 - a head start only: the case builds (and fails) on its own
        pass
    shutil.rmtree(folder, ignore_errors=True)


def _die_with(parent):
    """End this process when ``parent`` ends (Linux: the kernel's parent-death signal)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # it ended before the signal was asked for
        raise SystemExit(0)
