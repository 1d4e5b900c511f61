"""The C compiler step (cosim/fmubuild/compiler.py): objects cached by their preprocessed source,
the binary the same with the cache, without it and from a hit."""

import json
import zipfile

import pytest

from cosim.errors import CosimError
from cosim.fmubuild import build_all
from cosim.fmubuild.compiler import build_shared, cache_dir
from tests.test_fmubuild import PITCH

pytestmark = pytest.mark.cbuild

BINARY = "binaries/linux64/heli_pitch.so"


def _build(tmp_path, name, plant=None):
    plants = tmp_path / name / "plants"
    plants.mkdir(parents=True)
    (plants / "pitch.json").write_text(json.dumps(plant or json.loads(PITCH.read_text())))
    built = build_all(plants_dir=plants, out_dir=tmp_path / name, modelica_dir=tmp_path / name / "modelica",
                      fmi_versions=("2",), reference=False)
    with zipfile.ZipFile(built[0].path) as z:
        return z.read(BINARY), z.read("modelDescription.xml")


def test_a_second_build_takes_its_objects_from_the_cache_and_gives_the_same_binary(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(cache))
    first, _ = _build(tmp_path, "a")
    entries = {p.name: p.stat().st_mtime_ns for p in cache.iterdir()}
    assert len(entries) == 2 and all(n.endswith(".o") for n in entries)  # the wrapper and the ODE
    second, _ = _build(tmp_path, "b")
    assert {p.name: p.stat().st_mtime_ns for p in cache.iterdir()} == entries  # hits, nothing written
    assert second == first
    monkeypatch.setenv("COSIM_OBJECT_CACHE", "off")
    assert cache_dir() is None
    uncached, _ = _build(tmp_path, "c")
    assert uncached == first
    assert len(list(cache.iterdir())) == 2


def test_plants_of_one_structure_share_the_generated_ode_object(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(cache))
    plant = json.loads(PITCH.read_text())
    first, md1 = _build(tmp_path, "a", plant)
    plant["num"] = [2.0 * v for v in plant["num"]]
    second, md2 = _build(tmp_path, "b", plant)
    # the coefficients are the FMU's parameters: a new wrapper object (GUID, starts), the same ODE one
    assert len(list(cache.iterdir())) == 3
    assert md1 != md2 and first != second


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
