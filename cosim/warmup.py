"""A study's warm-up: what its parent readies before the cases fork (:func:`preload`), and the
helper process that fills the idle core (:class:`Helper`).

A study on two cores leaves one core idle at its start (the parent readies what every case
needs, :func:`preload`, in one process), and at its end (the last case runs alone). A
:class:`Helper`, started first thing (:func:`start_helper`), uses that core for three things:

1. the nonlinear FMU's GUID check (:func:`cosim.fly_study.current_fmu`: its sources are
   generated again to be hashed, 0.3-0.4 s), at normal priority, while the parent readies;
   the parent reads the answer when it needs it;
2. then, at the lowest priority (``nice 19``: it takes only CPU nothing else wants), the
   background pre-build: each case's plant made and its FMU built into a scratch folder,
   in the order the cases will run (:func:`cosim.caseplant.case_plant` and
   :func:`cosim.caseplant.build_case_fmu`, what the case itself calls), so that each case
   finds every compiled object of its FMU in the object cache (:mod:`cosim.fmubuild.compiler`;
   a case that wants an object being compiled waits for it on its lock). The FMUs built are
   thrown away: only the cache is kept, and no result depends on it. A case whose own build
   has started (its ``plant/<axis>.json`` is newer than the helper) is passed over;
3. each MTE's figure of flights on the nonlinear aircraft (:func:`cosim.fly_study.figures`),
   drawn as soon as that MTE's cases are done, while the last cases run
   (:meth:`Helper.fly_figures`, :func:`early_figures`).

The helper runs in a process group of its own, so that it and the compilers it starts are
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

__all__ = ["preload", "Helper", "start_helper", "early_figures"]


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


def start_helper(runs, todos, options):
    """The study's :class:`Helper`: the GUID check when the study finds its nonlinear FMU
    (``options.nonlinear_fmu`` None), and the pre-build of every case to run, in the order
    they run, when there is an object cache to fill (:func:`cosim.fmubuild.compiler.cache_dir`);
    None when it has nothing to do. ``runs`` are the study's ``(folder, options, cases)``,
    ``todos`` the cases of each to run."""
    from cosim import mte
    from cosim.cases import case_dir_name, longest_first
    from cosim.fmubuild.compiler import cache_dir

    jobs = [(*c, mte.axis_of(c[0]), opts.trim, str(Path(folder) / case_dir_name(*c)))
            for (folder, opts, _), todo in zip(runs, todos) for c in longest_first(todo)] if cache_dir() else []
    check = options.nonlinear_fmu is None
    return Helper(jobs, options.aircraft, check) if jobs or check else None


def early_figures(helper, out, cases, todo):
    """``(drawn, finished)``: ``finished(case)``, told of each case of ``todo`` that ends, asks
    the ``helper`` for the MTE's figure of flights (:func:`cosim.fly_study.figures`, of all its
    ``cases`` in the study folder ``out``) once the last of them is done; ``drawn`` maps those
    MTEs to the helper's answer (for :func:`cosim.report.draw_figures`)."""
    drawn, waiting = {}, {}
    for case in todo:
        waiting.setdefault(case[0], set()).add(case)

    def finished(case):
        left = waiting.get(case[0])
        if helper is None or left is None:
            return
        left.discard(case)
        if not left:
            drawn[case[0]] = helper.fly_figures(out, case[0], [lv for name, lv in cases if name == case[0]])

    return drawn, finished


class Helper:
    """The study's helper process (module docstring).

    Parameters
    ----------
    jobs : sequence of tuples
        The cases to pre-build, in the order they run: ``(mte, level, axis, trim, case_dir)``.
    aircraft : str, optional
        The flight model's data file of every case (None: the Lynx).
    check_fmu : bool
        Run the nonlinear FMU's GUID check (:meth:`current_fmu` answers it).
    """

    def __init__(self, jobs, aircraft=None, check_fmu=True):
        from cosim.executor import mp_context

        self.scratch = tempfile.mkdtemp(prefix="cosim-prebuild-")
        ctx = mp_context()
        self._conn, child = ctx.Pipe()
        self._asked = deque()  # what the answers still to come answer, in order
        if check_fmu:
            self._asked.append("fmu")
        self._proc = ctx.Process(target=_main, args=(child, list(jobs), aircraft, check_fmu, self.scratch, os.getpid()),
                                 daemon=True)
        self._proc.start()
        child.close()
        try:  # here as in the child: whichever runs first, the group exists before any kill
            os.setpgid(self._proc.pid, self._proc.pid)
        except OSError:
            pass
        self._answers = {}

    def _answer(self, what):
        """The answer to request ``what`` (the answers come in the order asked); None when
        the helper is gone or failed at it."""
        while what not in self._answers:
            if not self._asked:
                return None
            try:
                ok, value = self._conn.recv()
            except (EOFError, OSError):
                self._asked.clear()
                return None
            self._answers[self._asked.popleft()] = value if ok else None
        return self._answers[what]

    pid = property(lambda self: self._proc.pid, doc="The helper's process id (and its process group's).")

    def current_fmu(self):
        """The helper's answer of :func:`cosim.fly_study.current_fmu` (the FMU's path when it is
        current); None when it is stale or missing, or when the check failed there (the caller
        then builds, or fails, as without a helper)."""
        return self._answer("fmu")

    def fly_figures(self, out_dir, mte, levels):
        """Ask the helper to draw ``mte``'s :func:`cosim.fly_study.figures` from its cases'
        folders in ``out_dir`` (``levels``); returns a callable that gives the names written
        (waiting for them), or None when the helper failed (the caller draws them itself)."""
        request = ("fly", str(out_dir), mte, tuple(int(lv) for lv in levels))
        try:
            self._conn.send(request)
        except OSError:
            return lambda: None
        self._asked.append(request)
        return lambda: self._answer(request)

    def close(self):
        """Kill the helper and every process it started, and remove its scratch folder."""
        try:
            os.killpg(self._proc.pid, signal.SIGKILL)
        except OSError:  # the group is gone, or was never made: the process alone
            self._proc.kill()
        self._proc.join()
        # its compilers, killed too, are gone once the system has reaped them (moments)
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            try:
                os.killpg(self._proc.pid, signal.SIGKILL)
            except OSError:
                break
            time.sleep(0.005)
        self._conn.close()
        shutil.rmtree(self.scratch, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _main(conn, jobs, aircraft, check_fmu, scratch, parent):
    try:
        os.setpgid(0, 0)
    except OSError:
        pass
    _die_with(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides, and kills this group
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    tempfile.tempdir = scratch  # the builds' temporary folders: removed with it, even if killed
    started = time.time()
    if check_fmu:
        from cosim.fly_study import current_fmu

        try:
            answer = (True, current_fmu(aircraft=aircraft))
        except Exception:  # noqa: BLE001 - the parent checks again, and fails as it would have
            answer = (False, None)
        conn.send(answer)
    os.nice(19)
    for job in jobs:
        while conn.poll():  # a figure asked for: the cases it needs are done, the pre-build waits
            if not _serve(conn):
                return
        _prebuild(*job, aircraft=aircraft, scratch=scratch, started=started)
    while _serve(conn):
        pass


def _serve(conn):
    """Answer one request; False when the parent is done (or gone)."""
    try:
        request = conn.recv()
    except (EOFError, OSError):
        return False
    if request is None:
        return False
    _, out_dir, mte, levels = request
    try:
        from cosim.cases import load_cases
        from cosim.fly_study import figures

        answer = (True, figures(out_dir, load_cases(out_dir, [(mte, lv) for lv in levels])))
    except Exception:  # noqa: BLE001 - the parent draws them itself
        answer = (False, None)
    conn.send(answer)
    return True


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
