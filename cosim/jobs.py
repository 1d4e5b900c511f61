"""How a job of :func:`cosim.executor.run_jobs` ended: an :class:`Outcome` and its statuses.

Shared by the executor's local worker processes (:mod:`cosim.executor`) and its
dask.distributed cluster (:mod:`cosim.cluster`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Outcome", "OK", "CRASHED", "STOPPED", "HUNG"]

#: The job ran; ``Outcome.value`` is what it returned.
OK = "ok"
#: The job's process died (a segfault, an abort) even when run alone in a fresh process.
CRASHED = "crashed"
#: The job was running when the deadline passed, and was killed.
STOPPED = "stopped"
#: A simulation of the job ran past the per-simulation limit (a hanging FMU), and was killed.
HUNG = "hung"


@dataclass
class Outcome:
    """One job's end: ``index`` (its place in the job list), ``status`` (:data:`OK`,
    :data:`CRASHED` or :data:`STOPPED`), ``value`` (the job's return value when OK) and
    ``reason`` (how a crashed job's process ended: ``"signal 11"``, ``"exit status 1"``, or the
    dask error; for :data:`HUNG`, where the simulation was stuck)."""

    index: int
    status: str
    value: object = None
    reason: str = ""
