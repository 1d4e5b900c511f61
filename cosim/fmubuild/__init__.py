"""The project's FMU build: plant data -> Modelica -> pymoca/CasADi C -> FMI wrapper -> .fmu.

Public API:

- :func:`build_all` (``python -m cosim.fmubuild``, ``make fmus``): every plant file's FMUs.
- :func:`build_native_fmu` (``cosim build-fmu``): one Modelica model to an FMI 2.0/3.0 FMU.
- :func:`build_reference_fmu`: the pythonfmu reference FMU of a plant.
- :func:`load_plant`, :func:`plant_state_space`: plant data files and their realisation.
- :func:`write_axis_model`: the Modelica writer.
- :func:`preload`: the Modelica front end readied before case processes fork.

doStep of the native FMUs: a model that is linear time-invariant (decided symbolically when
the FMU is built) is stepped exactly for the input held over the step, x+ = Phi(h) x +
Gamma(h) u with Phi, Gamma from the matrix exponential (computed in C at the first step and
again only when h or a parameter changes); any other model with RK4 substeps. ``method="rk4"``
(``cosim build-fmu --method rk4``) forces substeps. The FMU's model description and
build description name the method (``wrapper/cosim_core.h`` has the details).

Design section 6 of ../shared/design.md.
"""

from cosim.fmubuild.build import build_all, preload
from cosim.fmubuild.modelica import write_axis_model
from cosim.fmubuild.native import build_native_fmu
from cosim.fmubuild.plantdata import PlantData, find_plants, load_plant, plant_state_space, state_space
from cosim.fmubuild.pyfmu import build_reference_fmu

__all__ = ["build_all", "build_native_fmu", "build_reference_fmu", "load_plant", "find_plants",
           "plant_state_space", "state_space", "PlantData", "write_axis_model", "preload"]
