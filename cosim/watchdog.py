"""The per-simulation wall-clock watch: how a worker tells its parent what its FMU is doing.

A doStep that never returns cannot be interrupted from inside its process (no Python code
runs while the FMU's C code spins), so the watch is kept by the parent
(:func:`cosim.executor.run_jobs` with ``sim_timeout_s``): each worker process gets a small
shared-memory board, :func:`install`-ed here, on which :func:`cosim.master.simulate` writes
when a simulation started (:func:`simulation`) and both loops write the time of the doStep in
progress and its number (``board[T_S]``, ``board[STEP]``: two stores a step). The parent
(:class:`Watch`) kills a worker whose doStep has not returned, or whose simulation has not
finished, within the limit, and fails its job with the time it was stuck at.

Outside a watched worker the board is a private array that nobody reads.

Example
-------
>>> with simulation() as clock:
...     clock[1] = 0.25          # the loop: "doStep from t = 0.25 s in progress"
>>> float(board_view()[0])      # idle again
0.0
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["install", "simulation", "board_view", "Watch", "STARTED", "T_S", "STEP", "SIZE", "default_sim_timeout"]

#: Board slots: when the running simulation started (time.monotonic(), 0 when idle), the
#: communication point of the doStep in progress (s) and its number (1 for the first).
STARTED, T_S, STEP = 0, 1, 2
SIZE = 3

_board = np.zeros(SIZE)


def install(buffer):
    """Use ``buffer`` (a ``multiprocessing.RawArray('d', SIZE)`` shared with the parent) as this
    process's board."""
    global _board
    _board = np.frombuffer(buffer, dtype=np.float64)
    _board[:] = 0.0


def board_view():
    """This process's board (a float64 array of :data:`SIZE`)."""
    return _board


class _Simulation:
    """The context of :func:`simulation`: a plain class, because a fit enters one for each of
    its tens of thousands of simulations and a generator-based context costs three times more."""

    __slots__ = ("board",)

    def __enter__(self):
        board = self.board = _board  # the board of the start is the one set idle at the end
        board[T_S] = board[STEP] = 0.0
        board[STARTED] = time.monotonic()
        return board

    def __exit__(self, *exc):
        self.board[STARTED] = 0.0
        return False


def simulation():
    """Mark a simulation as running for the ``with`` block; yields the board, on which the
    loop writes ``board[T_S]`` and ``board[STEP]`` before every doStep."""
    return _Simulation()


def default_sim_timeout(n_steps):
    """The default limit of one simulation (s): 30 s plus 10 ms per communication step, about
    a hundred times the slowest step measured on a loaded machine (design section 7)."""
    return 30.0 + 0.01 * int(n_steps)


# -- the parent's side ------------------------------------------------------------------------

class Watch:
    """The parent's view of its workers' boards: which simulation has run past ``limit_s``.

    The time counts from the simulation's first doStep (numba's compilation and the FMU's
    reset before it are not the FMU's stepping), and both a doStep that does not return and a
    simulation that does not finish within ``limit_s`` are caught. The boards are sampled each
    time the parent wakes, at least every :meth:`wake_in` seconds.
    """

    def __init__(self, limit_s):
        self.limit_s = float(limit_s)
        self._seen = {}  # id(board) -> [simulation start, step, first step seen at, step seen at]

    def wake_in(self):
        """Seconds until the boards need looking at again."""
        return min(1.0, self.limit_s / 4)

    def stuck(self, board, answered):
        """Why the worker of ``board`` is to be killed, or ``""``; ``answered()`` tells whether its
        reply is already waiting (then it is not)."""
        now = time.monotonic()
        started, step = board[STARTED], board[STEP]
        seen = self._seen.get(id(board))
        if started <= 0 or step <= 0:
            self._seen.pop(id(board), None)
            return ""
        if seen is None or seen[0] != started:
            self._seen[id(board)] = [started, step, now, now]
            return ""
        if step != seen[1]:
            seen[1], seen[3] = step, now
        if now - seen[3] > self.limit_s:
            if answered():
                return ""
            return f"the FMU did not return from doStep within {self.limit_s:g} s at t = {board[T_S]:g} s"
        if now - seen[2] > self.limit_s and not answered():
            return f"the simulation did not finish within {self.limit_s:g} s (at t = {board[T_S]:g} s)"
        return ""

    def forget(self, board):
        self._seen.pop(id(board), None)
