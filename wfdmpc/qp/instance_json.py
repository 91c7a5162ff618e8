"""One farm-QP instance as JSON ↔ (QPParameters, QPStepData), and a solution as JSON.

Instance keys (all required; ``p_rated_W`` may be null for no rated-power cap)::

    h, tau, M, rho_air_kgm3, diameter, powerscale, ct_min, ct_max, dct_max, p_rated_W, q, r, w,
    s,
    U (m/s, N values), ct_filtered (ĉ(0), N), ct_prev (c(−1), N), p_ref_W (W, M values, k = 1..M)

Instances written before the rename may say ``rho`` (air density, kg/m³) for ``rho_air_kgm3``.
Unknown or missing keys, wrong types and inconsistent lengths are refused with an
:class:`InstanceError` naming the key. Shared by the ``mpc solve`` CLI, the closed loop and ADMM.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData

# JSON key -> QPParameters field, in the documented order.
PARAMETER_KEYS: dict[str, str] = {
    "h": "h_s", "tau": "tau_s", "M": "horizon", "rho_air_kgm3": "rho_air_kgm3",
    "diameter": "diameter_m",
    "powerscale": "powerscale", "ct_min": "ct_min", "ct_max": "ct_max", "dct_max": "dct_max",
    "p_rated_W": "p_rated_W", "q": "q", "r": "r", "w": "w", "s": "s",
}
# JSON key -> QPStepData field; the first three have one entry per turbine.
STEP_KEYS: dict[str, str] = {
    "U": "U_mps", "ct_filtered": "ct_filtered", "ct_prev": "ct_prev", "p_ref_W": "p_ref_W",
}
ALL_KEYS = (*PARAMETER_KEYS, *STEP_KEYS)
RENAMED_KEYS = {"rho": "rho_air_kgm3"}  # old instance key -> new


class InstanceError(ValueError):
    """A QP instance was refused; the message names the key and what is allowed."""


def _number(key: str, value: object, *, nullable: bool = False) -> float | None:
    if value is None and nullable:
        return None
    # bool is an int in Python but never a meaningful number here.
    if isinstance(value, bool) or not isinstance(value, int | float):
        allowed = "a number or null" if nullable else "a number"
        raise InstanceError(f"'{key}' must be {allowed}, got {value!r}")
    if not math.isfinite(value):
        raise InstanceError(f"'{key}' must be finite, got {value!r}")
    return float(value)


def _number_list(key: str, value: object) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise InstanceError(f"'{key}' must be a non-empty list of numbers, got {value!r}")
    return np.array([_number(f"{key}[{i}]", v) for i, v in enumerate(value)], dtype=float)


def instance_from_dict(obj: object) -> tuple[QPParameters, QPStepData]:
    """Validate a decoded JSON object and build the QP's parameters and step data."""
    if not isinstance(obj, dict):
        raise InstanceError(f"an instance must be a JSON object, got {type(obj).__name__}")
    for old, new in RENAMED_KEYS.items():
        if old in obj:
            if new in obj:
                raise InstanceError(f"'{old}' and '{new}' both given; '{old}' is the old name of "
                                    f"'{new}': keep only '{new}'")
            obj = {(new if k == old else k): v for k, v in obj.items()}
    unknown = sorted(set(obj) - set(ALL_KEYS))
    missing = [k for k in ALL_KEYS if k not in obj]
    if unknown:
        raise InstanceError(f"unknown key(s) {', '.join(map(repr, unknown))} "
                            f"(allowed: {', '.join(ALL_KEYS)})")
    if missing:
        raise InstanceError(f"missing key(s) {', '.join(map(repr, missing))}")
    values: dict[str, object] = {}
    for key, field in PARAMETER_KEYS.items():
        if key == "M":
            m = obj[key]
            if isinstance(m, bool) or not isinstance(m, int) or m < 1:
                raise InstanceError(f"'M' must be an integer ≥ 1, got {m!r}")
            values[field] = m
        else:
            values[field] = _number(key, obj[key], nullable=(key == "p_rated_W"))
    try:
        params = QPParameters(**values)
    except ValueError as err:
        raise InstanceError(str(err)) from err
    arrays = {key: _number_list(key, obj[key]) for key in STEP_KEYS}
    n = arrays["U"].size
    for key in ("ct_filtered", "ct_prev"):
        if arrays[key].size != n:
            raise InstanceError(f"'{key}' has {arrays[key].size} entries, 'U' has {n} "
                                "(one per turbine)")
    if arrays["p_ref_W"].size != params.horizon:
        raise InstanceError(f"'p_ref_W' has {arrays['p_ref_W'].size} entries, expected M = "
                            f"{params.horizon} (k = 1..M)")
    if np.any(arrays["U"] < 0):
        raise InstanceError("'U' must be ≥ 0 m/s in every entry")
    for key in ("ct_filtered", "ct_prev"):
        if np.any(arrays[key] < 0):
            raise InstanceError(f"'{key}' must be ≥ 0 in every entry")
    data = QPStepData(**{STEP_KEYS[k]: v for k, v in arrays.items()})
    return params, data


def instance_to_dict(params: QPParameters, data: QPStepData) -> dict:
    """The JSON object of an instance (inverse of :func:`instance_from_dict`)."""
    out: dict[str, object] = {key: getattr(params, field) for key, field in PARAMETER_KEYS.items()}
    out.update({key: getattr(data, field).tolist() for key, field in STEP_KEYS.items()})
    return out


def load_instance(path: str | Path) -> tuple[QPParameters, QPStepData]:
    """Read and validate an instance file."""
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise InstanceError(f"cannot read instance file {path}: {err.strerror}") from err
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as err:
        raise InstanceError(f"{path} is not valid JSON: {err}") from err
    return instance_from_dict(obj)


def solution_to_dict(solution: QPSolution, method: str) -> dict:
    """JSON-ready result: ``ct`` (N lists of M, null if unusable), ``objective`` (J, SI) …"""
    usable = solution.status.usable
    return {
        "ct": solution.ct.tolist() if usable else None,
        "objective": solution.objective if usable else None,
        "status": solution.status.value,
        "solve_s": solution.solve_s,
        "iterations": solution.iterations,
        "method": method,
    }
