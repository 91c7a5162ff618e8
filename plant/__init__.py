"""The plant: a WFSim-class 2-D dynamic wake model with actuator-disk turbines (DESIGN §2).

Agreement with WFSim (its 'sowfa 9 turbine' case at C'_T = 2 from a uniform start, reference
``shared/reference/wfsim-9turb-greedy.json``): with ``[plant.numerics] stress_stencil = "wfsim"``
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

from plant.farm import SOLVER_VERSION, PlantMeasurement, WindFarm
from plant.spinup import cache_path, default_cache_dir, spun_up_farm, spun_up_with_available_power

__all__ = ["SOLVER_VERSION", "PlantMeasurement", "WindFarm", "cache_path", "default_cache_dir",
           "spun_up_farm", "spun_up_with_available_power"]
