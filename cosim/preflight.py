"""A study's inverse simulations flown ahead, by its pre-build helper (:mod:`cosim.warmup`).

While a study's parent readies what every case needs (:func:`cosim.warmup.preload`, a few
seconds in one process), the other core has only the helper's short checks to do. The helper
uses it to fly the inverse simulation of the cases that will run first (:func:`fly_ahead`),
the longest step at the start of a case, and leaves what it solved (:func:`cosim.inverse.solved`)
in its scratch folder. A case that finds its flight there takes it (:func:`take`); one that
does not says so (a ``.taken`` mark, so that the helper does not fly it too) and flies its own.

The flight taken is the one the case would have flown, bit for bit: the same code on the same
arguments, its arrays pickled and read back exactly; :func:`cosim.inverse.give` remakes its path
in the case as :func:`cosim.inverse.fly` does. No result depends on the helper: without it, or
when it is late, every case flies its own.
"""

from __future__ import annotations

import hashlib
import os
import pickle
from pathlib import Path

__all__ = ["use", "fly_ahead", "take"]

# the helper's scratch folder, set in the study's parent before its cases fork (they inherit it)
_folder = None


def use(folder):
    """Take flights from ``folder`` in this process and the processes forked from it (None: no more)."""
    global _folder
    _folder = None if folder is None else str(folder)


def _path(folder, mte_name, level, smoothing_s, aircraft):
    # the file holds its arguments too: a flight is given only for exactly these (cosim.inverse.give)
    tag = hashlib.sha256(repr((float(smoothing_s), aircraft)).encode()).hexdigest()[:12]
    return Path(folder) / f"inverse-{mte_name}-L{int(level)}-{tag}.pkl"


def fly_ahead(folder, mte_name, level, smoothing_s=0.0, aircraft=None):
    """In the helper: fly ``mte_name`` at ``level`` into ``folder``, unless a case has taken it on
    itself or it is there already."""
    from cosim import inverse

    path = _path(folder, mte_name, level, smoothing_s, aircraft)
    if path.exists() or path.with_suffix(".taken").exists():
        return
    flown = inverse.fly(mte_name, level, smoothing_s=smoothing_s, aircraft=aircraft)
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(((mte_name, int(level), float(smoothing_s), aircraft), inverse.solved(flown)),
                                 protocol=pickle.HIGHEST_PROTOCOL))
    os.replace(tmp, path)  # a case sees the whole file or none


def take(mte_name, level, smoothing_s=0.0, aircraft=None):
    """In a case, before it flies: give :mod:`cosim.inverse` the flight the helper flew ahead, if
    there is one (True); else mark it taken, so that the helper leaves it (False)."""
    if _folder is None:
        return False
    from cosim import inverse

    path = _path(_folder, mte_name, level, smoothing_s, aircraft)
    try:
        args, data = pickle.loads(path.read_bytes())
    except FileNotFoundError:
        try:
            path.with_suffix(".taken").touch()
        except OSError:
            pass
        return False
    except Exception:  # noqa: BLE001 - a head start only: anything unexpected, the case flies its own
        return False
    if args != (mte_name, int(level), float(smoothing_s), aircraft):
        return False
    inverse.give(data, mte_name, level, smoothing_s=smoothing_s, aircraft=aircraft)
    return True
