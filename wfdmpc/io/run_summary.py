"""The run summary (``summary.json``): one typed, versioned model for every writer and reader.

Writers (the closed loop and the plant process through :class:`wfdmpc.io.recorder.RunRecorder`,
the launcher's merge of the role results) build a :class:`RunSummary`; readers (compare, sweep,
report) go through :func:`read_summary`, which also accepts files written before the model
existed (``schema_version`` 1: status ``incomplete``, ``u_inf_ms``) and migrates them.

Only the fields a writer set are written (``model_dump(exclude_unset=True)``), so a summary of a
run with fewer than two steps has no metrics rather than nulls. Status, one of :data:`STATUSES`:
``running`` (being written), ``complete``, ``interrupted`` (SIGINT/SIGTERM or a STOP before the
last step), ``aborted`` (the launcher or an operator put STOP on ``control``: ``aborted`` says
when), ``failed`` (an error). A ``running`` summary whose writer is gone is told apart by
:func:`displayed_status` (the writer's pid on this host, or a stale heartbeat elsewhere).
"""

from __future__ import annotations

import json
import os
import socket
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from wfdmpc.io.summary import plain, write_json_atomic

SCHEMA_VERSION = 2
STATUSES = ("running", "complete", "interrupted", "aborted", "failed")
Status = Literal["running", "complete", "interrupted", "aborted", "failed"]
# a running summary is refreshed every 25 steps; older than this (and not checkable by pid) the
# writer is taken for dead — far above the slowest 25 steps measured (64 turbines distributed)
HEARTBEAT_STALE_S = 900.0

# the keys ``wfdmpc run`` prints and the report's headline table shows, in that order
HEADLINE_KEYS = ("status", "mode", "turbines", "steps", "rms_tracking_error_W", "dF_N", "eF_N",
                 "del_m4_N", "del_m10_N", "ct_bound_violations", "ct_rate_violations",
                 "mpc_solve_s_median", "agent_processes", "agents_per_process", "startup_s",
                 "admm_status_counts", "admm_iterations_median", "admm_iterations_mean",
                 "admm_iterations_max", "max_ct_gap_vs_centralized", "max_rel_objective_gap",
                 "verified_steps", "step_wall_s_median", "step_wall_s_max", "agents_dropped",
                 "agents_rejoined", "rejoin_latency_steps_max", "steps_cut_by_deadline",
                 "steps_missed", "bad_messages_dropped", "wall_s")

# old key -> new key (schema_version 1 → 2)
RENAMED_KEYS = {"u_inf_ms": "u_inf_mps"}
OLD_STATUSES = {"incomplete": "running"}


def _f(doc: str, unit: str = "") -> Any:
    return Field(None, description=doc, json_schema_extra={"unit": unit})


class RunSummary(BaseModel):
    """Everything ``summary.json`` holds. Per-turbine lists are in turbine order WT1..WTN."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)

    schema_version: int = Field(default=SCHEMA_VERSION, description="version of this model")
    # --- the run
    scenario: str | None = _f("scenario name")
    mode: str | None = _f("centralized, proportional or distributed")
    status: Status = Field(default="running",
                           description="running, complete, interrupted, aborted or failed")
    aborted: str | None = _f("why an aborted run stopped (e.g. 'STOP on control at step 4')")
    turbines: int | None = _f("number of turbines N")
    steps_planned: int | None = _f("control steps of the controlled window")
    steps: int | None = _f("control steps recorded so far")
    h_s: float | None = _f("control (and plant) step", "s")
    w: float | None = _f("dynamic-load weight w of the QP")
    s: float | None = _f("load-equalisation split s of the QP")
    u_inf_mps: float | None = _f("free-stream wind speed", "m/s")
    available_power_W: float | None = _f("available (greedy) farm power after the spin-up", "W")
    wall_s: float | None = _f("wall time of the run so far", "s")
    warmup_s: float | None = _f("the protocol's warm-up before the measured window", "s")
    # --- provenance
    wfdmpc_version: str | None = _f("wfdmpc version that wrote the run")
    git_commit: str | None = _f("git commit of the wfdmpc source, when it is a git checkout")
    command_line: list[str] | None = _f("the writer's command line (sys.argv)")
    started_utc: str | None = _f("start of the run, ISO 8601 UTC")
    ended_utc: str | None = _f("end of the run (complete, interrupted or failed), ISO 8601 UTC")
    heartbeat_utc: str | None = _f("last refresh of this file, ISO 8601 UTC")
    host: str | None = _f("host name of the writer")
    pid: int | None = _f("process id of the writer")
    # --- the paper's metrics (wfdmpc.metrics.summarise; present from 2 steps on)
    rms_tracking_error_W: float | None = _f("RMS of farm power minus P_ref", "W")
    dF_N: float | None = _f("dynamic load dF (paper eq. 14), sum over turbines", "N")
    eF_N: float | None = _f("load equalisation eF (paper eq. 15), sum over turbines", "N")
    dF_i_N: list[float] | None = _f("dF per turbine", "N")
    eF_i_N: list[float] | None = _f("eF per turbine", "N")
    del_m4_N: float | None = _f("damage-equivalent load, Wöhler m = 4, sum over turbines", "N")
    del_m10_N: float | None = _f("damage-equivalent load, Wöhler m = 10, sum over turbines", "N")
    del_m4_i_N: list[float] | None = _f("DEL (m = 4) per turbine", "N")
    del_m10_i_N: list[float] | None = _f("DEL (m = 10) per turbine", "N")
    ct_bound_violations: int | None = _f("(step, turbine) pairs with C'_T outside its bounds")
    ct_rate_violations: int | None = _f("(step, turbine) pairs with |ΔC'_T| above its limit")
    pjm_score: float | None = _f("PJM performance score (composite), None if undefined")
    pjm_accuracy: float | None = _f("PJM accuracy part")
    pjm_delay: float | None = _f("PJM delay part")
    pjm_precision: float | None = _f("PJM precision part")
    # --- the loop
    mpc_solve_s_median: float | None = _f("controller wall time per step, median", "s")
    mpc_solve_s_max: float | None = _f("controller wall time per step, maximum", "s")
    plant_step_s_median: float | None = _f("plant wall time per step, median", "s")
    farm_power_mean_W: float | None = _f("mean farm power", "W")
    p_ref_mean_W: float | None = _f("mean farm power reference", "W")
    # --- the wind-speed estimators (closed loop; wfdmpc.closedloop.summary.estimate_errors)
    estimator_rejections: list[int] | None = _f("Kalman gate rejections per turbine")
    estimator_rejections_total: int | None = _f("Kalman gate rejections, all turbines")
    u_estimate_rms_error_mps: list[float] | None = _f(
        "RMS of U_est − U_disk per turbine (U_disk: resolved flow plus ambient field)", "m/s")
    u_estimate_rms_error_mps_max: float | None = _f("the worst turbine's RMS U error", "m/s")
    u_estimate_rms_error_mps_worst_turbine: int | None = _f("index of that turbine (0-based)")
    u_estimate_rms_error_ahead_mps_max: float | None = _f(
        "the worst turbine's RMS of U_est against the speed of the step it is used in", "m/s")
    # --- the plant process (distributed)
    steps_missed: int | None = _f("(step, live turbine) pairs without a fresh setpoint")
    setpoints_clamped: int | None = _f(
        "setpoints the plant's guard replaced by the nearest honest one (agents.setpoint_guard)")
    setpoint_bound_violations: int | None = _f(
        "setpoints whose claimed C'_T was outside its bounds (clamped)")
    setpoint_rate_violations: int | None = _f(
        "setpoints whose claimed C'_T stepped beyond the rate limit from the held one (clamped)")
    setpoint_power_violations: int | None = _f(
        "setpoints whose power did not fit their C'_T at the rotor's recent speeds (clamped)")
    implied_ct_step_max: float | None = _f(
        "largest step of the C'_T a turbine converts a setpoint's power to (true U)")
    applied_ct_step_max: float | None = _f(
        "the same for the power the plant applied (follows U³: not bounded by the rate limit)")
    setpoints_outside_live_set: int | None = _f(
        "fresh setpoints of turbines outside the step's ADMM, not applied")
    setpoints_not_own_host: int | None = _f(
        "setpoints an agent host sent for a turbine that is not its own, dropped (the ACL's "
        "per-turbine keys cannot see inside a host's one message; 0 in a healthy run)")
    reference_rows_recomputed: int | None = _f(
        "steps recorded with the plant's own evaluation of P_ref: the reference role's message "
        "for that time was lost (0 in a healthy run)")
    step_wall_s_median: float | None = _f("wall time per distributed step, median", "s")
    step_wall_s_max: float | None = _f("wall time per distributed step, maximum", "s")
    # --- the launcher's merge of the role results (distributed)
    agent_processes: int | None = _f("turbine-agent processes started (lone agents or hosts)")
    agents_per_process: int | None = _f("most agents in one process (the packing in use)")
    startup_s: float | None = _f("first role started → every role's liveliness token", "s")
    launch_phases_s: dict[str, float] | None = _f(
        "the launcher's wall time by phase, in order: router (start → listening, the launcher "
        "on the bus), roles (→ every token: startup_s), first_step (START → step 0 announced), "
        "stepping, shutdown, merge", "s")
    admm_wall_s_median: float | None = _f("ADMM wall time per step, median", "s")
    iteration_breakdown_ms: dict[str, float] | None = _f(
        "mean ADMM iteration split: aggregator, agents, bus, waiting, total (and iterations)",
        "ms")
    step_breakdown_ms: dict[str, float | None] | None = _f(
        "median control step split: control (measurements out → setpoints in), "
        "agents_step_start, aggregator_gather, admm, and plant_flow after it", "ms")
    steps_cut_by_deadline: int | None = _f("real time: steps the wall-time cap ended early")
    cut_steps_max_ct_gap: float | None = _f("real time: largest C'_T gap of a cut step")
    rejoin_latency_steps_max: float | None = _f(
        "longest restart → rejoin (control steps; inf: never rejoined)")
    rejoin_latency_s_max: float | None = _f("longest restart → rejoin (wall; inf: never)", "s")
    admm_iterations_mean: float | None = _f("ADMM iterations per step, mean")
    admm_iterations_median: float | None = _f("ADMM iterations per step, median")
    admm_iterations_max: int | None = _f("ADMM iterations per step, maximum")
    max_ct_gap_vs_centralized: float | None = _f("largest |c_ADMM − c_centralized| of a step")
    max_rel_objective_gap: float | None = _f("largest relative objective gap to the central QP")
    verified_steps: int | None = _f("steps the verifier re-solved and found within tolerance")
    admm_steps: int | None = _f("steps the aggregator recorded")
    admm_status_counts: dict[str, int] | None = _f("ADMM steps per solver status")
    messages_total: int | None = _f("bus messages sent by all roles")
    bad_messages_dropped: int | None = _f("messages refused on receipt (schema, bounds, codec)")
    rss_MB_per_agent: float | None = _f("peak RSS of an agent process, median", "MB")
    pss_MB_per_agent: float | None = _f("PSS of an agent process, median", "MB")
    agents_dropped: int | None = _f("agents the aggregator excluded during the run")
    drop_detection_s_max: float | None = _f("longest wall time from a fault to its exclusion", "s")
    agents_rejoined: int | None = _f("agents that joined again after a drop")
    admm_steps_skipped: int | None = _f("steps without an ADMM solve (no live agent)")
    control_messages_dropped: int | None = _f(
        "control messages the roles refused (wrong key for the command, implausible step)")
    aggregator_messages_dropped: int | None = _f(
        "iterates the aggregator refused (implausible power, excluded agent, bad extras)")
    agents_excluded_for_lying: list[int] | None = _f(
        "agents excluded for lying: implausible iterates or a failed audit")
    verify_gap_steps: int | None = _f("verified steps farther than 1e-2 (C'_T) from central")
    audited_steps: int | None = _f("converged gap steps whose agents the aggregator replayed")
    agents_excluded_by_audit: list[int] | None = _f(
        "agents whose reports their replay contradicted (excluded)")
    audit_replay_ms_max: float | None = _f("longest audit of a step (all its agents)", "ms")
    acl_denials: int | None = _f("messages the secure router denied (None: no ACL)")
    netns: dict[str, Any] | None = _f("network-namespace deployment: exit codes, placement, …")

    def to_json_dict(self) -> dict[str, Any]:
        """The fields that were set (and the version), as written to ``summary.json``."""
        out = self.model_dump(exclude_unset=True)
        return {"schema_version": self.schema_version, **out}

    def updated(self, **fields: Any) -> RunSummary:
        """A copy with ``fields`` set (validated)."""
        return RunSummary.model_validate({**self.to_json_dict(), **plain(fields)})


def migrate(data: dict[str, Any]) -> dict[str, Any]:
    """A summary dict of any schema version as the current version's keys and statuses."""
    out = {RENAMED_KEYS.get(k, k): v for k, v in data.items()}
    out["status"] = OLD_STATUSES.get(out.get("status", "running"), out.get("status", "running"))
    out["schema_version"] = SCHEMA_VERSION
    return out


def summary_from_dict(data: dict[str, Any], source: str = "summary") -> RunSummary:
    """Validate ``data`` (any schema version) into a :class:`RunSummary`.

    Raises ValueError naming ``source`` and the bad fields.
    """
    try:
        return RunSummary.model_validate(migrate(plain(data)))
    except ValidationError as err:
        bad = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in err.errors())
        raise ValueError(f"{source}: not a run summary ({bad})") from None


def read_summary(path: Path) -> RunSummary:
    """``summary.json`` at ``path`` (a file or a run directory), migrated to this version."""
    path = Path(path)
    if path.is_dir():
        path = path / "summary.json"
    return summary_from_dict(json.loads(path.read_text()), str(path))


def write_summary(path: Path, summary: RunSummary) -> None:
    """Write ``summary`` atomically (a reader never sees half a file)."""
    write_json_atomic(path, summary.to_json_dict())


def utc_now() -> str:
    """Now, ISO 8601 UTC to the millisecond (``2026-12-16T12:00:00.000Z``)."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, owned by someone else
    return True


def displayed_status(summary: RunSummary | dict[str, Any], *, now_utc: datetime | None = None,
                     stale_after_s: float = HEARTBEAT_STALE_S) -> str:
    """The status for a reader: ``running (dead: …)`` when a running run's writer is gone.

    On the writer's host the pid decides; elsewhere (or without a pid) a heartbeat older than
    ``stale_after_s`` does. Other statuses are returned as they are.
    """
    s = summary if isinstance(summary, RunSummary) else summary_from_dict(summary)
    if s.status != "running":
        return s.status
    if s.pid is not None and s.host == socket.gethostname():
        return "running" if _pid_alive(s.pid) else f"running (dead: pid {s.pid} is gone)"
    if s.heartbeat_utc is None:
        return "running (dead: no heartbeat; written by an older wfdmpc or the writer is gone)"
    beat = datetime.strptime(s.heartbeat_utc, "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=UTC)
    age_s = ((now_utc or datetime.now(UTC)) - beat).total_seconds()
    if age_s > stale_after_s:
        return f"running (dead: last heartbeat {age_s:.0f} s ago)"
    return "running"
