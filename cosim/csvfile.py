"""CSV files of numeric columns, byte for byte as pandas writes them, in a fraction of its time.

``DataFrame.to_csv(index=False, float_format="%.10g")`` formats every value through a Python
call of its own (a study's twelve cases write about half a million values into history.csv
and inverse.csv: half a second of a study's CPU, issue 11). The same text comes from one
``%`` format per file: the row's format (``%.10g`` for a float column, ``%d`` for an integer
one, which is what pandas gives them) repeated for every row. Where pandas would write
something that format does not (a missing value, which pandas writes as an empty field; a
column name that needs quoting; a column neither float nor integer), the frame goes to pandas
itself.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["write_frame"]

_QUOTED = (",", '"', "\n", "\r")


def _text(columns, float_format):
    """The file's text, or None where pandas would write something else (see the module)."""
    names = [str(k) for k in columns]
    if any(c in name for name in names for c in _QUOTED) or any(name == "" for name in names):
        return None
    arrays = [np.asarray(v) for v in columns.values()]
    n = {a.shape for a in arrays}
    if len(n) != 1 or len(next(iter(n))) != 1:
        return None
    formats = []
    for a in arrays:
        if a.dtype == np.float64:
            if np.isnan(a).any():
                return None
            formats.append("%r" if float_format is None else float_format)
        elif a.dtype.kind in "iu":
            formats.append("%d")
        else:
            return None
    rows = len(arrays[0])
    line = ",".join(formats) + os.linesep
    values = [v for row in zip(*(a.tolist() for a in arrays)) for v in row]
    return ",".join(names) + os.linesep + (line * rows) % tuple(values)


def write_frame(frame, path, float_format=None):
    """Write the DataFrame ``frame`` to ``path``: the bytes of
    ``frame.to_csv(path, index=False, float_format=float_format)``.

    Parameters
    ----------
    frame : pandas.DataFrame
    path : str or pathlib.Path
    float_format : str, optional
        A ``%`` format of one float, e.g. ``"%.10g"``; None (pandas' default): the shortest
        text that reads back to the float.

    Example
    -------
    >>> import pandas as pd, tempfile
    >>> frame = pd.DataFrame({"time": [0.0, 0.01], "n": [3, 4], "y": [-0.0, 1 / 3]})
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_frame(frame, f"{d}/a.csv", "%.10g")
    ...     frame.to_csv(f"{d}/b.csv", index=False, float_format="%.10g")
    ...     write_frame(frame, f"{d}/c.csv")
    ...     frame.to_csv(f"{d}/d.csv", index=False)
    ...     [Path(f"{d}/{x}.csv").read_bytes() == Path(f"{d}/{y}.csv").read_bytes() for x, y in ("ab", "cd")]
    [True, True]
    """
    text = _text({c: frame[c].to_numpy() for c in frame.columns}, float_format) if frame.columns.is_unique else None
    if text is None:
        frame.to_csv(path, index=False, float_format=float_format)
    else:
        Path(path).write_bytes(text.encode("utf-8"))
