"""Farm controllers behind one step contract (see :mod:`wfdmpc.control.base`)."""

from wfdmpc.control.base import ControlAction, FarmController, FarmObservation
from wfdmpc.control.params import qp_parameters

__all__ = ["ControlAction", "FarmController", "FarmObservation", "qp_parameters"]
