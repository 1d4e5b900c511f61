"""``scipy.signal`` without ``scipy.stats``: the same module, a second sooner.

``import scipy.signal`` imports ``scipy.stats`` whole, every distribution, because one function
of its peak finding (``find_peaks_cwt``) calls ``scipy.stats.scoreatpercentile``; cosim uses
neither. The import takes 1.0-1.1 s on the machines here, 0.6-0.8 s without ``scipy.stats``
(scipy 1.17), and a study pays for it before any work starts (its worker processes are forked
after it), so :func:`signal` imports ``scipy.signal`` with a stand-in for ``scipy.stats``
that hands out ``scoreatpercentile`` as a function which imports the real ``scipy.stats`` when it
is called. The stand-in is gone as soon as ``scipy.signal`` is loaded: ``import scipy.stats``
afterwards loads the real module. Where ``scipy.signal`` asks the stand-in for anything else, or
``scipy.stats`` is loaded already, the import is the plain one.

Example
-------
>>> from cosim.scipysignal import signal
>>> signal().butter(2, 0.1)[0].shape
(3,)
"""

from __future__ import annotations

import functools
import sys
import types

__all__ = ["signal"]

#: What scipy.signal takes from scipy.stats at import time (scipy 1.11-1.17), used only when called.
DEFERRED = ("scoreatpercentile",)


class _Unexpected(ImportError):
    """scipy.signal asked the stand-in for a name it does not defer."""


def _deferred(name):
    def call(*args, **kwargs):
        import scipy.stats

        return getattr(scipy.stats, name)(*args, **kwargs)

    call.__name__ = call.__qualname__ = name
    call.__doc__ = f"scipy.stats.{name}, imported when first called (cosim.scipysignal)."
    return call


def _stand_in():
    module = types.ModuleType("scipy.stats", "A stand-in while scipy.signal loads (cosim.scipysignal).")

    def attribute(name):
        if name in DEFERRED:
            return _deferred(name)
        if name.startswith("__"):  # the import system's questions (``__path__``: not a package)
            raise AttributeError(name)
        raise _Unexpected(f"scipy.signal asked scipy.stats for {name!r}")

    module.__getattr__ = attribute
    return module


@functools.cache
def signal():
    """The ``scipy.signal`` module, imported without ``scipy.stats`` where that is possible."""
    if "scipy.signal" in sys.modules or "scipy.stats" in sys.modules:
        import scipy.signal

        return scipy.signal
    stand_in = _stand_in()
    sys.modules["scipy.stats"] = stand_in
    try:
        import scipy.signal
    except _Unexpected:
        # a scipy whose signal needs more of stats at import time: the plain import
        _forget(stand_in)
        for name in [m for m in sys.modules if m == "scipy.signal" or m.startswith("scipy.signal.")]:
            del sys.modules[name]
        import scipy.signal
    finally:
        _forget(stand_in)
    return scipy.signal


def _forget(stand_in):
    if sys.modules.get("scipy.stats") is stand_in:
        del sys.modules["scipy.stats"]
    import scipy

    if scipy.__dict__.get("stats") is stand_in:
        del scipy.stats
