"""CSV sources: accepted formats, interpolation, and clear refusals naming file and line."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.config import ReferenceConfig
from wfdmpc.signals import GridReference, SignalFileError, load_series_csv
from wfdmpc.signals.csv_series import check_coverage, interpolate


def _write(tmp_path, text, name="sig.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_with_header_comments_and_blank_lines(tmp_path):
    path = _write(tmp_path, "# dispatch\ntime_s, power_W\n0, 1e6\n\n10, 3e6\n20,2e6\n")
    s = load_series_csv(path, "power_W")
    assert np.array_equal(s.times_s, [0.0, 10.0, 20.0])
    assert np.array_equal(s.values, [1e6, 3e6, 2e6])
    assert interpolate(s, 5.0) == pytest.approx(2e6)
    assert interpolate(s, 12.5) == pytest.approx(2.75e6)


def test_without_header(tmp_path):
    s = load_series_csv(_write(tmp_path, "0,50.0\n1,49.9\n"), "frequency_Hz")
    assert s.values.tolist() == [50.0, 49.9]


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("time,power\n0,1\n1,2\n", "line 1: header must be 'time_s,power_W'"),
        ("time_s,power_W\n0,1\n2,2\n1,3\n", "line 4: time_s must be strictly increasing"),
        ("0,1\n0,2\n", "line 2: time_s must be strictly increasing"),
        ("0,1\n1,nan\n", "line 2: power_W is not finite"),
        ("0,1\ninf,1\n", "line 2: time_s is not finite"),
        ("0,1\n1,abc\n", "line 2: 'abc' is not a number"),
        ("0,1,2\n", "line 1: expected 2 columns"),
        ("0,-5\n1,2\n", "line 1: power_W = -5 is outside the allowed range"),
        ("0,1\n", "needs at least 2 samples"),
    ],
)
def test_bad_files_are_refused_naming_file_and_line(tmp_path, text, needle):
    path = _write(tmp_path, text)
    with pytest.raises(SignalFileError) as err:
        load_series_csv(path, "power_W", lower=0.0)
    assert str(path) in str(err.value) and needle in str(err.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(SignalFileError, match=r"nope\.csv: cannot read"):
        load_series_csv(tmp_path / "nope.csv", "power_W")


def test_coverage_of_the_run_is_required(tmp_path):
    s = load_series_csv(_write(tmp_path, "time_s,power_W\n1,1\n100,2\n"), "power_W")
    with pytest.raises(SignalFileError, match=r"line 2: time_s starts at 1 s"):
        check_coverage(s, 0.0, 50.0)
    with pytest.raises(SignalFileError, match=r"line 3: time_s ends at 100 s .* until 200 s"):
        check_coverage(load_series_csv(_write(tmp_path, "0,1\n1,1\n100,2\n"), "power_W"),
                       0.0, 200.0)


def _cfg(power=None, frequency=None):
    data = {}
    if power is not None:
        data["power_command"] = {"source": str(power)}
    if frequency is not None:
        data["frequency"] = {"source": str(frequency)}
    return ReferenceConfig.model_validate(data)


def test_csv_sources_drive_the_frequency_block(tmp_path):
    power = _write(tmp_path, "time_s,power_W\n0,60e6\n100,80e6\n", "p.csv")
    # 0.1 Hz under-frequency from t = 0, then a linear fall of 0.01 Hz/s from t = 50 s
    freq = _write(tmp_path, "time_s,frequency_Hz\n0,49.9\n50,49.9\n100,49.4\n", "f.csv")
    ref = GridReference.from_config(_cfg(power, freq), duration_s=100.0, h_s=1.0,
                                    available_power_W=0.0)
    early = ref.at(20.0)
    assert early.p_cmd_W == pytest.approx(64e6)
    assert early.f_meas_Hz == pytest.approx(49.9)
    assert early.dfdt_Hz_per_s == 0.0
    assert early.p_ref_W == pytest.approx(64e6 + 50e6 * 0.1)
    late = ref.at(90.0)  # the derivative filter has settled on the ramp
    assert late.dfdt_Hz_per_s == pytest.approx(-0.01, rel=1e-6)
    assert late.p_ref_W == pytest.approx(78e6 + 50e6 * (50 - 49.5) + 10e6 * 0.01, rel=1e-9)


def test_frequency_in_wrong_unit_and_short_files_are_refused(tmp_path):
    mhz = _write(tmp_path, "time_s,frequency_Hz\n0,50000\n100,50000\n", "f.csv")
    with pytest.raises(SignalFileError, match="frequency_Hz = 50000 is outside"):
        GridReference.from_config(_cfg(frequency=mhz), duration_s=100.0, h_s=1.0,
                                  available_power_W=1e6)
    short = _write(tmp_path, "time_s,power_W\n0,1e6\n50,1e6\n", "p.csv")
    with pytest.raises(SignalFileError, match=r"p.csv, line 3: time_s ends at 50 s"):
        GridReference.from_config(_cfg(power=short), duration_s=100.0, h_s=1.0,
                                  available_power_W=1e6)


def test_relative_paths_resolve_against_base_dir(tmp_path):
    _write(tmp_path, "time_s,power_W\n0,5e6\n10,5e6\n", "p.csv")
    ref = GridReference.from_config(_cfg(power="p.csv"), duration_s=10.0, h_s=1.0,
                                    available_power_W=0.0, base_dir=tmp_path)
    assert ref.at(3.0).p_cmd_W == 5e6


def test_preview_past_the_run_holds_a_csv_at_its_last_value(tmp_path):
    _write(tmp_path, "time_s,power_W\n0,5e6\n100,7e6\n", "p.csv")
    ref = GridReference.from_config(_cfg(power="p.csv"), duration_s=100.0, h_s=1.0,
                                    available_power_W=0.0, base_dir=tmp_path, preview_s=11.0)
    assert ref.at(105.0).p_cmd_W == 7e6 and ref.duration_s == 111.0
    with pytest.raises(ValueError, match="window"):
        ref.at(112.0)
