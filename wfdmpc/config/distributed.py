"""Scenario section of the distributed controller: ADMM (``[distributed.admm]``), deadlines,
verification, link impairment."""

from __future__ import annotations

from wfdmpc.config.admm import AdmmConfig
from wfdmpc.config.base import Section, field

# keys that moved from [distributed] into [distributed.admm] (scenario files before 0.2 use them)
MOVED_TO_ADMM = ("eps_abs", "eps_rel", "max_iterations", "max_wall_s", "acceleration")


class DistributedConfig(Section):
    admm: AdmmConfig = field(default_factory=AdmmConfig,
                             doc="ADMM stopping rule, penalties and acceleration")
    iteration_timeout_s: float = field(
        0.5, doc="an agent that has not answered an ADMM broadcast by then is silent",
        unit="s", gt=0.0, le=60.0)
    step_timeout_s: float = field(
        3.0, doc="the plant waits this long for setpoints; a turbine without one holds its last",
        unit="s", gt=0.0, le=600.0)
    min_step_wall_s: float = field(
        0.0, doc="the plant takes at least this long per step (1 = real time at h = 1 s; 0 = as "
        "fast as the loop goes)", unit="s", ge=0.0, le=600.0)
    startup_timeout_s: float = field(
        240.0, doc="the launcher waits this long for every role's liveliness token", unit="s",
        gt=0.0, le=3600.0)
    real_time: bool = field(
        False, doc="deployment mode: the ADMM stops at max_wall_s, the plant gives up on a "
        "setpoint after step_timeout_s and paces itself by min_step_wall_s; a step cut by the "
        "deadline is counted. Off (simulation): every step iterates to the tolerance (the "
        "iteration cap still bounds it) and the plant waits for the step's end")
    agents_per_process: int = field(
        0, doc="turbine agents per OS process (1 = one process per turbine, as in a farm where "
        "every controller is its own computer; 0 = automatic: one agent host per CPU core, "
        "the fastest packing measured on a 2-core machine)", ge=0, le=100000)
    verify: bool = field(True, doc="solve the centralized QP on the agents' data every step and "
                         "record the gap (in a separate process: never delays control)")
    # Link impairment of every role's outgoing messages, for tests (wfdmpc.bus.impairment):
    # the transport's substitute for tc netem where the kernel has none.
    link_delay_ms: float = field(0.0, doc="delay added to every message a role publishes "
                                 "(test link impairment; 0 = none)", unit="ms", ge=0.0,
                                 le=10000.0)
    link_loss: float = field(0.0, doc="probability that one transmission of a message is lost "
                             "and resent after link_retransmit_ms (reliable link: it arrives "
                             "late, in order)", ge=0.0, le=0.9)
    link_retransmit_ms: float = field(200.0, doc="retransmission timeout of a lost "
                                      "transmission (Linux TCP's minimum RTO is 200 ms)",
                                      unit="ms", ge=1.0, le=60000.0)
    link_drop: float = field(0.0, doc="probability that a published message is discarded for "
                             "good (robustness tests only: a reliable link never does this)",
                             ge=0.0, le=1.0)
    link_seed: int = field(0, doc="seed of the link impairment's draws (each process also "
                           "mixes in its own name)", ge=0, le=2**31 - 1)
