"""One command's run: its temporary folder, and a clean way out on every signal.

Every temporary file of a command (the FMUs its workers extract, a study's builds) is made
under one folder of its own, ``cosim-XXXX`` in the system's temporary folder: ``TMPDIR`` and
:data:`tempfile.tempdir` point there for the command and every process it starts (forked or
spawned), and the folder is removed when the command ends, however it ends: normally, on an
error, on SIGINT (Ctrl-C), on SIGTERM, after a worker crashed or a time limit passed. Only a
SIGKILL of the command itself leaves it behind (nothing runs then).

SIGTERM is turned into :class:`Terminated`, so that the same ``finally`` blocks run as for
Ctrl-C (workers are killed, checkpoints closed, locks released). A command that can be
resumed says how with :func:`set_hint`, and the interruption's one line quotes it.

A command that has written everything may end with :func:`exit_now`: when the command line
runs as a process of its own, the process then ends with :func:`os._exit` right after this
module's clean-up, instead of tearing the interpreter down. The teardown (the garbage of
numba's and llvmlite's compiled code, matplotlib's and pandas' module state, every atexit
handler) measured about 0.4 s of a 64-box `cosim fit`, and does nothing the operating
system does not do at the process' end anyway: by then the command's files are closed (its
writers' ``with`` blocks), its workers reaped, its lock released and its temporary folder
removed (the ``finally`` blocks that ran before), and stdout, stderr and logging are flushed
here. Inside another program (a test runner's ``CliRunner``, a script that calls
:func:`cosim.cli.main`) the ordinary :class:`SystemExit` is raised and nothing is cut short.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import tempfile
import threading

import click

__all__ = ["Terminated", "run", "set_hint", "system_tmp", "time_left", "exit_now", "EXIT_INTERRUPTED",
           "EXIT_TERMINATED"]

#: Exit statuses, as a shell reports a process ended by the signal (128 + number).
EXIT_INTERRUPTED = 128 + signal.SIGINT
EXIT_TERMINATED = 128 + signal.SIGTERM

_state = {"hint": "", "system_tmp": None, "exit_now": False}


class Terminated(BaseException):
    """SIGTERM arrived (a BaseException, like KeyboardInterrupt, so that no ``except
    Exception`` swallows it)."""


def _on_sigterm(signum, frame):
    # a second SIGTERM while the first one's clean-up runs must not cut the clean-up short
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated()


def set_hint(text):
    """What the interruption message says after "interrupted:" (how to resume)."""
    _state["hint"] = text


def system_tmp():
    """The temporary folder as it was before this command's own (it outlives the command)."""
    return _state["system_tmp"] or tempfile.gettempdir()


def time_left(limit_s, started):
    """What is left (s) of a command's time limit ``limit_s`` counted from ``started``
    (``time.monotonic()``); None without a limit; CosimError when nothing is left."""
    import time

    from cosim.errors import CosimError

    if limit_s is None:
        return None
    left = limit_s - (time.monotonic() - (time.monotonic() if started is None else started))
    if left <= 0:
        raise CosimError(f"the time limit of {limit_s:g} s passed before any box finished "
                         "(while the command and the FMU were prepared)")
    return left


def exit_now(status):
    """End the command with exit ``status`` once everything is written: raises
    :class:`SystemExit`, and :func:`run`, after its clean-up, ends a command-line process at
    once (see the module's docstring)."""
    _state["exit_now"] = True
    raise SystemExit(status)


def _own_process():
    """Whether this interpreter runs the command line and nothing else: ``python -m cosim`` or
    the ``cosim`` script, in the main thread, with the process' own stdout and stderr."""
    if threading.current_thread() is not threading.main_thread():
        return False
    if sys.stdout is not sys.__stdout__ or sys.stderr is not sys.__stderr__:
        return False  # a test runner's capture, or a caller's redirection
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if spec is not None:
        return spec.name.split(".")[0] == "cosim"
    return os.path.basename(sys.argv[0] if sys.argv else "") in ("cosim", "cosim.exe")


def _leave(code):
    """``os._exit`` with the status a :class:`SystemExit` of ``code`` would give, after flushing
    what Python still buffers."""
    import logging

    logging.shutdown()
    status = 0 if code is None else code if isinstance(code, int) else 1
    if not isinstance(code, (int, type(None))):
        print(code, file=sys.stderr)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)  # house: allow os-exit


def run(invoke):
    """``invoke()`` inside the command's temporary folder, with SIGTERM handled; an interruption
    becomes one line on stderr and exit status 130 (SIGINT) or 143 (SIGTERM)."""
    main_thread = threading.current_thread() is threading.main_thread()
    saved_tempdir, saved_env = tempfile.tempdir, os.environ.get("TMPDIR")
    _state["system_tmp"] = tempfile.gettempdir()
    _state["hint"] = ""
    scratch = tempfile.mkdtemp(prefix="cosim-")
    tempfile.tempdir = scratch
    os.environ["TMPDIR"] = scratch
    old = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    _state["exit_now"] = False
    leave = None
    try:
        return invoke()
    except SystemExit as exc:
        if _state["exit_now"]:
            leave = exc
        raise
    except KeyboardInterrupt:
        _say("interrupted")
        raise SystemExit(EXIT_INTERRUPTED) from None
    except Terminated:
        _say("terminated")
        raise SystemExit(EXIT_TERMINATED) from None
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, old if old is not None else signal.SIG_DFL)
        tempfile.tempdir = saved_tempdir
        if saved_env is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = saved_env
        shutil.rmtree(scratch, ignore_errors=True)
        if leave is not None and _own_process():
            _leave(leave.code)


def _say(what):
    hint = _state["hint"]
    click.echo(f"{what}" + (f": {hint}" if hint else ""), err=True)
