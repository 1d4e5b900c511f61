"""cosim.csvfile writes the bytes pandas' to_csv writes, and hands pandas what it does not cover."""

import numpy as np
import pandas as pd
import pytest

from cosim.csvfile import write_frame


def _both(frame, tmp_path, fmt):
    write_frame(frame, tmp_path / "ours.csv", fmt)
    frame.to_csv(tmp_path / "pandas.csv", index=False, float_format=fmt)
    return (tmp_path / "ours.csv").read_bytes(), (tmp_path / "pandas.csv").read_bytes()


@pytest.mark.parametrize("fmt", ["%.10g", "%.9g", "%.3f"])
def test_numbers_of_every_size_and_sign_are_pandas_bytes(tmp_path, fmt):
    rng = np.random.default_rng(5)
    n = 3000
    x = rng.standard_normal(n) * 10.0 ** rng.integers(-12, 12, n)
    x[:6] = [0.0, -0.0, np.inf, -np.inf, 1e300, -5e-324]
    frame = pd.DataFrame({"time": np.arange(n) * 0.01, "reference [m]": x, "iterations": rng.integers(-5, 9, n),
                          "unsigned": rng.integers(0, 9, n).astype(np.uint16), "y": x[::-1].copy()})
    ours, theirs = _both(frame, tmp_path, fmt)
    assert ours == theirs
    assert ours.count(b"\n") == n + 1


def test_without_a_format_floats_are_pandas_shortest_text(tmp_path):
    # pandas writes numpy's str of each float: the shortest text that reads back (Python's repr)
    rng = np.random.default_rng(7)
    n = 4000
    x = rng.standard_normal(n) * 10.0 ** rng.integers(-30, 30, n)
    x[:9] = [0.0, -0.0, np.inf, -np.inf, 1e16, 1e-5, 0.0001, 5e-324, 0.1 + 0.2]
    frame = pd.DataFrame({"time": np.arange(n) * 0.01, "x": x, "n": rng.integers(-5, 9, n)})
    write_frame(frame, tmp_path / "ours.csv")
    frame.to_csv(tmp_path / "pandas.csv", index=False)
    assert (tmp_path / "ours.csv").read_bytes() == (tmp_path / "pandas.csv").read_bytes()
    assert b"1e-05" in (tmp_path / "ours.csv").read_bytes()


def test_a_study_history_and_an_inverse_frame_are_pandas_bytes(tmp_path):
    from cosim import inverse
    from cosim.master import History

    res = inverse.fly("side-step", 1)
    assert _both(res.frame(), tmp_path, "%.9g")[0] == _both(res.frame(), tmp_path, "%.9g")[1]
    t = np.arange(0.0, 3.0, 0.01)
    h = History(t, np.sin(t), np.cos(t), np.sin(2 * t))
    a, b = _both(h.to_frame(), tmp_path, "%.10g")
    assert a == b


@pytest.mark.parametrize("frame", [
    pd.DataFrame({"a": [1.0, np.nan, 2.0]}),  # a missing value: an empty field in pandas
    pd.DataFrame({"a, b": [1.0, 2.0]}),  # a name that needs quoting
    pd.DataFrame({"a": ["x", "y"], "b": [1.0, 2.0]}),  # a column of text
    pd.DataFrame({"a": [True, False]}),
    pd.DataFrame({"a": np.array([1.5, 2.5], dtype=np.float32)}),
    pd.DataFrame({"a": [], "b": []}),
])
def test_what_the_format_does_not_cover_goes_to_pandas(tmp_path, frame):
    ours, theirs = _both(frame, tmp_path, "%.10g")
    assert ours == theirs
