"""cosim.scipysignal gives scipy.signal itself without loading scipy.stats, which stays importable."""

import subprocess
import sys

import pytest

SCRIPT = """
import sys
from cosim.scipysignal import signal
s = signal()
import scipy.signal
assert s is scipy.signal
print("stats before:", "scipy.stats" in sys.modules)
import numpy as np
from scipy.signal import _peak_finding
x = np.sin(np.arange(300) / 7.0)
peaks = s.find_peaks_cwt(x, np.arange(1, 12))  # the one user of scipy.stats: loads it when called
print("stats after:", type(sys.modules["scipy.stats"]).__name__, sys.modules["scipy.stats"].__file__ is not None)
import scipy.stats
print("real:", float(scipy.stats.norm.cdf(0.0)), scipy.stats.scoreatpercentile(np.arange(11.0), 50))
print("peaks:", peaks.tolist())
"""


def _run(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout


@pytest.mark.slow  # two fresh interpreters importing scipy.signal and scipy.stats
def test_scipy_signal_loads_without_scipy_stats_and_stats_stays_real():
    out = _run(SCRIPT)
    assert "stats before: False" in out
    assert "stats after: module True" in out  # the real package, with its file
    assert "real: 0.5 5.0" in out
    plain = _run(SCRIPT.replace("from cosim.scipysignal import signal\ns = signal()", "import scipy.signal as s"))
    assert "stats before: True" in plain
    # the peaks found through the deferred scoreatpercentile are those of the plain import
    assert out.splitlines()[-1] == plain.splitlines()[-1]


@pytest.mark.slow
def test_a_scipy_that_needs_more_of_stats_gets_the_plain_import():
    # were scipy.signal to take a name from scipy.stats that is not deferred, the import is the plain one
    code = SCRIPT.replace("from cosim.scipysignal import signal\n",
                          "import cosim.scipysignal as shim\nshim.DEFERRED = ()\nsignal = shim.signal\n")
    out = _run(code)
    assert "stats before: True" in out and "real: 0.5 5.0" in out
