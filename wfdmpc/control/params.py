"""QP parameters of a scenario: the controller's model of the turbines and its weights."""

from __future__ import annotations

from wfdmpc.config import Scenario
from wfdmpc.qp.instance import QPParameters


def qp_parameters(scenario: Scenario) -> QPParameters:
    """The farm QP of docs/design.md §4 for ``scenario`` (rated cap only if the plant has one)."""
    p, c = scenario.plant, scenario.control
    rated = p.turbines.rated_power_W if (c.rated_cap and p.turbines.rated_power_W > 0) else None
    ct_max = p.turbines.ct_max
    if p.turbines.model == "rotor":  # a real rotor cannot go beyond its greedy C'_T
        # imported here: the rotor's tables pull scipy.interpolate (0.2 s of every agent host's
        # and the aggregator's start-up), which the actuator-disk turbines never need
        from plant.rotor import greedy_ct_prime

        ct_max = min(ct_max, greedy_ct_prime())
    return QPParameters(
        h_s=p.time.h, tau_s=p.turbines.tau_s, horizon=c.horizon, rho_air_kgm3=p.site.rho_air_kgm3,
        diameter_m=p.turbines.diameter, powerscale=p.turbines.powerscale,
        ct_min=p.turbines.ct_min, ct_max=ct_max, dct_max=c.dct_max,
        p_rated_W=rated, q=c.q, r=c.r, w=c.w, s=c.s,
    )
