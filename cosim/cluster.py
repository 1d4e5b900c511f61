"""The dask.distributed side of :func:`cosim.executor.run_jobs`: jobs on a cluster.

``resource`` (a :class:`cosim.plant.PlantSpec` for the fit) is opened once per dask worker
process and kept there until the worker ends.
"""

from __future__ import annotations

import time

from cosim.errors import CosimError
from cosim.jobs import CRASHED, OK, STOPPED, Outcome

__all__ = ["connect", "run_on_cluster", "remaining", "CONNECT_TIMEOUT_S"]

#: How long (s) to wait for a dask.distributed scheduler to answer.
CONNECT_TIMEOUT_S = 5.0


def remaining(deadline):
    """Seconds left until ``deadline`` (a :func:`time.monotonic` time; None: no limit), at least 0."""
    return None if deadline is None else max(0.0, deadline - time.monotonic())


_DASK_OPENED = {}


def _dask_call(fn, resource, common, job):
    """On a dask worker: the resource opened once per worker process and kept."""
    head = ()
    if resource is not None:
        opened = _DASK_OPENED.get(resource)
        if opened is None:
            from multiprocessing.util import Finalize

            opened = _DASK_OPENED[resource] = resource.open()
            # a dask worker ends without running __del__: close (and clean up) at its exit
            Finalize(opened, opened.close, exitpriority=10)
        head = (opened,)
    return fn(*head, *common, *job)


def connect(address, timeout_s=CONNECT_TIMEOUT_S):
    """A dask.distributed client of the scheduler at ``address``; CosimError (one line) when it
    does not answer within ``timeout_s`` (s) or the address is not one."""
    from distributed import Client

    try:
        return Client(address, timeout=timeout_s)
    except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ValueError, MemoryError...: all mean no cluster
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, (OSError, TimeoutError)) or "Timed out" in text:
            text = f"no answer within {timeout_s:g} s"
        raise CosimError(f"cannot use the dask scheduler at {address}: {text}") from None


def run_on_cluster(fn, jobs, common, resource, deadline, scheduler):
    """:func:`cosim.executor.run_jobs` on a dask.distributed cluster (its ``scheduler``, an address
    or a client): an :class:`cosim.jobs.Outcome` per job as it finishes; a lost worker fails
    the jobs it held (:data:`cosim.jobs.CRASHED`), the deadline stops the rest."""
    from distributed import Client, as_completed
    from distributed.client import TimeoutError as DaskTimeout
    from distributed.scheduler import KilledWorker

    client = scheduler if isinstance(scheduler, Client) else connect(scheduler)
    futures = {client.submit(_dask_call, fn, resource, common, job, pure=False): i for i, job in enumerate(jobs)}
    finished = set()
    try:
        for future in as_completed(futures, timeout=remaining(deadline)):
            index = futures[future]
            finished.add(index)
            try:
                value = future.result()
            except KilledWorker as exc:
                yield Outcome(index, CRASHED, reason=f"dask worker lost: {exc}")
                continue
            yield Outcome(index, OK, value)
    except (DaskTimeout, TimeoutError):
        # which of the unfinished ones had started is the scheduler's to know: all are stopped
        for index in sorted(set(futures.values()) - finished):
            yield Outcome(index, STOPPED)
    finally:
        client.cancel(list(futures))
        if client is not scheduler:
            client.close()
