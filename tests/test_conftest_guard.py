"""The conftest's guard catches what it promises to, in a pytest run of its own.

A subprocess pytest session runs this very conftest (with a shorter grace) over tests that leave an
environment variable set, a child process running, or a module fixture's variable behind, and
over tests that clean up (monkeypatch, a waited child, a child that exits within the grace).
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

CONFTEST = Path(__file__).with_name("conftest.py")

LEAKY = '''
import os, subprocess, sys, time
from pathlib import Path

import pytest


def test_leaves_a_variable():
    os.environ["WFDMPC_GUARD_PROBE"] = "1"


def test_leaves_a_process():
    p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(20)"])
    Path(os.environ["WFDMPC_GUARD_PIDS"]).open("a").write(f"{p.pid}\\n")


def test_restores_with_monkeypatch(monkeypatch):
    monkeypatch.setenv("WFDMPC_GUARD_PROBE", "2")
    monkeypatch.delenv("WFDMPC_GUARD_PIDS")


def test_waits_for_its_process():
    subprocess.run([sys.executable, "-c", "pass"], check=True)


def test_process_exits_within_the_grace():
    subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.3)"])
'''

LEAKY_MODULE = '''
import os

import pytest


@pytest.fixture(scope="module")
def leaky():
    os.environ["WFDMPC_GUARD_MODULE"] = "1"
    yield


def test_one(leaky):
    pass


def test_two(leaky):
    pass
'''


def test_guard_fails_tests_that_leave_state_behind(pytester: pytest.Pytester,
                                                    tmp_path: Path) -> None:
    text = CONFTEST.read_text()
    assert "GRACE_S = 5.0" in text
    pytester.makeconftest(text.replace("GRACE_S = 5.0", "GRACE_S = 2.0"))
    pytester.makepyfile(test_leaky=LEAKY, test_leaky_module=LEAKY_MODULE)
    pids = tmp_path / "pids"
    env_name = "WFDMPC_GUARD_PIDS"
    old = os.environ.get(env_name)
    os.environ[env_name] = str(pids)  # the subprocess session inherits it
    try:
        result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-q", timeout=120)
    finally:
        if old is None:
            os.environ.pop(env_name)
        else:
            os.environ[env_name] = old
        for line in pids.read_text().split() if pids.exists() else []:
            try:
                os.kill(int(line), signal.SIGKILL)
            except ProcessLookupError:
                pass
    out = result.stdout.str()
    # every test's call passes; the leaky tests' teardowns fail, each naming what was left, and
    # so do both modules' last teardowns (the module check sees the sum)
    result.assert_outcomes(passed=7, errors=4)
    assert "ERROR at teardown of test_leaves_a_variable" in out
    assert "WFDMPC_GUARD_PROBE: None -> '1'" in out
    assert "ERROR at teardown of test_leaves_a_process" in out
    assert "still running after 2 s" in out and "time.sleep(20)" in out
    assert "ERROR at teardown of test_two" in out  # the module check, after the module fixture
    assert "WFDMPC_GUARD_MODULE: None -> '1'" in out
    assert "module test_leaky.py left global state behind" in out
    assert "ERROR at teardown of test_process_exits_within_the_grace" in out  # the module's last
    for clean in ("test_leaky.py::test_restores_with_monkeypatch",
                  "test_leaky.py::test_waits_for_its_process",
                  "test_leaky.py::test_process_exits_within_the_grace",
                  "test_leaky_module.py::test_one"):
        assert f"test {clean} left" not in out
