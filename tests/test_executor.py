"""The executor shared by the fit and the study: serial, local processes, crashes, deadlines."""

import os
import re
import signal
import time

import pytest

from cosim.errors import CosimError
from cosim.executor import CRASHED, OK, STOPPED, Lent, mode, run_isolated, run_jobs

_POISONED = []


def square(x):
    return x * x


def crash_or_square(x):
    if x == 3:
        import faulthandler

        faulthandler.disable()  # pytest's dump of the dying child is noise here
        os.kill(os.getpid(), signal.SIGSEGV)
    return x * x


def poison_then_check(what):
    """``poison`` leaves this process in a state in which ``check`` crashes it (as an FMU
    left broken by one box can crash the next box's reset)."""
    if what == "poison":
        _POISONED.append(True)
    elif _POISONED:
        import faulthandler

        faulthandler.disable()
        os.kill(os.getpid(), signal.SIGSEGV)
    return os.getpid()


def pid_then_sleep(path, seconds):
    with open(path, "a") as f:
        f.write(f"{os.getpid()}\n")
    time.sleep(seconds)
    return os.getpid()


def refuse(x):
    raise CosimError(f"job {x} refused")


class Counter:
    """A resource: opened once per worker; its close leaves a file behind."""

    def __init__(self, folder):
        self.folder = str(folder)

    def open(self):
        return _Opened(self.folder)


class _Opened:
    def __init__(self, folder):
        self.folder, self.pid, self.uses = folder, os.getpid(), 0

    def close(self):
        open(os.path.join(self.folder, f"closed-{self.pid}"), "w").close()


def use(opened, x):
    opened.uses += 1
    return opened.pid, opened.uses, x


def gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def by_index(outcomes):
    return {o.index: o for o in outcomes}


def test_where_the_jobs_run():
    assert mode(8) == "serial" and mode(1, workers=4) == "serial"
    assert mode(8, workers=2) == "processes" and mode(1, isolate=True) == "processes"
    assert mode(8, workers=2, scheduler="tcp://x:8786") == "dask"


def test_serial_and_processes_give_the_same_values():
    jobs = [(x,) for x in range(7)]
    serial = by_index(run_jobs(square, jobs))
    local = by_index(run_jobs(square, jobs, workers=3))
    assert {i: o.value for i, o in serial.items()} == {i: o.value for i, o in local.items()} == {i: i * i for i in range(7)}
    assert all(o.status == OK for o in local.values())


@pytest.mark.parametrize("workers", [1, 2])
def test_a_crash_loses_only_the_job_that_crashes(workers):
    # with one worker, the jobs queued behind the one that crashes run in the next worker
    out = by_index(run_jobs(crash_or_square, [(x,) for x in range(6)], workers=workers, isolate=True))
    assert sorted(out) == list(range(6))
    assert out[3].status == CRASHED and out[3].reason == "signal 11"
    assert {i: o.value for i, o in out.items() if i != 3} == {i: i * i for i in range(6) if i != 3}


def test_a_job_that_crashes_a_used_worker_runs_again_in_a_fresh_process():
    # one worker: "check" runs after "poison" in the same process, crashes it, and is run again
    # alone in a fresh process, where it succeeds
    out = by_index(run_jobs(poison_then_check, [("poison",), ("check",)], workers=1, isolate=True))
    assert out[0].status == out[1].status == OK
    assert out[0].value != out[1].value != os.getpid()


def test_fresh_runs_every_job_in_a_process_of_its_own():
    out = by_index(run_jobs(poison_then_check, [("poison",), ("check",), ("check",)], workers=1, fresh=True))
    assert all(o.status == OK for o in out.values())
    assert len({o.value for o in out.values()}) == 3


@pytest.mark.slow  # waits out an 8 s deadline
def test_the_deadline_kills_what_runs(tmp_path):
    pids = tmp_path / "pids"
    t0 = time.monotonic()
    out = list(run_jobs(pid_then_sleep, [(str(pids), 0.0), (str(pids), 60.0)], workers=2,
                        deadline=time.monotonic() + 8.0))
    assert time.monotonic() - t0 < 40
    assert sorted(o.status for o in out) == [OK, STOPPED]
    assert [o.index for o in out if o.status == STOPPED] == [1]
    assert all(gone(int(p)) for p in pids.read_text().split())


def test_stopping_early_kills_what_runs(tmp_path):
    # the caller stops iterating (an interrupt): the worker still running is killed at once
    pids = tmp_path / "pids"
    runs = run_jobs(pid_then_sleep, [(str(pids), 0.0), (str(pids), 60.0)], workers=2)
    first = next(runs)
    t0 = time.monotonic()
    runs.close()
    assert first.index == 0 and time.monotonic() - t0 < 10
    assert all(gone(int(p)) for p in pids.read_text().split())


@pytest.mark.parametrize("kwargs", [{}, {"workers": 2}])
def test_an_exception_in_a_job_is_raised_here(kwargs):
    # with two workers either job may be the first to fail
    with pytest.raises(CosimError, match="job [01] refused"):
        list(run_jobs(refuse, [(0,), (1,)], **kwargs))


@pytest.mark.parametrize("kwargs", [{}, {"workers": 2}, {"workers": 1, "fresh": True}])
def test_the_resource_is_opened_once_per_worker_and_closed(tmp_path, kwargs):
    out = list(run_jobs(use, [(x,) for x in range(6)], resource=Counter(tmp_path), **kwargs))
    assert sorted(o.value[2] for o in out) == list(range(6))
    pids = {o.value[0] for o in out}
    per_worker = {pid: sorted(o.value[1] for o in out if o.value[0] == pid) for pid in pids}
    for uses in per_worker.values():  # one instance per worker, used for each of its jobs in turn
        assert uses == list(range(1, len(uses) + 1))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"closed-{pid}" for pid in pids)
    if kwargs.get("fresh"):
        assert len(pids) == 6
    elif kwargs:
        assert 1 <= len(pids) <= 2 and os.getpid() not in pids
    else:
        assert pids == {os.getpid()}


def test_a_lent_resource_serves_every_serial_job_and_stays_open(tmp_path):
    opened = _Opened(tmp_path)
    out = list(run_jobs(use, [(x,) for x in range(4)], resource=Lent(opened)))
    assert [o.value for o in out] == [(os.getpid(), k + 1, k) for k in range(4)]  # one instance, in turn
    assert opened.uses == 4 and list(tmp_path.iterdir()) == []  # not closed: its owner closes it
    with pytest.raises(ValueError, match="lent"):
        run_jobs(use, [(0,), (1,)], resource=Lent(opened), workers=2)


def test_run_isolated_turns_a_crash_into_one_line():
    assert run_isolated("squaring", crash_or_square, 4) == 16
    with pytest.raises(CosimError, match=re.escape("squaring: the worker process crashed (signal 11; ")):
        run_isolated("squaring", crash_or_square, 3)
    with pytest.raises(CosimError, match="job 5 refused"):
        run_isolated("refusing", refuse, 5)


class _Odd(Exception):
    def __init__(self, a, b):  # pickles, but does not unpickle: the arguments do not round-trip
        super().__init__(f"{a} and {b}")


def raise_odd():
    raise _Odd(1, 2)


def test_an_exception_that_cannot_travel_arrives_as_its_text():
    with pytest.raises(RuntimeError, match="_Odd: 1 and 2"):
        list(run_jobs(raise_odd, [()], isolate=True))
