"""Shared fixtures: the project's plant FMUs (built by `make fmus`, or here when missing), the
fault-injection FMU (gcc, here) and a sandbox whose folder tree a test compares before and after."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FMUS = ROOT / "fmus"


def _fmu(name):
    path = FMUS / name
    if not path.is_file():
        subprocess.run([sys.executable, "-m", "cosim", "build-fmus", "--out", str(FMUS)], check=True, cwd=ROOT)
    assert path.is_file(), f"{path} was not built"
    return path


@pytest.fixture(scope="session")
def pitch_fmu():
    """The native FMI 2.0 pitch plant."""
    return _fmu("heli_pitch.fmu")


@pytest.fixture(scope="session")
def pitch_ref_fmu():
    """The pure-Python (pythonfmu) pitch plant."""
    return _fmu("heli_pitch_ref.fmu")


@pytest.fixture(scope="module")
def pitch_plant(pitch_fmu):
    """The pitch FMU opened once for a test module (:class:`cosim.plant.Plant`)."""
    from cosim.plant import Plant

    with Plant(pitch_fmu) as p:
        yield p


@pytest.fixture(scope="session")
def pitch_fmi3_fmu():
    """The native FMI 3.0 pitch plant."""
    return _fmu("heli_pitch_fmi3.fmu")


def build_c_fmu(source, model_description, dest, platform_dir):
    """gcc a hand-written FMU's C source and zip it with its hand-written model description.

    ``platform_dir`` is the binaries/ sub-folder: "linux64" for FMI 2, "x86_64-linux" for FMI 3.
    """
    import fmpy

    source, dest = Path(source), Path(dest)
    so = dest / f"{source.stem}.so"
    cmd = ["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-std=c99", "-I", str(Path(fmpy.__file__).parent / "c-code"),
           "-o", str(so), str(source), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True)
    fmu = dest / f"{source.stem}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(model_description, "modelDescription.xml")
        z.write(so, f"binaries/{platform_dir}/{so.name}")
    so.unlink()
    return fmu


FAULT_DIR = Path(__file__).resolve().parent / "faultfmu"


def build_fault_fmu(dest):
    """gcc tests/faultfmu/fault_fmu.c and zip it with its model description (as fault.fmu)."""
    built = build_c_fmu(FAULT_DIR / "fault_fmu.c", FAULT_DIR / "modelDescription.xml", dest, "linux64")
    return built.rename(built.with_name("fault.fmu"))


@pytest.fixture(scope="session")
def fault_fmu(tmp_path_factory):
    """The fault-injection FMU (tests/faultfmu/), built once per test run."""
    return build_fault_fmu(tmp_path_factory.mktemp("faultfmu"))


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """A private temporary folder (tempfile's default) and working directory under tmp_path;
    yields tmp_path, whose tree the test compares before and after."""
    (tmp_path / "tmp").mkdir()
    (tmp_path / "cwd").mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path / "tmp"))
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))  # for spawned workers
    monkeypatch.chdir(tmp_path / "cwd")
    return tmp_path



def pytest_collection_modifyitems(config, items):
    """A test that uses the gcc-built fault FMU must carry the ``cbuild`` marker, so that
    ``-m "not cbuild"`` (the quick tier, a machine without gcc) really leaves it out."""
    unmarked = [item.nodeid for item in items
                if "fault_fmu" in getattr(item, "fixturenames", ()) and item.get_closest_marker("cbuild") is None]
    if unmarked:
        raise pytest.UsageError(f"{len(unmarked)} tests use fault_fmu without @pytest.mark.cbuild: {', '.join(unmarked)}")
