"""Grid signals: the dispatch command P_cmd, the measured frequency and the frequency block.

Pure numerics except :mod:`wfdmpc.signals.csv_series` (the CSV loader). The closed loop uses
:class:`GridReference`.
"""

from wfdmpc.signals.csv_series import SignalFileError, TimeSeries, load_series_csv
from wfdmpc.signals.frequency_block import filtered_derivative, reference_power_W
from wfdmpc.signals.reference import GridReference, ReferenceSample
from wfdmpc.signals.regd import regd_like_signal
from wfdmpc.signals.swing import SwingGrid, pmu_frequency_Hz

__all__ = [
    "GridReference", "ReferenceSample", "SignalFileError", "SwingGrid", "TimeSeries",
    "filtered_derivative", "load_series_csv", "pmu_frequency_Hz", "reference_power_W",
    "regd_like_signal",
]
