"""Run a sweep: spin each distinct plant up once, then fan the runs out over J processes.

Each run is a subprocess ``python -m wfdmpc run RUN_DIR/scenario.toml --out RUN_DIR`` (its output
goes to ``RUN_DIR/run.log``), so a crash or a distributed deployment inside one run cannot take the
sweep down. Finished runs (see :func:`wfdmpc.sweep.plan.is_finished`) are skipped, which makes an
interrupted sweep resumable. One tqdm bar counts the controlled steps of the whole sweep; it is fed
by the ``steps`` field of the runs' ``summary.json`` (refreshed by every run as it goes).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

from wfdmpc.io.summary import write_json_atomic
from wfdmpc.sweep.plan import (
    SCENARIO_FILE,
    SweepRun,
    is_finished,
    prepare_run_dir,
    read_summary,
)
from wfdmpc.sweep.records import FinishedRun, sweep_records

SWEEP_FILE = "sweep.json"
META_FILE = "sweep-meta.json"
POLL_S = 0.5  # how often the progress bar reads the running runs' summaries


class SweepError(RuntimeError):
    """The sweep cannot start (e.g. a mode that is not available in this installation)."""


@dataclass
class SweepResult:
    """What happened: records of every finished run and the names of the ones that failed."""

    records: list[dict]
    ran: list[str] = field(default_factory=list)  # rel dirs run now
    skipped: list[str] = field(default_factory=list)  # rel dirs already finished
    failed: list[str] = field(default_factory=list)  # rel dirs whose run did not complete
    wall_s: float = 0.0


def check_mode_available(mode: str) -> None:
    """Refuse a sweep whose mode cannot run here, before anything starts."""
    if mode != "distributed":
        return
    try:
        from wfdmpc.launch import run_distributed  # noqa: F401
    except ImportError as err:
        raise SweepError(
            "mode 'distributed' needs wfdmpc.launch.run_distributed, which is not available in "
            f"this installation ({err}); run the sweep with --mode centralized") from None


class _Processes:
    """The subprocesses this sweep started, so an interrupt can stop exactly those."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._procs: set[subprocess.Popen] = set()
        self.stopping = False

    def run(self, args: list[str], log_path: Path) -> int:
        with open(log_path, "w") as log:
            with self._lock:
                if self.stopping:
                    return -1
                proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, start_new_session=True)
                self._procs.add(proc)
            try:
                return proc.wait()
            finally:
                with self._lock:
                    self._procs.discard(proc)

    def stop_all(self, grace_s: float = 5.0) -> None:
        with self._lock:
            self.stopping = True
            procs = list(self._procs)
        for proc in procs:  # each run leads its own session: signal its whole group
            try:
                os.killpg(proc.pid, 15)
            except (ProcessLookupError, PermissionError):
                pass
        deadline = time.monotonic() + grace_s
        for proc in procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, 9)
                except (ProcessLookupError, PermissionError):
                    pass


def _run_command(scenario_path: Path, run_dir: Path) -> list[str]:
    return [sys.executable, "-m", "wfdmpc", "run", str(scenario_path), "--out", str(run_dir),
            "--quiet"]


def _spinup_command(scenario_path: Path) -> list[str]:
    return [sys.executable, "-m", "wfdmpc.sweep.spinup", str(scenario_path)]


def _pending_spinups(runs: list[SweepRun]) -> list[SweepRun]:
    """One run per distinct plant configuration whose spin-up is not cached yet."""
    from plant import cache_path

    seen, todo = set(), []
    for run in runs:
        path = cache_path(run.scenario.plant)
        if path in seen:
            continue
        seen.add(path)
        if run.scenario.plant.time.spinup_s > 0 and not path.exists():
            todo.append(run)
    return todo


def run_sweep(runs: list[SweepRun], out_dir: Path, *, jobs: int | None = None,
              progress: bool = True, meta: dict | None = None) -> SweepResult:
    """Run every unfinished run of ``runs``; write ``out_dir/sweep.json``; return what happened.

    ``jobs``: runs at once (default ``os.cpu_count()``). ``meta`` (e.g. the command line) goes to
    ``out_dir/sweep-meta.json``.
    """
    from tqdm import tqdm

    wall0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for mode in sorted({r.mode for r in runs}):
        check_mode_available(mode)
    jobs = max(1, int(jobs or os.cpu_count() or 1))
    if meta is not None:
        write_json_atomic(out_dir / META_FILE, meta)
    result = SweepResult(records=[])
    todo = []
    for run in runs:
        (result.skipped if is_finished(run) else todo).append(run)
    result.skipped = [r.rel_dir for r in result.skipped]
    for run in todo:
        prepare_run_dir(run)

    procs = _Processes()
    bar = tqdm(total=sum(r.steps for r in todo), unit="step", desc="sweep",
               disable=not progress or not todo, dynamic_ncols=True)
    try:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            spin = _pending_spinups(todo)
            if spin:
                bar.set_postfix_str(f"spinning up {len(spin)} plant(s)")
                futures = [pool.submit(procs.run, _spinup_command(r.run_dir / SCENARIO_FILE),
                                       r.run_dir / "spinup.log") for r in spin]
                for fut in futures:
                    fut.result()  # a failed spin-up shows again (and is logged) in its runs
            bar.set_postfix_str(f"{len(todo)} run(s), {jobs} at once")
            running: dict[Future, SweepRun] = {
                pool.submit(procs.run, _run_command(r.run_dir / SCENARIO_FILE, r.run_dir),
                            r.run_dir / "run.log"): r for r in todo}
            done_steps = 0
            while running:
                finished, _ = wait(running, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for fut in finished:
                    run = running.pop(fut)
                    done_steps += run.steps
                    summary = read_summary(run.run_dir) or {}
                    ok = fut.result() == 0 and summary.get("status") == "complete"
                    (result.ran if ok else result.failed).append(run.rel_dir)
                live = sum(int((read_summary(r.run_dir) or {}).get("steps", 0))
                           for r in running.values())
                bar.n = min(bar.total, done_steps + live)
                bar.refresh()
    except BaseException:
        procs.stop_all()
        raise
    finally:
        bar.close()

    result.records = collect_records(runs, out_dir)
    result.wall_s = time.perf_counter() - wall0
    return result


def collect_records(runs: list[SweepRun], out_dir: Path) -> list[dict]:
    """Records of every complete run of ``runs``; writes ``out_dir/sweep.json``."""
    finished = []
    for run in runs:
        summary = read_summary(run.run_dir)
        if summary and summary.get("status") == "complete" and is_finished(run):
            finished.append(FinishedRun(
                scenario=run.scenario.name, u_inf_ms=run.scenario.plant.site.u_inf,
                w=run.point.w, s=run.point.s, mode=run.mode, run_dir=run.rel_dir,
                summary=summary))
    records = sweep_records(finished)
    out = Path(out_dir) / SWEEP_FILE
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(records, indent=2) + "\n")
    os.replace(tmp, out)
    return records
