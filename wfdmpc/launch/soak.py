"""The soak: a long distributed run under a seeded random fault plan over lossy links, checked.

:func:`random_fault_plan` draws, about every ``every_s`` simulated seconds, an event on 1–3
agents that are healthy then: each is killed and restarted ``down_s`` later, or frozen (SIGSTOP)
for ``freeze_s``. The plan passes :func:`~wfdmpc.launch.faults.check_plan` by construction.
:func:`soak_checks` then reads what the run left on disk and states, one verdict per rule:

- the run completed; 0 C'_T bound and rate violations; 0 missed steps for live turbines;
- every verified step within ``gap_tol`` of the centralized QP over its live set;
- a frozen agent is not live while frozen (after the detection allowance ``detect_s``);
- every record is readable: ``timeseries.nc`` (one record per step), every line of
  ``verification.jsonl``, every role report.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wfdmpc.launch.faults import Fault, check_plan

LINK_LOSS = 0.002  # 0.2 % of transmissions lost and resent (issue 12)


@dataclass(frozen=True)
class SoakPlan:
    """Parameters of the random plan; times in simulated seconds."""

    seed: int = 0
    every_s: float = 60.0  # mean spacing of fault events (drawn in [0.75, 1.25] × every_s)
    max_agents: int = 3  # agents per event, drawn in 1..max_agents
    down_s: tuple[float, float] = (10.0, 30.0)  # a killed agent is restarted this much later
    freeze_s: tuple[float, float] = (10.0, 20.0)  # how long a frozen agent stays stopped
    margin_s: float = 5.0  # every fault ends this long before the run does


def random_fault_plan(n_turbines: int, duration_s: float, plan: SoakPlan) -> list[Fault]:
    """A consistent fault plan (sorted) for a run of ``duration_s``; see module doc."""
    rng = np.random.default_rng(plan.seed)
    busy_until = np.zeros(n_turbines)  # an agent is faulted until then
    faults: list[Fault] = []
    t = plan.every_s * rng.uniform(0.75, 1.25)
    longest = max(plan.down_s[1], plan.freeze_s[1])
    while t + longest + plan.margin_s < duration_s:
        free = np.flatnonzero(busy_until < t)
        k = min(int(rng.integers(1, plan.max_agents + 1)), free.size)
        at = round(t, 1)
        for turbine in rng.choice(free, size=k, replace=False):
            if rng.random() < 0.5:
                down = round(float(rng.uniform(*plan.down_s)), 1)
                faults += [Fault(at, "kill", int(turbine)),
                           Fault(round(at + down, 1), "restart", int(turbine))]
                busy_until[turbine] = at + down + 1.0
            else:
                dur = round(float(rng.uniform(*plan.freeze_s)), 1)
                faults.append(Fault(at, "freeze", int(turbine), dur))
                busy_until[turbine] = at + dur + 1.0
        t += plan.every_s * rng.uniform(0.75, 1.25)
    check_plan(faults)
    return sorted(faults)


@dataclass
class Verdict:
    rule: str
    ok: bool | None  # None: informational, not one of the soak's rules
    detail: str


def _read_jsonl(path: Path) -> tuple[list[dict], int]:
    """Records of a JSON-lines file and how many lines did not parse."""
    rows, bad = [], 0
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                bad += 1
    return rows, bad


def soak_checks(run_dir: Path, summary: dict, faults: list[Fault], h_s: float, *,
                gap_tol: float = 1e-3, detect_s: float = 5.0) -> list[Verdict]:
    """The verdicts of a finished soak run in ``run_dir`` (see module doc)."""
    import xarray as xr

    run_dir = Path(run_dir)
    out = [Verdict("run complete", summary.get("status") == "complete",
                   f"status {summary.get('status')}, {summary.get('steps')} of "
                   f"{summary.get('steps_planned')} steps")]
    bounds = (summary.get("ct_bound_violations"), summary.get("ct_rate_violations"))
    out.append(Verdict("0 C'_T bound and rate violations", bounds == (0, 0),
                       f"bound {bounds[0]}, rate {bounds[1]}"))
    out.append(Verdict("0 missed steps for live turbines", summary.get("steps_missed") == 0,
                       f"steps_missed {summary.get('steps_missed')}"))
    records, bad_lines = _read_jsonl(run_dir / "verification.jsonl")
    verified = [r for r in records if r.get("verified")]
    gaps = np.array([r["max_ct_gap"] for r in verified], dtype=float)
    worst = float(np.nanmax(gaps)) if gaps.size else math.nan
    out.append(Verdict(f"every verified step within {gap_tol:g} of the centralized QP",
                       bool(gaps.size) and bool(np.all(gaps <= gap_tol)),
                       f"{gaps.size} verified of {len(records)} ADMM steps, worst C'_T gap "
                       f"{worst:.3g}"))
    if records and "live_turbines" not in records[0]:
        out.append(Verdict("a frozen agent is not live while frozen", False,
                           "the verification records do not list their live turbines"))
    live_at = {r["step"]: set(r.get("live_turbines", [])) for r in records}
    leaks = []
    for f in (f for f in faults if f.kind == "freeze"):
        first, last = math.ceil((f.at_s + detect_s) / h_s), math.floor(f.end_s / h_s) - 1
        leaks += [(f.spec(), s) for s in range(first, last + 1) if f.number in live_at.get(s, ())]
    out.append(Verdict("a frozen agent is not live while frozen", not leaks,
                       f"{len(leaks)} step(s) counted a frozen agent live "
                       f"{leaks[:3] if leaks else ''}".strip()))
    back, gone = 0, []
    last_step = max(live_at, default=-1)
    for f in (f for f in faults if f.kind in ("freeze", "restart")):
        start = math.ceil((f.end_s + 30.0) / h_s)  # 30 s to start, or to be seen again
        if start > last_step:
            continue
        if any(f.number in live_at.get(s, ()) for s in range(start, last_step + 1)):
            back += 1
        else:
            gone.append(f.spec())
    out.append(Verdict("(informational) thawed and restarted agents take part again", None,
                       f"{back} back, {len(gone)} never live again after their fault "
                       f"{gone[:4] if gone else ''}".strip()))
    problems = []
    try:
        with xr.open_dataset(run_dir / "timeseries.nc") as ds:
            n_rec = int(ds.sizes["time"])
            if n_rec != summary.get("steps"):
                problems.append(f"timeseries.nc holds {n_rec} records, summary {summary['steps']}")
            if not np.all(np.isfinite(ds["farm_power_W"].values)):
                problems.append("timeseries.nc: non-finite farm power")
    except (OSError, ValueError, KeyError) as err:
        problems.append(f"timeseries.nc unreadable: {err}")
    if bad_lines:
        problems.append(f"verification.jsonl: {bad_lines} unreadable line(s)")
    for p in sorted((run_dir / "roles").glob("*.json")):
        try:
            json.loads(p.read_text())
        except (OSError, json.JSONDecodeError) as err:
            problems.append(f"{p.name}: {err}")
    out.append(Verdict("every record readable", not problems, "; ".join(problems) or
                       f"timeseries.nc, {len(records)} verification lines, "
                       f"{len(list((run_dir / 'roles').glob('*.json')))} role reports"))
    return out
