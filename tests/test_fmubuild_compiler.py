"""The C compiler step (cosim/fmubuild/compiler.py): objects cached by their preprocessed source,
the binary the same with the cache, without it and from a hit; plants of one structure share
every object but their own data's (cosim/fmubuild/native.py)."""

import ctypes
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile

import numpy as np

import pytest

from cosim.errors import CosimError
from cosim.fmubuild import build_all
from cosim.fmubuild.compiler import build_shared, cache_dir
from tests.test_fmubuild import PITCH, ROOT, simulate

pytestmark = pytest.mark.cbuild

BINARY = "binaries/linux64/heli_{}.so"


def _roll(scale=1.0):
    """A roll plant of the seed pitch plant's order, its coefficients scaled."""
    plant = json.loads(PITCH.read_text())
    plant.update(axis="roll", output="phi", sign=1.0, num=[scale * v for v in plant["num"]])
    return plant


def _build(tmp_path, name, plant=None):
    plant = plant or json.loads(PITCH.read_text())
    plants = tmp_path / name / "plants"
    plants.mkdir(parents=True)
    (plants / f"{plant['axis']}.json").write_text(json.dumps(plant))
    built = build_all(plants_dir=plants, out_dir=tmp_path / name, modelica_dir=tmp_path / name / "modelica",
                      fmi_versions=("2",), reference=False)
    with zipfile.ZipFile(built[0].path) as z:
        return z.read(BINARY.format(plant["axis"])), z.read("modelDescription.xml")


@pytest.fixture
def compiles(tmp_path, monkeypatch):
    """The C files the compiler is asked to compile (``-c``), through a logging ``$CC``."""
    log = tmp_path / "cc.log"
    cc = tmp_path / "bin" / "cc-logged"
    cc.parent.mkdir()
    gcc = shutil.which(os.environ.get("CC", "gcc"))
    # CC_SLEEP_S: a slow compiler (builds that overlap)
    cc.write_text(f'#!/bin/sh\necho "$*" >> {log}\n'
                  f'if [ "$1" = -c ]; then sleep "${{CC_SLEEP_S:-0}}"; fi\nexec {gcc} "$@"\n')
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))

    def read():
        lines = log.read_text().splitlines() if log.exists() else []
        log.unlink(missing_ok=True)
        return sorted(next(a for a in line.split() if a.endswith(".c")) for line in lines if line.startswith("-c "))
    return read


def test_a_second_build_takes_its_objects_from_the_cache_and_gives_the_same_binary(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(cache))
    first, _ = _build(tmp_path, "a")
    entries = {p.name: p.stat().st_mtime_ns for p in cache.iterdir()}
    assert len(entries) == 3 and all(n.endswith(".o") for n in entries)  # the wrapper, the ODE, the model's data
    second, _ = _build(tmp_path, "b")
    assert {p.name: p.stat().st_mtime_ns for p in cache.iterdir()} == entries  # hits, nothing written
    assert second == first
    monkeypatch.setenv("COSIM_OBJECT_CACHE", "off")
    assert cache_dir() is None
    uncached, _ = _build(tmp_path, "c")
    assert uncached == first
    assert len(list(cache.iterdir())) == 3


def test_plants_of_one_structure_compile_only_their_own_data(tmp_path, monkeypatch, compiles):
    # a study builds one plant per case: after the first of an order, whatever the axis (the
    # FMU's name) and the coefficients, the wrapper and the generated ODE are cache hits
    cache = tmp_path / "cache"
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(cache))
    first, md1 = _build(tmp_path, "a")
    assert compiles() == ["fmi2_cs.c", "model_data.c", "model_ode.c"]
    second, md2 = _build(tmp_path, "b", _roll())
    assert compiles() == ["model_data.c"]
    third, md3 = _build(tmp_path, "c", _roll(2.0))
    assert compiles() == ["model_data.c"]
    assert len(list(cache.iterdir())) == 5
    # the GUID hashes model_data.c too: each plant has its own, and its binary its own values
    assert len({re.search(rb'guid="([^"]+)"', md).group(1) for md in (md1, md2, md3)}) == 3
    assert len({first, second, third}) == 3
    plant = _roll()
    plant["den"] = plant["den"] + [0.5]  # one order up: a structure of its own
    _build(tmp_path, "d", plant)
    assert compiles() == ["fmi2_cs.c", "model_data.c", "model_ode.c"]


def test_a_source_preprocessed_once_in_a_process_is_not_preprocessed_again(tmp_path, monkeypatch, compiles):
    # the key is the preprocessed text's: in one process, a file with the same bytes and the
    # same headers beside it has the same text, so only each plant's own data is preprocessed
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(tmp_path / "cache"))
    log = tmp_path / "cc.log"

    def calls():
        """(preprocessed, compiled) C files since the last call."""
        lines = log.read_text().splitlines() if log.exists() else []
        log.unlink(missing_ok=True)
        return tuple(sorted(next(a for a in line.split() if a.endswith(".c")) for line in lines if line.startswith(f))
                     for f in ("-E ", "-c "))

    _build(tmp_path, "a", _roll(3.0))
    calls()
    second, _ = _build(tmp_path, "b", _roll(4.0))
    assert calls() == (["model_data.c"], ["model_data.c"])
    plant = _roll(4.0)
    plant["den"] = plant["den"] + [0.5]  # another order: other headers, so every file again
    _build(tmp_path, "c", plant)
    assert calls()[0] == ["fmi2_cs.c", "model_data.c", "model_ode.c"]
    # the same binary as a build that preprocesses nothing (no cache at all)
    monkeypatch.setenv("COSIM_OBJECT_CACHE", "off")
    assert _build(tmp_path, "d", _roll(4.0))[0] == second


def test_builds_at_once_compile_each_shared_object_once(tmp_path, monkeypatch, compiles):
    # the case processes of a study start together: while one compiles an object another
    # needs too, the other waits for it (and takes it from the cache) instead of compiling it
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC_SLEEP_S", "1.5")
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    code = ("import sys; from cosim.fmubuild import build_all; d = sys.argv[1]; "
            "build_all(plants_dir=d + '/plants', out_dir=d, modelica_dir=d + '/modelica', fmi_versions=('2',),"
            " reference=False)")
    procs = []
    for name, plant in (("a", json.loads(PITCH.read_text())), ("b", _roll())):
        (tmp_path / name / "plants").mkdir(parents=True)
        (tmp_path / name / "plants" / f"{plant['axis']}.json").write_text(json.dumps(plant))
        procs.append(subprocess.Popen([sys.executable, "-c", code, str(tmp_path / name)]))
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    assert compiles() == ["fmi2_cs.c", "model_data.c", "model_data.c", "model_ode.c"]
    _, _, y_a = simulate(tmp_path / "a" / "heli_pitch.fmu")
    _, _, y_b = simulate(tmp_path / "b" / "heli_roll.fmu", output="phi")
    np.testing.assert_array_equal(y_b, -y_a)  # the roll plant is the pitch plant of the other sign


def test_fmus_naming_their_internals_alike_stay_apart_in_one_process(tmp_path, monkeypatch):
    # every native FMU has model_ode, model_guid, model_p_start...: hidden in the shared
    # library, so one FMU loaded with global symbols cannot bind another's (GUID or plant)
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(tmp_path / "cache"))
    _build(tmp_path, "a", _roll())
    _build(tmp_path, "b", _roll(2.0))
    first = _loaded(tmp_path / "a" / "heli_roll.fmu", tmp_path / "a_so")
    for name in ("model_ode", "model_ode_lin", "model_guid", "model_p_start"):
        with pytest.raises(AttributeError):
            getattr(first, name)
    assert first.fmi2DoStep  # the FMI functions are exported
    _, _, y_a = simulate(tmp_path / "a" / "heli_roll.fmu", output="phi")
    _, _, y_b = simulate(tmp_path / "b" / "heli_roll.fmu", output="phi")
    assert np.max(np.abs(y_a)) > 1e-3
    np.testing.assert_allclose(y_b, 2.0 * y_a, rtol=1e-12, atol=0)  # its own plant: twice the gain


def _loaded(fmu, folder):
    """The FMU's binary opened with RTLD_GLOBAL (its exported symbols seen by every library)."""
    with zipfile.ZipFile(fmu) as z:
        z.extract(BINARY.format("roll"), folder)
    return ctypes.CDLL(str(folder / BINARY.format("roll")), mode=ctypes.RTLD_GLOBAL)


def test_a_compile_error_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(tmp_path / "cache"))
    bad = tmp_path / "bad.c"
    bad.write_text("int f(void) { return }\n")
    with pytest.raises(CosimError, match=r"^gcc failed building bad\.so: ") as info:
        build_shared([bad], tmp_path, tmp_path / "bad.so")
    assert "\n" not in str(info.value)
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.raises(CosimError, match="not found on PATH"):
        build_shared([bad], tmp_path, tmp_path / "bad.so")
