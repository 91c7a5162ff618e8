"""The aggregator's audit of a step whose distributed answer missed the centralized one.

When the verifier finds a converged step farther than the gap threshold from the centralized
QP, the farthest turbine is no evidence of who broke the protocol: a lie on the consensus (an
inflated ``state_power_W`` or ``state_force_N``, faked residual scalars that stop ADMM early, a
faked price gain) moves every honest agent. The audit finds the liar by **replaying** each live
agent's part of the step with the agents' own code (:class:`wfdmpc.admm.agent.AdmmAgent`):
agent i is set up from the StepData it published (U, ĉ filtered, c_prev), started from the state
of its start-of-step iterate (:meth:`AdmmAgent.restart_from`) and fed the step's broadcasts in
the order the aggregator sent them (prices, mean thrust, restart flags, Anderson γ). An honest
agent did exactly this, so each of its reported iterates — commands, powers, mean thrust, the
two states, the residual scalars, the Gram row and right-hand side — equals the replayed one up
to rounding; an agent whose reports differ by more than :data:`REL_TOLERANCE` did not run the
protocol on its own data.

The tolerance: the bus carries float64 unchanged and the local solver (DAQP, an active-set
method) is deterministic, so the one difference an honest replay has is the start state, which
the replay recovers as ``state_power_W / α`` (a few ulp off the agent's s_P). On honest steps the
largest deviation seen is ~1e-13 (the unit tests record it); 1e-6 leaves seven orders of
margin and is still far below anything that moves the answer (the gap threshold is 1e-2 C'_T).
Deviations are relative to the larger of the two values and a floor of the field's own scale
(α for powers, β for forces, 1 for C'_T, the agent's ‖x‖ for norms), so that entries near zero
are not judged on their rounding alone.

Cost: K iterations × N live agents local QP solves (~30 µs each with DAQP) plus the agents'
bookkeeping, only on gap steps. Pure: no bus, no files.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.local_qp import LocalInfeasible
from wfdmpc.admm.messages import GAIN_FIELDS, SQUARED_NORM_FIELDS, Broadcast, LocalIterate
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.qp.instance import QPParameters
from wfdmpc.qp.scaling import UNIT_N, UNIT_W

REL_TOLERANCE = 1e-6

# The fields of an evaluated iterate the replay checks (the commands travel beside it).
ARRAY_FIELDS = ("power_W", "mean_force_N", "state_power_W", "state_force_N")
GRAM_FIELDS = ("gram_row", "gram_rhs")


@dataclass(frozen=True)
class AgentTrace:
    """What agent ``turbine`` published for one step: its StepData, its start-of-step iterate
    and its evaluated iterates by iteration (each with its commands C'_T, (M,), or None)."""

    turbine: int
    U_mps: float
    ct_filtered: float
    ct_prev: float
    start: LocalIterate
    iterates: dict[int, tuple[LocalIterate, np.ndarray | None]]


@dataclass(frozen=True)
class StepTrace:
    """One finished ADMM step as the aggregator saw it: the live agents' traces and the
    step's broadcasts in the order sent (broadcast k is the one iterate k answered)."""

    step: int
    live: tuple[int, ...]
    agents: dict[int, AgentTrace]
    broadcasts: tuple[Broadcast, ...]


@dataclass(frozen=True)
class Finding:
    """Agent ``turbine``'s first report that its replay does not reproduce."""

    turbine: int
    iteration: int  # −1: the start-of-step iterate
    field: str
    deviation: float  # relative (see the module docstring)
    reported: float  # the value (largest deviating entry) as reported / as replayed
    replayed: float


@dataclass(frozen=True)
class AuditResult:
    """``failed``: agents whose reports the replay contradicts; ``unaudited``: agents that
    could not be replayed, with why (not accused); ``max_honest_deviation``: the largest
    deviation among the agents that passed (how close an honest replay comes)."""

    step: int
    failed: dict[int, Finding]
    unaudited: dict[int, str]
    passed: tuple[int, ...]
    max_honest_deviation: float
    max_honest_field: str  # the field of that deviation
    local_solves: int


def _array_deviation(reported: np.ndarray, replayed: np.ndarray, floor: float | np.ndarray
                     ) -> tuple[float, int]:
    """(largest relative deviation, its index): |a − b| / max(|a|, |b|, floor) entry by entry;
    a size mismatch or a non-finite entry counts as infinite."""
    if reported.shape != replayed.shape:
        return math.inf, 0
    if reported.size == 0:
        return 0.0, 0
    dev = np.abs(reported - replayed) / np.maximum(
        np.maximum(np.abs(reported), np.abs(replayed)), floor)
    j = int(np.argmax(dev))  # a NaN (from inf or NaN entries) is the maximum
    d = float(dev[j])
    return (d if d == d else math.inf), j


def _scalar_deviation(reported: float, replayed: float, floor: float) -> float:
    if not (math.isfinite(reported) and math.isfinite(replayed)):
        return math.inf
    return abs(reported - replayed) / max(abs(reported), abs(replayed), floor)


def _norm(squared: float) -> float:
    """√ of a reported squared norm; a negative one is no honest report (infinite)."""
    return math.sqrt(squared) if squared >= 0 else math.inf


def _floors(agent: AdmmAgent, replayed: LocalIterate, secant_norms: np.ndarray
            ) -> dict[str, float | np.ndarray]:
    """Each field's floor (its own units): what a rounding-sized error is measured against.
    ``secant_norms``: ‖ΔF_j‖_ρ of the differences the Gram row refers to (oldest first)."""
    x_norm = math.sqrt(max(replayed.x_sq, 0.0)) or 1.0
    rho = max(agent.admm_rho, agent.admm_rho_m)
    # Anderson inner products ⟨ΔF_j, ΔF⟩_ρ and ⟨ΔF_j, F⟩_ρ: near convergence F = x − y is a
    # difference of O(‖x‖) numbers, so its rounding is relative to ‖x‖ (not to ‖F‖), times
    # the norms of the two factors
    x_rho = math.sqrt(rho) * x_norm
    f_norm = math.sqrt(max(replayed.fixed_point_sq, 0.0))
    d_new = secant_norms[-1] if secant_norms.size else 0.0
    return {
        "ct": 1.0,
        "power_W": agent.alpha * UNIT_W, "state_power_W": agent.alpha * UNIT_W,
        "mean_force_N": agent.beta * UNIT_N, "state_force_N": agent.beta * UNIT_N,
        "residual_sq": x_norm, "x_sq": x_norm, "z_sq": x_norm,
        "dual_sq": rho * x_norm, "dual_var_sq": rho * x_norm,
        "fixed_point_sq": math.sqrt(rho) * x_norm,
        "gram_row": x_rho * (secant_norms + d_new) + 1e-300,
        "gram_rhs": x_rho * (secant_norms + f_norm) + 1e-300,
        "gain_power_W": agent.alpha * UNIT_W, "price_gain": abs(replayed.price_gain) or 1.0,
    }


def _compare(agent: AdmmAgent, iteration: int, reported: LocalIterate, replayed: LocalIterate,
             ct_reported: np.ndarray | None, ct_replayed: np.ndarray | None,
             secant_norms: np.ndarray) -> tuple[float, str, Finding | None]:
    """Largest deviation of one iterate and its field, and a Finding for the worst entry if
    it exceeds the tolerance."""
    floor = _floors(agent, replayed, secant_norms)
    # (deviation, field, reported entry, replayed entry) of every field
    devs: list[tuple[float, str, float, float]] = []
    scalars = [(f, float(getattr(reported, f)), float(getattr(replayed, f)))
               for f in GAIN_FIELDS]
    if replayed.evaluated:
        # squared norms are compared as norms: their rounding is relative to the norm
        scalars += [(f, _norm(getattr(reported, f)), _norm(getattr(replayed, f)))
                    for f in SQUARED_NORM_FIELDS]
        arrays = [(f, getattr(reported, f), getattr(replayed, f))
                  for f in (*ARRAY_FIELDS, *GRAM_FIELDS)]
        arrays.append(("ct", np.full(agent.M, np.nan) if ct_reported is None else ct_reported,
                       ct_replayed))
        for name, a, b in arrays:
            va, vb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            d, j = _array_deviation(va, vb, floor[name])
            same = va.shape == vb.shape and va.size > 0
            devs.append((d, name, float(va.flat[j]) if same else float(va.size),
                         float(vb.flat[j]) if same else float(vb.size)))
    for name, a_s, b_s in scalars:
        devs.append((_scalar_deviation(a_s, b_s, float(floor[name])), name, a_s, b_s))
    dev, name, va_j, vb_j = max(devs, key=lambda t: t[0])
    if dev > REL_TOLERANCE:
        return dev, name, Finding(agent.turbine, iteration, name, dev, va_j, vb_j)
    return dev, name, None


def replay_agent(params: QPParameters, settings: AdmmSettings, n_turbines: int,
                 trace: AgentTrace, broadcasts: tuple[Broadcast, ...]
                 ) -> tuple[float, str, Finding | None, int]:
    """Replay one agent's step; returns (largest deviation, its field, first finding or None,
    local solves). ValueError if the agent cannot be replayed (U = 0, a broadcast it cannot
    take)."""
    agent = AdmmAgent(params, trace.turbine, n_turbines, settings)
    first = agent.begin_step(trace.start.step, trace.U_mps, trace.ct_filtered, trace.ct_prev,
                             warm=False)
    agent.restart_from(trace.start.state_power_W, trace.start.state_force_N)
    # the start iterate: its gains must be the StepData's (the replay took its state as given)
    replayed_start = dataclasses.replace(first, state_power_W=trace.start.state_power_W,
                                         state_force_N=trace.start.state_force_N)
    worst, worst_field, finding = _compare(agent, -1, trace.start, replayed_start, None, None,
                                           np.zeros(0))
    if finding is not None:
        return worst, worst_field, finding, 0
    solves = 0
    diagonals: list[float] = []  # ‖ΔF‖_ρ of each new secant, in order (the Gram diagonal)
    for b in broadcasts:
        if b.iteration not in trace.iterates:
            break  # the step ended (or the agent was dropped) before it answered this one
        replayed = agent.iterate(b)
        solves += 1
        reported, ct = trace.iterates[b.iteration]
        row = replayed.gram_row
        if row.size:  # the row's entries refer to the last row.size secants, the new one last
            diagonals.append(math.sqrt(max(float(row[-1]), 0.0)))
        secant_norms = np.array(diagonals[len(diagonals) - row.size:])
        dev, name, finding = _compare(agent, b.iteration, reported, replayed, ct,
                                      agent.iteration_commands(b.iteration), secant_norms)
        if finding is not None:
            return dev, name, finding, solves
        if dev > worst:
            worst, worst_field = dev, name
    return worst, worst_field, None, solves


def audit_step(params: QPParameters, settings: AdmmSettings, n_turbines: int,
               trace: StepTrace) -> AuditResult:
    """Replay every live agent of ``trace``; who the replay contradicts broke the protocol."""
    failed: dict[int, Finding] = {}
    unaudited: dict[int, str] = {}
    passed: list[int] = []
    honest, honest_field, solves = 0.0, "", 0
    for i in trace.live:
        agent_trace = trace.agents.get(i)
        if agent_trace is None:
            unaudited[i] = "no StepData or start-of-step iterate kept"
            continue
        if not agent_trace.U_mps > 0:
            unaudited[i] = "U = 0: its start state has no power part to replay from"
            continue
        try:
            dev, name, finding, n = replay_agent(params, settings, n_turbines, agent_trace,
                                           trace.broadcasts)
        except (ValueError, LocalInfeasible) as exc:  # no proof of a lie: accuse nobody
            unaudited[i] = f"replay failed: {exc}"
            continue
        solves += n
        if finding is not None:
            failed[i] = finding
        else:
            passed.append(i)
            if dev > honest:
                honest, honest_field = dev, name
    return AuditResult(step=trace.step, failed=failed, unaudited=unaudited,
                       passed=tuple(passed), max_honest_deviation=honest,
                       max_honest_field=honest_field, local_solves=solves)
