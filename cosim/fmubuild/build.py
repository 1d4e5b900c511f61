"""Build every plant FMU from a directory of plant data files (``make fmus``).

For each ``<axis>.json`` in the plant directory: refresh ``Heli<Axis>.mo`` in the Modelica
package when the plant file changed (:func:`cosim.fmubuild.modelica.write_axis_model`), build
the native FMI 2.0 and 3.0 FMUs from the Modelica source, and the pythonfmu reference FMU from
the plant file:

    fmus/heli_<axis>.fmu        FMI 2.0, native (Modelica -> pymoca -> CasADi C -> gcc)
    fmus/heli_<axis>_fmi3.fmu   FMI 3.0, native, same wrapper core
    fmus/heli_<axis>_ref.fmu    FMI 2.0, pythonfmu, exact zero-order hold

and the nonlinear helicopter (:mod:`cosim.fmubuild.nonlinear`, ``nonlinear=True``):

    fmus/heli_nonlinear.fmu       FMI 2.0, the flight model traced by CasADi, trimmed at initialisation
    fmus/heli_nonlinear_fmi3.fmu  FMI 3.0
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from cosim.fmubuild.modelica import axis_model_name, library_text, write_axis_model
from cosim.fmubuild.native import build_native_fmu
from cosim.fmubuild.plantdata import find_plants
from cosim.fmubuild.pyfmu import build_reference_fmu

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_PLANTS = REPO_ROOT / "models" / "plants"
DEFAULT_MODELICA = REPO_ROOT / "models" / "modelica"


@dataclass
class Built:
    """One built FMU: path, kind (native-fmi2 | native-fmi3 | reference) and build time, s."""

    path: Path
    kind: str
    build_s: float


def build_all(plants_dir: str | Path = DEFAULT_PLANTS, out_dir: str | Path = "fmus",
              modelica_dir: str | Path = DEFAULT_MODELICA, fmi_versions=("2", "3"),
              reference: bool = True, log=None, nonlinear: bool = False) -> list[Built]:
    """Build the FMUs of every plant file in ``plants_dir`` into ``out_dir``, and the nonlinear
    helicopter's FMUs when ``nonlinear``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    built: list[Built] = []
    for plant in find_plants(plants_dir):
        mo, written = write_axis_model(plant, modelica_dir)
        if log:
            log(f"{mo}: {'written from ' + plant.path if written else 'up to date'}")
        for v in fmi_versions:
            suffix = "" if str(v) == "2" else f"_fmi{v}"
            t0 = time.perf_counter()
            path = build_native_fmu(mo, axis_model_name(plant), out_dir / f"{plant.model_name}{suffix}.fmu",
                                    fmi_version=str(v),
                                    description=f"{plant.axis} axis plant: {plant.output} = sign G(s) / (T_act s + 1) u")
            built.append(Built(path, f"native-fmi{v}", time.perf_counter() - t0))
        if reference:
            t0 = time.perf_counter()
            path = build_reference_fmu(plant, out_dir / f"{plant.model_name}_ref.fmu")
            built.append(Built(path, "reference", time.perf_counter() - t0))
        if log:
            for b in built[-(len(fmi_versions) + bool(reference)):]:
                log(f"built {b.path} ({b.kind}, {b.build_s:.2f} s)")
    if nonlinear:
        from cosim.fmubuild.nonlinear import build_nonlinear_fmu

        for v in fmi_versions:
            suffix = "" if str(v) == "2" else f"_fmi{v}"
            t0 = time.perf_counter()
            path = build_nonlinear_fmu(out_dir / f"heli_nonlinear{suffix}.fmu", fmi_version=str(v))
            built.append(Built(path, f"nonlinear-fmi{v}", time.perf_counter() - t0))
            if log:
                log(f"built {path} (nonlinear-fmi{v}, {built[-1].build_s:.2f} s)")
    return built


def preload() -> None:
    """Ready the Modelica route in this process, before case processes fork from it.

    Imports pymoca and the code generator; the first parse in a process pays for importing
    pymoca's ANTLR parser and for unpickling its first cached tree (some 0.25 s). Done here
    once, every forked case builds its plant FMU without it. The library every axis model
    uses is parsed (and so cached by pymoca). The FMUs built do not depend on it.
    """
    import fmpy  # noqa: F401 - the FMI headers are found through it
    import pymoca.backends.casadi.api  # noqa: F401
    import pymoca.parser

    import cosim.fmubuild.codegen  # noqa: F401

    pymoca.parser.parse(library_text(()))
