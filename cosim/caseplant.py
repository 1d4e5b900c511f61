"""A study case's plant: where it is trimmed, its linearisation, its plant data and its FMU.

One step of every study case (:func:`cosim.study.run_case`, steps 2 and 3 of its docstring),
and the whole work of the study's background pre-build (:mod:`cosim.warmup`), which makes
each case's plant ahead of the case so that the case finds every compiled object of its FMU
in the object cache (:mod:`cosim.fmubuild.compiler`). Both call the functions here, so that
the pre-build compiles exactly what the case will ask for: the plant data are the same
numbers, the FMU's sources the same text (its GUID is a hash of them).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from cosim.results import atomic_write_text
from cosim.trimchoice import DEFAULT_TRIM, trim_condition

__all__ = ["CasePlant", "characteristic_condition", "case_plant", "build_case_fmu"]


def characteristic_condition(mte_name, level, trim=DEFAULT_TRIM):
    """Where a case's plant is linearised: ``{speed_kt, track_deg, choice, top_kt, mean_kt}``
    (design section 5; :func:`cosim.trimchoice.trim_condition`)."""
    return trim_condition(mte_name, level, trim)


@dataclass(frozen=True)
class CasePlant:
    """One case's trim and linearisation and the plant data of its axis.

    Attributes
    ----------
    condition : dict
        :func:`characteristic_condition` of the case.
    heli : cosim.heli.Helicopter
        The flight model that was trimmed.
    linear : dict
        The linear.json record (:func:`cosim.heli.outputs.linear_record`).
    A, B : numpy.ndarray
        ``x' = A x + B u`` about the trim (SI, rad).
    plant : dict
        The axis' plant record (:func:`cosim.heli.plants.plant_record`).
    """

    condition: dict
    heli: object
    linear: dict
    A: object
    B: object
    plant: dict


def case_plant(mte_name, level, axis, trim=DEFAULT_TRIM, aircraft=None):
    """The :class:`CasePlant` of one case: one trim at its :func:`characteristic_condition`
    (choice ``trim``) and one linearisation give both linear.json and the ``axis`` plant data.
    ``aircraft`` is the flight model's data file (None: the Lynx)."""
    from cosim.heli import Helicopter
    from cosim.heli.outputs import linear_record
    from cosim.heli.plants import plant_record

    cond = characteristic_condition(mte_name, level, trim)
    heli = Helicopter(aircraft=aircraft)
    trimmed = heli.trim(cond["speed_kt"], track_deg=cond["track_deg"])
    record, A, B = linear_record(heli, trimmed)
    return CasePlant(cond, heli, record, A, B, plant_record(heli, trimmed, A, B, axis))


def build_case_fmu(plant, axis, out_dir):
    """Write ``plant`` (an axis' plant record) as ``out_dir/plant/<axis>.json`` and build its
    FMI 2.0 plant FMU into ``out_dir`` (Modelica in ``out_dir/modelica``); the FMU's path."""
    from cosim import fmubuild

    out = Path(out_dir)
    plant_dir = out / "plant"
    plant_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(plant_dir / f"{axis}.json", json.dumps(plant, indent=2) + "\n")
    built = fmubuild.build_all(plants_dir=plant_dir, out_dir=out, modelica_dir=out / "modelica", fmi_versions=("2",),
                               reference=False)
    return built[0].path
