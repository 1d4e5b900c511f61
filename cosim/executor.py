"""Where independent jobs run: here, in local worker processes, or on a dask.distributed cluster.

One executor for the fit's boxes and the study's cases. :func:`run_jobs` calls
``fn(*head, *common, *job)`` for every ``job`` of a list and yields an :class:`Outcome` per job
as it finishes (in the order they finish; ``Outcome.index`` says which job it is):

- **serial**: in this process, one after the other;
- **processes**: in local worker processes that this module starts and keeps handles to.
  A worker answers its jobs in the order given, so a worker that dies is known to have died
  on the first job it had not answered (the ones queued behind it go back to the queue).
  A job that kills a worker which had run other jobs before it (native state left behind by
  an earlier job may be what crashed it) runs once more alone in a fresh process; only a job
  that also crashes a fresh process is lost, as :data:`CRASHED`. When the deadline passes,
  or the caller stops iterating (an interrupt), every worker still running is killed. With
  ``sim_timeout_s``, a worker whose simulation runs longer than that (an FMU whose doStep
  never returns) is killed and its job ends as :data:`HUNG` (:mod:`cosim.watchdog`);
- **dask**: on a dask.distributed cluster (:mod:`cosim.cluster`); a lost worker fails the
  jobs it held.

``resource`` (for the fit: a :class:`cosim.plant.PlantSpec`) is opened once per worker, with its
``open()``, and passed as ``head``; each worker holds its own instance (an FMU instance is not
shared between processes) and closes it when it stops. A :class:`Lent` resource is one opened
already, in this process: serial jobs take it as it is, and it stays open for its owner.

Example
-------
>>> [o.value for o in run_jobs(pow, [(2, 3), (3, 2)])]
[8, 9]
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from collections import deque
from multiprocessing import connection

from cosim.cluster import CONNECT_TIMEOUT_S, connect, remaining
from cosim.errors import CosimError
from cosim.jobs import CRASHED, HUNG, OK, STOPPED, Lent, Outcome

__all__ = ["Outcome", "Lent", "run_jobs", "mode", "run_isolated", "Resident", "mp_context", "default_workers", "connect",
           "OK", "CRASHED", "STOPPED", "HUNG", "CONNECT_TIMEOUT_S"]

def mp_context():
    """A multiprocessing context: fork where it is safe, spawn elsewhere.

    fork starts a worker in milliseconds with everything imported and numba-compiled. It is
    safe for our workers because the parent holds no FMU open while they run; with other
    threads alive (a dask client, a progress monitor) a forked child can inherit a held lock,
    so then, and off Linux, spawn is used.
    """
    method = "fork" if sys.platform.startswith("linux") and threading.active_count() == 1 else "spawn"
    return multiprocessing.get_context(method)


def default_workers():
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_isolated(what, fn, *args, sim_timeout_s=None):
    """``fn(*args)`` in a fresh worker process, so that native code that crashes its process
    (an FMU's segfault) fails this call with a one-line CosimError instead of killing ours, and
    a simulation that hangs past ``sim_timeout_s`` (s) is killed.
    An exception that ``fn`` raises is raised here."""
    for outcome in run_jobs(fn, [args], isolate=True, fresh=True, sim_timeout_s=sim_timeout_s):
        if outcome.status == CRASHED:
            raise CosimError(f"{what}: the worker process crashed ({outcome.reason}; the FMU may have crashed it)")
        if outcome.status == HUNG:
            raise CosimError(f"{what}: {outcome.reason}")
        return outcome.value
    raise CosimError(f"{what}: the worker process did not answer")  # pragma: no cover - no deadline here


def run_jobs(fn, jobs, *, common=(), resource=None, workers=1, scheduler=None, deadline=None, isolate=False,
             fresh=False, sim_timeout_s=None, resident=None):
    """Run ``fn(*head, *common, *job)`` for every job; yield an :class:`Outcome` as each ends.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled for spawned and dask workers).
    jobs : sequence of tuples
        Each job's own arguments.
    common : tuple
        Arguments shared by every job, sent once per worker process.
    resource : object with ``open()``, optional
        Opened once per worker (and once here when serial); the opened object, which must have
        ``close()``, is ``fn``'s first argument. Without it there is no head argument.
    workers : int
        Local worker processes at most (capped at the number of jobs).
    scheduler : str or distributed.Client, optional
        A dask.distributed scheduler address (or client): the jobs run on that cluster.
    deadline : float, optional
        A :func:`time.monotonic` time: no job starts after it, and the jobs still running then
        are stopped and yielded as :data:`STOPPED` (serial jobs cannot be stopped: the ones not
        started are left out). The caller knows what is missing from the indices yielded.
    isolate : bool
        Local processes even for one worker or one job, so that a crash never reaches here.
    fresh : bool
        Every job in a process of its own (nothing a job leaves behind reaches another).
    sim_timeout_s : float, optional
        Wall-clock limit (s) of one simulation (:func:`cosim.master.simulate`) in a local
        worker: past it the worker is killed and the job yielded as :data:`HUNG`, the jobs
        queued behind it going to other workers. Serial and dask jobs are not watched.
    resident : Resident, optional
        A worker holding ``resource`` open: the first local worker; it outlives the jobs.

    Yields
    ------
    Outcome
        An exception ``fn`` raises is raised here instead, after the workers are stopped.
        The answer is a generator: a caller that stops iterating early (an interrupt raised in
        its own loop body) calls its ``close()``, which kills the workers still running at once.
    """
    jobs = list(jobs)
    where = mode(len(jobs), workers, scheduler, isolate, fresh)
    if isinstance(resource, Lent) and (where != "serial" or resident is not None):
        raise ValueError("a lent resource is open in this process: its jobs run here, one after another")
    if not jobs:
        return _serial(fn, jobs, common, resource, deadline)  # a generator too: close() works on every answer
    if where == "dask":
        from cosim.cluster import run_on_cluster

        return run_on_cluster(fn, jobs, common, resource, deadline, scheduler)
    if where == "processes" or (resident is not None and resident.alive and where == "serial"):
        return _processes(fn, jobs, common, resource, deadline, max(1, min(int(workers), len(jobs))), fresh,
                          sim_timeout_s, resident)
    return _serial(fn, jobs, common, resource, deadline)


def mode(n_jobs, workers=1, scheduler=None, isolate=False, fresh=False):
    """Where :func:`run_jobs` runs ``n_jobs`` jobs with these settings: ``"serial"``,
    ``"processes"`` or ``"dask"``."""
    if scheduler is not None:
        return "dask"
    if isolate or fresh or (workers > 1 and n_jobs > 1):
        return "processes"
    return "serial"


def _passed(deadline):
    return deadline is not None and time.monotonic() > deadline


def _serial(fn, jobs, common, resource, deadline):
    opened = None
    try:
        for index, job in enumerate(jobs):
            if _passed(deadline):
                return
            if resource is not None and opened is None:
                opened = resource.open()
            head = () if resource is None else (opened,)
            yield Outcome(index, OK, fn(*head, *common, *job))
    finally:
        if opened is not None and not isinstance(resource, Lent):
            opened.close()


# -- local worker processes -------------------------------------------------------------------

class RemoteTraceback(Exception):
    """The traceback of an exception raised in a worker process (its ``__cause__`` here)."""

    def __str__(self):
        return self.args[0]


def _worker_main(conn, fn, common, resource, board=None):
    """A worker: take ``(index, job)`` messages until ``None``, answer ``(index, ok, payload)``;
    a message ``(index, job, fn, common)`` runs that function from then on (a :class:`Resident`)."""
    # an interrupt at the terminal reaches every process of the group: the parent decides;
    # a SIGTERM ends a worker at once (the parent's own handler, inherited by fork, is not ours)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if board is not None:
        from cosim import watchdog

        watchdog.install(board)
    opened = None
    try:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                return  # the parent is gone
            if message is None:
                return
            index, job, *call = message
            if call:
                fn, common = call
            try:
                if resource is not None and opened is None:
                    opened = resource.open()
                head = () if resource is None else (opened,)
                reply = (index, True, fn(*head, *common, *job))
            except Exception as exc:  # noqa: BLE001 - raised again in the parent
                reply = (index, False, (_portable(exc), traceback.format_exc()))
            try:
                conn.send(reply)
            except Exception as exc:  # noqa: BLE001 - a value that does not pickle
                conn.send((index, False, (RuntimeError(f"{type(exc).__name__}: {exc}"), traceback.format_exc())))
    finally:
        if opened is not None:
            opened.close()


def _portable(exc):
    """``exc`` if it survives pickling both ways (the parent must be able to rebuild it),
    else a RuntimeError with its text."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001 - any exception class whose arguments do not round-trip
        return RuntimeError(f"{type(exc).__name__}: {exc}")


#: Jobs queued at a reusable worker: the one it runs and the next, so that it never waits
#: for this process to wake up between two jobs (on a loaded machine that costs a time slice).
_DEPTH = 2


class _Worker:
    """One worker process and the pipe to it; ``queue`` holds the jobs given to it and not yet
    answered, in order: the first is the one it runs."""

    def __init__(self, ctx, fn, common, resource, single, watched=False, kept=False):
        self.conn, child = ctx.Pipe()
        self.using = (fn, common)
        self.kept = kept  # a Resident's: outlives the run_jobs that use it
        # the watchdog's board (cosim.watchdog): when the worker's simulation started, and where
        self.board = ctx.RawArray("d", 3) if watched else None
        self.proc = ctx.Process(target=_worker_main, args=(child, fn, common, resource, self.board))
        self.proc.start()
        # the parent's copy of the child's end closed: the worker's death reads as end of file
        child.close()
        self.single = single
        self.queue = deque()
        self.answered = 0

    def give(self, index, job, fn=None, common=()):
        """Queue ``job``; with ``fn``, the worker runs ``fn(*head, *common, *job)`` from now on."""
        self.queue.append((index, job))
        message = (index, job)
        if fn is not None and (fn is not self.using[0] or common is not self.using[1]):
            message, self.using = (index, job, fn, common), (fn, common)
        try:
            self.conn.send(message)
        except OSError:
            pass  # the worker is gone: the end of file it left is read like any other death

    def stop(self):
        """Ask an idle worker to end (it closes its resource)."""
        try:
            self.conn.send(None)
        except OSError:
            pass

    def kill(self):
        if self.proc.is_alive():
            self.proc.kill()

    def reap(self, timeout=5.0):
        """Wait for the process to end (kill it past ``timeout``); its exit code."""
        self.proc.join(timeout)
        if self.proc.exitcode is None:
            self.proc.kill()
            self.proc.join()
        self.conn.close()
        return self.proc.exitcode


def _how(exitcode):  # how a worker's process ended
    return f"signal {-exitcode}" if exitcode < 0 else f"exit status {exitcode}"


def _processes(fn, jobs, common, resource, deadline, workers, fresh, sim_timeout_s=None, resident=None):
    watch = None
    if sim_timeout_s is not None:
        from cosim.watchdog import Watch

        watch = Watch(sim_timeout_s)
    ctx = mp_context()
    pending = deque(enumerate(jobs))
    retry = deque()  # jobs whose worker died after running others: alone, in a fresh process
    live, ended = [], []
    if resident is not None and resident.alive:
        live.append(resident.worker)  # the first worker, ready with its resource open

    def end(w):
        live.remove(w)
        if not w.kept:  # a resident's stays for its next calls
            w.stop()
            ended.append(w)

    try:
        while pending or retry or any(w.queue for w in live):
            if _passed(deadline):
                for w in live:
                    if w.queue:
                        w.kill()
                        if w.queue[0][0] >= 0:  # not a resident's own call (index -1)
                            yield Outcome(w.queue[0][0], STOPPED)
                return
            for w in list(live):
                if not w.queue and (w.single or not pending):  # make room for a fresh one
                    end(w)
            while len(live) < workers and (pending or retry):
                w = _Worker(ctx, fn, common, resource, single=bool(retry) or fresh, watched=sim_timeout_s is not None)
                live.append(w)
                w.give(*(retry or pending).popleft(), fn, common)
            for w in live:
                # a second job queued only while there is work for every worker, so that the
                # last jobs do not wait behind another while a worker is idle; a lone worker
                # gets them all (it never waits for this process, busy elsewhere, to wake up)
                depth = _DEPTH if workers > 1 else len(jobs)
                while not w.single and pending and (not w.queue or len(w.queue) < depth and len(pending) >= workers):
                    w.give(*pending.popleft(), fn, common)
            busy = {w.conn: w for w in live if w.queue}
            wait_s = remaining(deadline)
            if watch is not None:
                wait_s = watch.wake_in() if wait_s is None else min(wait_s, watch.wake_in())
            ready = connection.wait(list(busy), timeout=wait_s)
            if watch is not None:
                for w in busy.values():
                    reason = "" if w.conn in ready else watch.stuck(w.board, w.conn.poll)
                    if reason:
                        watch.forget(w.board)
                        w.kill()
                        live.remove(w)
                        w.reap()
                        stuck = w.queue.popleft()
                        pending.extendleft(reversed(w.queue))  # given to it, not started: as before
                        if stuck[0] >= 0:
                            yield Outcome(stuck[0], HUNG, reason=reason)
                ready = [c for c in ready if busy[c] in live]
            for conn in ready:
                w = busy[conn]
                try:
                    index, ok, payload = conn.recv()
                except (EOFError, OSError):
                    live.remove(w)
                    code = w.reap()
                    crashed = w.queue.popleft()
                    pending.extendleft(reversed(w.queue))  # given to it, not started: as before
                    if crashed[0] < 0:
                        continue  # a resident died in a call of its own: its jobs go to others
                    if w.answered and not w.single:
                        retry.append(crashed)
                    else:
                        yield Outcome(crashed[0], CRASHED, reason=_how(code))
                    continue
                w.queue.popleft()
                w.answered += 1
                if w.single:
                    end(w)
                if not ok:
                    exc, text = payload
                    raise exc from RemoteTraceback(text)
                if index >= 0:  # else a resident's own call submitted before the jobs, answered
                    yield Outcome(index, OK, payload)
    finally:
        # what still runs (a deadline, an exception, an interrupt) is killed; idle workers end
        for w in live:
            if w.queue:
                w.kill()
            elif not w.kept:
                w.stop()
        for w in live + ended:
            if w.queue or not w.kept:
                w.reap()


class Resident:
    """One worker process that keeps its ``resource`` open across calls and job lists.

    The command line runs every FMU call in a worker process (a crash takes only that process
    down). Instead of one process for the FMU's probe, one per worker for the boxes and one for
    the winner's re-run, each opening (extracting, validating, loading) the FMU again, a
    resident opens it once: for :meth:`call` and as the first worker of :func:`run_jobs`. A
    call that crashes it or hangs past ``sim_timeout_s`` is a one-line CosimError (as in
    :func:`run_isolated`); then, or after a deadline killed it, :attr:`alive` is False.
    Example: ``with Resident(None) as r: r.call("squaring", pow, 3, 2)`` gives 9.
    """

    def __init__(self, resource):
        self.worker = _Worker(mp_context(), None, (), resource, single=False, watched=True, kept=True)

    alive = property(lambda self: not self.worker.conn.closed and self.worker.proc.is_alive(),
                     doc="Whether the process runs and can take calls.")

    def submit(self, fn, *args):  # answered by result(), in order
        self.worker.give(-1, args, fn, ())

    def result(self, what, sim_timeout_s=None):
        """The answer to the oldest call not yet answered (an exception it raised is raised
        here); a crash or a hang is a CosimError ``"{what}: ..."``."""
        from cosim.watchdog import Watch

        w, watch = self.worker, None if sim_timeout_s is None else Watch(sim_timeout_s)
        while True:
            if not (watch is None or connection.wait([w.conn], timeout=watch.wake_in())):
                reason = watch.stuck(w.board, w.conn.poll)
                if reason:
                    w.kill()
                    w.reap()
                    raise CosimError(f"{what}: {reason}")
                continue
            try:
                _, ok, payload = w.conn.recv()
            except (EOFError, OSError):
                how = _how(w.reap())
                raise CosimError(f"{what}: the worker process crashed ({how}; the FMU may have crashed it)") from None
            w.queue.popleft()
            w.answered += 1
            if not ok:
                exc, text = payload
                raise exc from RemoteTraceback(text)
            return payload

    def call(self, what, fn, *args, sim_timeout_s=None):
        """``fn(*head, *args)`` in the resident process (:meth:`submit`, :meth:`result`)."""
        if not self.alive:
            raise CosimError(f"{what}: the worker process is gone")
        while self.worker.queue:  # calls submitted earlier and not waited for (a warm-up)
            self.result(what)
        self.submit(fn, *args)
        return self.result(what, sim_timeout_s)

    def close(self):
        """End the process (it closes its resource); a call still running is killed."""
        if not self.worker.conn.closed:
            self.worker.kill() if self.worker.queue else self.worker.stop()
            self.worker.reap()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()