"""The plant: a WFSim-class 2-D dynamic wake model with actuator-disk turbines (docs/design.md §2).

Agreement with WFSim (its 'sowfa 9 turbine' case at C'_T = 2 from a uniform start, reference
``tests/data/wfsim-9turb-greedy.json``): with ``[plant.numerics] stress_stencil = "wfsim"``
and ``first_step_relaxation = 0.1`` every turbine's power matches WFSim's within 0.1 % over all
300 s (farm 34.244 MW vs 34.245 MW at 300 s). With the defaults (mirror-symmetric stress stencil,
no first-step relaxation) the farm power at 300 s is 34.30 MW (+0.16 %); per turbine the
difference stays below 2 % after the first 20 s (row 1 within 0.3 %, rows 2 and 3 up to 1.8 %).
The remaining differences come from those WFSim details only: WFSim takes the south face's
|∂u/∂y| one u node downstream and uses the u-row mixing length for v, which breaks mirror
symmetry, and it keeps only 10 % of its first step's solution (``MapSolution`` at k = 1), which
delays its transient by about one step (power up to 23 % apart in the first 3 s). See
:mod:`plant.flow` for how the coupled equations are solved (projection instead of WFSim's
saddle-point LU).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from wfdmpc.lazy import lazy_attributes

if TYPE_CHECKING:
    from plant.cache_files import SOLVER_VERSION, cache_path, default_cache_dir
    from plant.farm import PlantMeasurement, WindFarm
    from plant.spinup import spun_up_farm, spun_up_with_available_power

# attribute -> module that defines it, loaded on first use (PEP 562): a process that needs one
# light module of the package (plant.cache_files, plant.actuator) does not import the solver
_LAZY: dict[str, str] = {
    "SOLVER_VERSION": "plant.cache_files", "default_cache_dir": "plant.cache_files",
    "PlantMeasurement": "plant.farm", "WindFarm": "plant.farm", "cache_path": "plant.cache_files",
    "spun_up_farm": "plant.spinup", "spun_up_with_available_power": "plant.spinup",
}
__all__ = ["SOLVER_VERSION", "PlantMeasurement", "WindFarm", "cache_path", "default_cache_dir",
           "spun_up_farm", "spun_up_with_available_power"]

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)
