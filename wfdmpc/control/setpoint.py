"""From a planned C'_T command to the power setpoint sent to a turbine (paper eq. 12)."""

from __future__ import annotations

import numpy as np

from wfdmpc.qp.instance import QPParameters

SETPOINT_FORMS = ("paper-eq12", "command")


def power_setpoint_W(params: QPParameters, U_mps: np.ndarray, ct_filtered: np.ndarray,
                     ct_command: np.ndarray, form: str = "paper-eq12") -> np.ndarray:
    """The setpoint P_i* in W, shapes (N,).

    ``paper-eq12``: P_i* = κ_P U_i³ ĉ_i(1), ĉ(1) = a ĉ(0) + (1 − a) c(0), the power the model
    predicts for the next step. ``command``: P_i* = κ_P U_i³ c_i(0); a turbine that converts P*
    back to C'_T and lags it then realises exactly the model's ĉ(1).
    """
    if form == "paper-eq12":
        a = params.lag_a
        ct = a * np.asarray(ct_filtered) + (1.0 - a) * np.asarray(ct_command)
    elif form == "command":
        ct = np.asarray(ct_command)
    else:
        raise ValueError(f"setpoint form '{form}' unknown (allowed: {', '.join(SETPOINT_FORMS)})")
    return params.kappa_P * np.asarray(U_mps) ** 3 * ct
