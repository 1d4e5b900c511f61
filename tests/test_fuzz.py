"""Fuzz tests (hypothesis, issue 8, item 4) of the reference CSV loader and of the archive check.

Whatever the bytes, ``load_csv`` gives a valid Reference or a one-line CosimError, and
``check_archive`` accepts only archives that are safe by its rules or refuses in one line.
"""

import io
import math
import stat
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.errors import CosimError
from cosim.plant import FMUError, check_archive
from cosim.reference import Reference, load_csv
from tests.faults import one_line


FUZZ = settings(max_examples=150, deadline=None, database=None,  # no example database in the repository
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def check_loaded(path):
    """load_csv gives a valid Reference or a one-line CosimError, nothing else."""
    try:
        ref = load_csv(path)
    except CosimError as exc:
        one_line(exc)
        return None
    assert isinstance(ref, Reference)
    assert ref.time_s.shape == ref.angle_rad.shape and ref.time_s.size >= 3
    assert np.all(np.isfinite(ref.time_s)) and np.all(np.isfinite(ref.angle_rad))
    assert np.all(np.diff(ref.time_s) > 0)
    return ref


@FUZZ
@given(data=st.binary(max_size=400))
def test_fuzz_load_csv_random_bytes(tmp_path, data):
    path = tmp_path / "r.csv"
    path.write_bytes(data)
    check_loaded(path)


TOKENS = st.sampled_from(["0", "1", "2.5", "-3", "1e3", "1e400", "-1e400", "nan", "NaN", "inf", "-inf", "", " ",
                          "abc", "1,5", '"1"', '"a,b"', "0x10", "1_000", "#", "# c", "\t", "--1", "1e", "٣", "1.2.3"])


@FUZZ
@given(rows=st.lists(st.lists(TOKENS, min_size=0, max_size=4), min_size=0, max_size=12),
       header=st.booleans(), sep=st.sampled_from([",", ";", "\t"]), eol=st.sampled_from(["\n", "\r\n", "\r"]))
@pytest.mark.slow
def test_fuzz_load_csv_csv_like_text(tmp_path, rows, header, sep, eol):
    text = ("time,angle" + eol if header else "") + eol.join(sep.join(r) for r in rows)
    path = tmp_path / "r.csv"
    path.write_text(text, encoding="utf-8")
    check_loaded(path)


@FUZZ
@given(n=st.integers(3, 30), seed=st.integers(0, 2**32 - 1))
def test_fuzz_load_csv_accepts_every_valid_file(tmp_path, n, seed):
    # the other direction: any strictly increasing finite table loads, to the last digit
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(1e-3, 2.0, n))
    a = rng.normal(0.0, 10.0, n)
    path = tmp_path / "r.csv"
    path.write_text("t,a\n" + "".join(f"{float(x)!r},{float(y)!r}\n" for x, y in zip(t, a)))
    ref = check_loaded(path)
    assert ref is not None
    np.testing.assert_array_equal(ref.time_s, t)
    np.testing.assert_array_equal(ref.angle_rad, a * (math.pi / 180.0))


NAMES = st.one_of(
    st.sampled_from(["modelDescription.xml", "binaries/linux64/x.so", "resources/a", "../x", "a/../../x", "/abs",
                     "C:/x", "c:x", "..\\x", "a\\..\\..\\x", "./x", "a/./b", "..", ".", "...", "a..b", "x/", ""]),
    st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=20),
)


def unsafe(name):
    parts = name.replace("\\", "/").split("/")
    return name.replace("\\", "/").startswith("/") or (len(name) > 1 and name[1] == ":") or ".." in parts


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:Duplicate name")
@FUZZ
@given(members=st.lists(st.tuples(NAMES, st.binary(max_size=64), st.booleans()), max_size=6))
def test_fuzz_check_archive_random_zip_contents(tmp_path, members):
    path = tmp_path / "f.fmu"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data, link in members:
            info = zipfile.ZipInfo(name or "empty")
            if link:
                info.external_attr = (stat.S_IFLNK | 0o777) << 16
            z.writestr(info, data)
    path.write_bytes(buf.getvalue())
    try:
        names = check_archive(path)
    except FMUError as exc:
        one_line(exc)
        return
    # accepted: then it is safe by the rules, independently checked here
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
    assert "modelDescription.xml" in names
    for info in infos:
        assert not unsafe(info.filename), info.filename
        assert not stat.S_ISLNK(info.external_attr >> 16), info.filename


@FUZZ
@given(data=st.binary(max_size=600), cut=st.integers(0, 4000))
@pytest.mark.cbuild
def test_fuzz_check_archive_random_and_truncated_bytes(tmp_path, fault_fmu, data, cut):
    # random bytes, and a real FMU cut short or with random bytes spliced in
    real = fault_fmu.read_bytes()
    for i, blob in enumerate((data, real[:cut], real[:cut] + data + real[cut + len(data):])):
        path = tmp_path / f"f{i}.fmu"
        path.write_bytes(blob)
        try:
            check_archive(path)
        except FMUError as exc:
            one_line(exc)
