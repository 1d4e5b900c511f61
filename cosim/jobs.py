"""How a job of :func:`cosim.executor.run_jobs` ended: an :class:`Outcome` and its statuses;
and a :class:`Lent` resource, which its serial jobs take as it is.

Shared by the executor's local worker processes (:mod:`cosim.executor`) and its
dask.distributed cluster (:mod:`cosim.cluster`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Outcome", "Lent", "OK", "CRASHED", "STOPPED", "HUNG"]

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


class Lent:
    """A resource opened already in this process (an open :class:`cosim.plant.Plant`), lent to
    serial jobs: each gets ``opened`` as its head argument, and it is not closed after them (its
    owner closes it). A study case flies its two fits and its landscape on one plant this way:
    opening an FMU (extract, check, load) costs about 30 ms, a tenth of a case's landscape.

    Parameters
    ----------
    opened : object
        What the jobs take.
    """

    def __init__(self, opened):
        self.opened = opened

    def open(self):
        return self.opened
