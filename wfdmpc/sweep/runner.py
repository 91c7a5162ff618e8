"""Run a sweep: spin each distinct plant up once, then fan the runs out over J processes.

The runs go to a ``ProcessPoolExecutor`` of J ``spawn`` workers (:mod:`wfdmpc.sweep.worker`):
each run loads ``RUN_DIR/scenario.toml`` and writes into ``RUN_DIR`` (its output to ``run.log``);
a run that raises is recorded as failed and the sweep goes on. Finished runs (see
:func:`wfdmpc.sweep.plan.is_finished`) are skipped, which makes an interrupted sweep resumable.
One tqdm bar counts the controlled steps of the whole sweep; it is fed by the ``steps`` field of
the runs' ``summary.json`` (refreshed by every run as it goes).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from plant import cache_path
from wfdmpc.closedloop.warmup_cache import warmup_cache_path
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.sweep import worker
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


def _pending_spinups(runs: list[SweepRun]) -> list[SweepRun]:
    """One run per distinct starting state (spin-up, and the protocol's warm-up when the
    scenario has one) that is not cached yet."""
    seen, todo = set(), []
    for run in runs:
        sc = run.scenario
        path = warmup_cache_path(sc) if sc.run.warmup_s > 0 else cache_path(sc.plant)
        if path in seen:
            continue
        seen.add(path)
        if (sc.plant.time.spinup_s > 0 or sc.run.warmup_s > 0) and not path.exists():
            todo.append(run)
    return todo


def run_sweep(runs: list[SweepRun], out_dir: Path, *, jobs: int | None = None,
              progress: bool = True, meta: dict | None = None) -> SweepResult:
    """Run every unfinished run of ``runs``; write ``out_dir/sweep.json``; return what happened.

    ``jobs``: runs at once (default ``os.cpu_count()``). ``meta`` (e.g. the command line) goes to
    ``out_dir/sweep-meta.json``.
    """
    wall0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for mode in sorted({r.mode for r in runs}):
        check_mode_available(mode)
    jobs = max(1, int(jobs or os.cpu_count() or 1))
    if meta is not None:
        write_json_atomic(out_dir / META_FILE, meta)
    result = SweepResult(records=[])
    todo: list[SweepRun] = []
    for run in runs:
        if is_finished(run):
            result.skipped.append(run.rel_dir)
        else:
            todo.append(run)
    for run in todo:
        prepare_run_dir(run)

    total_steps = sum(r.steps for r in todo)
    bar = tqdm(total=total_steps, unit="step", desc="sweep",
               disable=not progress or not todo, dynamic_ncols=True)
    pool = ProcessPoolExecutor(max_workers=min(jobs, max(1, len(todo))),
                               mp_context=multiprocessing.get_context("spawn"))
    try:
        spin = _pending_spinups(todo)
        if spin:
            bar.set_postfix_str(f"spinning up / warming up {len(spin)} plant(s)")
            futures = {pool.submit(worker.spin_up, str(r.run_dir / SCENARIO_FILE)): r
                       for r in spin}
            for fut, run in futures.items():
                if fut.exception() is not None:  # its runs will fail and log it again
                    (run.run_dir / "spinup.log").write_text(repr(fut.exception()) + "\n")
        bar.set_postfix_str(f"{len(todo)} run(s), {jobs} at once")
        running: dict[Future, SweepRun] = {
            pool.submit(worker.execute, str(r.run_dir / SCENARIO_FILE), str(r.run_dir),
                        f"sweep{os.getpid()}-{k}"): r for k, r in enumerate(todo)}
        done_steps = 0
        while running:
            finished, _ = wait(running, timeout=POLL_S, return_when=FIRST_COMPLETED)
            for fut in finished:
                run = running.pop(fut)
                done_steps += run.steps
                ok = fut.exception() is None and fut.result() == "complete"
                (result.ran if ok else result.failed).append(run.rel_dir)
            live = sum(int((read_summary(r.run_dir) or {}).get("steps", 0))
                       for r in running.values())
            bar.n = min(total_steps, done_steps + live)
            bar.refresh()
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        bar.close()
    pool.shutdown(wait=True)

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
                scenario=run.scenario.name, u_inf_mps=run.scenario.plant.site.u_inf,
                w=run.point.w, s=run.point.s, mode=run.mode, run_dir=run.rel_dir,
                summary=summary, seed=run.seed))
    records = sweep_records(finished)
    out = Path(out_dir) / SWEEP_FILE
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(records, indent=2) + "\n")
    os.replace(tmp, out)
    return records
