"""The resident worker (cosim.executor.Resident), the serial rule (cosim.fit.auto_workers), the
Bode figure drawn beside (cosim.cli.fitloop.draw_beside) and cosim fit's fast exit."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli.fitloop import draw_beside
from cosim.errors import CosimError
from cosim.executor import OK, Resident, run_jobs
from cosim.fit import PARALLEL_FROM_S, auto_workers

ROOT = Path(__file__).resolve().parents[1]
_POISONED = []


class Opened:
    """A resource's opened side: which process opened it, and how many times it was used."""

    def __init__(self):
        self.pid, self.uses = os.getpid(), 0

    def close(self):
        pass


class Resource:
    def open(self):
        return Opened()


def use(opened, x):
    opened.uses += 1
    return opened.pid, opened.uses, x * x


def poison(opened):
    _POISONED.append(True)
    return os.getpid()


def crash_if_poisoned(opened, x):
    if _POISONED:
        import faulthandler

        faulthandler.disable()
        os.kill(os.getpid(), signal.SIGSEGV)
    return os.getpid(), x


def refuse(opened):
    raise CosimError("refused here")


def test_a_resident_keeps_its_resource_open_for_calls_and_jobs():
    with Resident(Resource()) as r:
        pid, uses, _ = r.call("first", use, 2)
        assert uses == 1 and pid != os.getpid()
        out = sorted(o.value for o in run_jobs(use, [(x,) for x in range(4)], resource=Resource(), isolate=True,
                                               resident=r))
        # every job ran in the resident, on the one resource it opened, in the order given
        assert [(p, u) for p, u, _ in out] == [(pid, n) for n in (2, 3, 4, 5)]
        assert r.alive and r.call("after", use, 3) == (pid, 6, 9)


def test_answers_come_in_order_and_an_exception_is_raised_in_the_caller():
    with Resident(Resource()) as r:
        r.submit(use, 1)
        r.submit(use, 2)
        assert r.result("one")[2] == 1 and r.result("two")[2] == 4
        with pytest.raises(CosimError, match="refused here"):
            r.call("refusing", refuse)
        assert r.alive


def test_a_call_submitted_and_not_waited_for_is_answered_before_the_next_call():
    with Resident(Resource()) as r:
        r.submit(use, 5)  # a warm-up nobody waits for
        assert r.call("next", use, 6)[1:] == (2, 36)


def test_a_crash_in_a_resident_is_one_line_and_it_is_gone():
    r = Resident(Resource())
    r.call("poisoning", poison)
    with pytest.raises(CosimError) as exc:
        r.call("the winner's re-run", crash_if_poisoned, 1)
    assert str(exc.value).startswith("the winner's re-run: the worker process crashed (signal 11")
    assert not r.alive
    r.close()


def test_a_job_that_crashes_the_resident_runs_again_in_a_fresh_process():
    with Resident(Resource()) as r:
        resident_pid = r.call("poisoning", poison)
        out = list(run_jobs(crash_if_poisoned, [(1,), (2,)], resource=Resource(), isolate=True, resident=r))
        assert sorted(o.value[1] for o in out) == [1, 2] and all(o.status == OK for o in out)
        assert resident_pid not in {o.value[0] for o in out} and not r.alive


def test_small_fits_run_serially_and_large_ones_on_every_core():
    assert auto_workers(64, 3272, cores=2) == 1  # quick-hop level 3: about 0.6 s of boxes
    assert auto_workers(1, 10, cores=8) == 1
    assert auto_workers(64, 20000, cores=2) == 2
    assert auto_workers(4096, 20000, cores=4) == 4
    # one more worker for every further PARALLEL_FROM_S of estimated work
    from cosim.fit import BOX_STEP_S

    steps = int(2.5 * PARALLEL_FROM_S / (64 * BOX_STEP_S))
    assert auto_workers(64, steps, cores=16) == 3


def _draw_text(path, text):
    Path(path).write_text(text)


@pytest.mark.parametrize("threads", [1, 2], ids=["forked", "here"])
def test_draw_beside_writes_in_a_child_and_says_its_error_here(tmp_path, monkeypatch, threads):
    import threading

    # another thread alive (a test runner's, a dask client's): drawn in this process instead
    monkeypatch.setattr(threading, "active_count", lambda: threads)
    join = draw_beside(_draw_text, tmp_path / "a.txt", "drawn")
    join()
    assert (tmp_path / "a.txt").read_text() == "drawn"
    join = draw_beside(_draw_text, tmp_path / "missing" / "b.txt", "never")
    with pytest.raises(OSError) as exc:
        join()
    assert "b.txt" in str(exc.value.filename)


@pytest.mark.slow
def test_cosim_fit_as_a_process_ends_at_once_with_everything_written(tmp_path, pitch_fmu):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "cosim", "fit", "--fmu", str(pitch_fmu), "--reference",
                           str(ROOT / "cosim" / "data" / "demo_reference.csv"), "--splits", "1", "--out", str(out)],
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.rstrip().endswith("bode.png")  # stdout flushed before the process ended
    fit = json.loads((out / "fit.json").read_text())
    assert fit["simulations"] > 0
    assert {p.name for p in out.iterdir()} >= {"fit.json", "history.csv", "comparison.png", "bode.png"}
    assert not (out / ".cosim.lock").exists()
