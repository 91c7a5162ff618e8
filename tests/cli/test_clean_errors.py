"""Bad input of every kind exits 2 with one line naming the file, field or endpoint and what is
allowed — never a traceback (unless --debug) — and within a bounded time."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wfdmpc.bus.zconfig import free_loopback_port
from wfdmpc.cli import main

ENV = {**os.environ, "WFDMPC_DEBUG": "0"}


def _cli(*args: str, cwd: Path | None = None, timeout_s: float = 180.0):
    """``python -m wfdmpc ARGS`` in a fresh process: (exit code, stderr, wall seconds)."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "wfdmpc", *args], capture_output=True,
                          text=True, timeout=timeout_s, cwd=cwd, env=ENV, check=False)
    return proc.returncode, proc.stderr, time.monotonic() - t0


def _no_traceback(stderr: str) -> None:
    assert "Traceback" not in stderr, stderr
    assert "internal error" not in stderr, stderr


@pytest.fixture
def binary(tmp_path) -> Path:
    path = tmp_path / "blob.bin"
    path.write_bytes(bytes(range(256)) * 4)
    return path


@pytest.mark.parametrize(("argv", "needle"), [
    (["run", "{bin}"], "not a scenario file"),
    (["mpc", "solve", "{bin}"], "not a QP instance file"),
    (["scenarios", "import", "{bin}"], "not a layout file"),
    (["run", "wfsim-9turb", "--set", "plant.turbines.ct_initial=5.0"], "ct_initial"),
    (["bench", "mpc", "--steps", "5"], "--steps: 5 is out of range (allowed: ≥ 6)"),
    (["bench", "mpc", "--turbines", "0"], "--turbines: 0 is out of range (allowed: 1..1024)"),
    (["bench", "plant", "--cases", "nope"], "'nope' is neither a scenario file"),
    (["run", "wfsim-9turb", "--mode", "distributed", "--kill-agent", "-1@5"],
     "no turbine -1 (allowed: 1..9"),
    (["run", "wfsim-9turb", "--mode", "distributed", "--restart-agent", "3@5"],
     "agent 3 is not down at 5 s"),
])
def test_bad_input_exits_2_with_one_line(argv, needle, binary, capsys):
    code = None
    try:
        code = main([a.replace("{bin}", str(binary)) for a in argv])
    except SystemExit as exit_:  # argparse's own usage errors
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert needle in err
    _no_traceback(err)


def test_out_naming_a_file_or_an_unwritable_place(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("not a directory")
    assert main(["run", "wfsim-9turb", "--duration", "2", "--out", str(target)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    # /proc refuses new directories whoever we are (the tests may run as root)
    assert main(["run", "wfsim-9turb", "--duration", "2", "--out", "/proc/wfdmpc-out"]) == 2
    err = capsys.readouterr().err
    assert "/proc/wfdmpc-out: cannot write there" in err
    _no_traceback(err)


def test_malformed_signal_csv_is_refused_before_the_spin_up(tmp_path, capsys):
    csv = tmp_path / "p_cmd.csv"
    csv.write_text("time_s,power_W\n0,1e6\n1,oops\n")
    out = tmp_path / "run"
    code = main(["run", "paper-9ms", "--set", f'reference.power_command.source="{csv}"',
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and f"{csv}, line 3: 'oops' is not a number" in err
    assert not out.exists()  # nothing started (no spin-up), nothing written


def test_debug_shows_the_traceback(binary, capsys):
    assert main(["--debug", "run", str(binary)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and "not a scenario file" in err


def test_role_without_connect_says_how_to_start_a_router():
    code, err, _ = _cli("agent", "--turbine", "3")
    assert code == 2 and "--connect" in err and "wfdmpc router --listen" in err
    _no_traceback(err)


def test_role_with_unreachable_router_names_the_endpoint_in_bounded_time():
    endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"  # nobody listens there
    for role in (["agent", "--turbine", "3"], ["aggregator"], ["reference"]):
        # bounded: the role gives up by itself (a hang would hit the subprocess timeout; no
        # wall-time assertion, the machine's load decides how long the interpreter takes)
        code, err, _ = _cli(*role, "--connect", endpoint, timeout_s=180)
        assert code == 2, err
        assert f"cannot reach the Zenoh router at {endpoint}" in err
        assert "wfdmpc router --listen" in err
        _no_traceback(err)


def test_role_with_bad_endpoint_or_turbine():
    code, err, _ = _cli("agent", "--turbine", "3", "--connect", "bogus")
    assert code == 2 and "'bogus' is not an endpoint" in err
    _no_traceback(err)
    code, err, _ = _cli("agent", "--turbine", "99", "--connect", "tcp/127.0.0.1:7447")
    assert code == 2 and "--turbine 99: no such turbine (allowed: 1..64" in err
    _no_traceback(err)


def test_help_says_turbines_count_from_1(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "counted from 1" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["agent", "--help"])
    assert "counted from 1" in capsys.readouterr().out
