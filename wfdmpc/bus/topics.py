"""THE topic table of the bus: one row per topic, from which everything else is derived.

Each :class:`Topic` names its key (relative to the farm prefix ``wfdmpc/<farm>``; ``{i}`` marks
a per-turbine key), the message kind it carries (a :class:`~wfdmpc.bus.schema.Kind`, whose layout
is in :mod:`wfdmpc.bus.schema`; ``None`` for text/token topics), the roles that publish it and
the roles that subscribe to it. Derived from :data:`TOPICS`:

* the key helpers and the key table of :mod:`wfdmpc.bus.keys` (and of docs/architecture.md),
* every role's subscriptions (:func:`subscriptions`),
* the router's ACL, publish *and* subscribe rights per certificate CN
  (:func:`wfdmpc.bus.security.build_acl`).

A new message kind is one row here plus its schema in :mod:`wfdmpc.bus.schema`.

Roles whose identity is a turbine or a set of them (:data:`TURBINE_ROLES`: ``agent`` = agent
``i``; ``host`` = an agent host, one process holding several whole agents) get the per-turbine
topics of their own turbine(s) only; every other role gets all turbines'. A per-host topic
(``index="host"``: ``{i}`` is the agent host's id, e.g. ``admm/host/<h>``) is put by host ``h``
on its own key only — or by the plant, for every host (its turbines' measurements, one message
per host: ``plant/meas/host/<h>``, which only host ``h`` of the agent roles may read). Control
is split by sender so that a key names who may have sent it: only the launcher or an operator
may start or abort the run (``control``), only the plant announces its steps (``plant/step``)
and the end of a run (``plant/end``); :data:`CONTROL_COMMANDS` says which commands each of these
keys may carry, and every role drops (and counts) anything else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from wfdmpc.bus.schema import Command, Kind


@dataclass(frozen=True)
class Topic:
    """One row: ``path`` below the farm prefix; ``kind`` None for text or liveliness topics."""

    name: str
    path: str
    kind: Kind | None
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]
    doc: str
    index: str = "turbine"  # what ``{i}`` names: a turbine, or an agent host ("host")

    @property
    def indexed(self) -> bool:
        """True if the key has an ``{i}`` chunk (a turbine's or a host's)."""
        return "{i}" in self.path

    @property
    def per_turbine(self) -> bool:
        return self.indexed and self.index == "turbine"

    @property
    def per_host(self) -> bool:
        """``{i}`` is an agent host's id (one key per host, put by that host only)."""
        return self.indexed and self.index == "host"


# Roles, in the order the key table lists them. ``operator``: a person or tool entitled to abort
# the farm; ``monitor``: subscribe-only live view (publishes nothing, not even a token);
# ``recorder``: a passive witness of all schema traffic; ``tool``: diagnostics (benchmarks).
ROLES: Final = ("plant", "agent", "host", "aggregator", "reference", "launcher", "operator",
                "recorder", "monitor", "tool")
TURBINE_ROLES: Final = frozenset({"agent", "host"})
# Every role but the monitor declares a liveliness token (alive/<role>/<id>).
TOKEN_ROLES: Final = tuple(r for r in ROLES if r != "monitor")
_RUN = ("plant", "agent", "host", "aggregator", "reference")  # the roles of a running farm
_AGENTS = ("agent", "host")  # who speaks for a turbine's agent

TOPICS: Final[tuple[Topic, ...]] = (
    Topic("measurement", "plant/meas/{i}", Kind.MEASUREMENT, ("plant",),
          (*_AGENTS, "aggregator", "recorder", "monitor"), "what turbine i measured"),
    Topic("host_measurements", "plant/meas/host/{i}", Kind.HOST_MEASUREMENTS, ("plant",),
          ("host", "aggregator", "recorder", "monitor"),
          "what agent host h's turbines measured, one message", index="host"),
    Topic("setpoint", "plant/setpoint/{i}", Kind.SETPOINT, _AGENTS,
          ("plant", "recorder", "monitor"), "turbine i's power setpoint for the step"),
    Topic("host_setpoints", "plant/setpoint/host/{i}", Kind.HOST_SETPOINTS, ("host",),
          ("plant", "recorder", "monitor"), "agent host h's agents' setpoints, one message",
          index="host"),
    Topic("reference", "reference", Kind.REFERENCE, ("reference",),
          ("aggregator", "plant", "recorder", "monitor"),
          "farm power reference over the horizon (the plant records it)"),
    Topic("step_data", "agent/stepdata/{i}", Kind.STEP_DATA, _AGENTS,
          ("aggregator", "recorder"), "the QP data agent i used (verified)"),
    Topic("host_step_data", "agent/stepdata/host/{i}", Kind.HOST_STEP_DATA, ("host",),
          ("aggregator", "recorder"), "agent host h's agents' QP data, one message",
          index="host"),
    Topic("admm_iterate", "admm/iterate/{i}", Kind.ADMM_ITERATE, _AGENTS,
          ("aggregator", "recorder"), "agent i's local ADMM iterate"),
    Topic("host_iterates", "admm/host/{i}", Kind.HOST_ITERATES, ("host",),
          ("aggregator", "recorder"), "agent host h's agents' iterates, one batch", index="host"),
    Topic("admm_broadcast", "admm/broadcast", Kind.ADMM_BROADCAST, ("aggregator",),
          (*_AGENTS, "recorder"), "price and mean force for the next local solve"),
    Topic("admm_done", "admm/done", Kind.ADMM_DONE, ("aggregator",),
          ("plant", "recorder", "monitor"), "step decided; the live set"),
    Topic("verification", "verify", Kind.VERIFICATION, ("aggregator",),
          ("recorder", "monitor"), "distributed vs centralized answer"),
    Topic("control", "control", Kind.CONTROL, ("launcher", "operator"),
          (*_RUN, "recorder", "monitor"), "START, or STOP = abort the run"),
    Topic("plant_step", "plant/step", Kind.CONTROL, ("plant",),
          ("reference", "launcher", "operator", "recorder", "monitor"), "STEP: step t begins"),
    Topic("plant_end", "plant/end", Kind.CONTROL, ("plant",),
          (*_AGENTS, "aggregator", "reference", "launcher", "operator", "recorder", "monitor"),
          "STOP: the run is over"),
    Topic("fault_event", "fault", Kind.FAULT_EVENT, ("launcher",),
          ("recorder", "monitor"), "a fault the launcher injected"),
)

# Which Control commands each control topic may carry (anything else is dropped and counted).
CONTROL_COMMANDS: Final[dict[str, frozenset[Command]]] = {
    "control": frozenset({Command.START, Command.STOP}),
    "plant_step": frozenset({Command.STEP}),
    "plant_end": frozenset({Command.STOP}),
}

# Topics with role/id chunks instead of a turbine (not schema messages): UTF-8 text records and
# liveliness tokens. Every role may put its own role's; these subscribers may read them.
TEXT_TOPICS: Final = ("log", "result")
TEXT_SUBSCRIBERS: Final = ("launcher", "recorder", "monitor")

TOPIC_BY_NAME: Final[dict[str, Topic]] = {t.name: t for t in TOPICS}


def topic(name: str) -> Topic:
    """The row named ``name``; ValueError naming the allowed names otherwise."""
    row = TOPIC_BY_NAME.get(name)
    if row is None:
        raise ValueError(f"topic = {name!r} is unknown (allowed: {', '.join(TOPIC_BY_NAME)})")
    return row


def check_role(role: str) -> str:
    if role not in ROLES:
        raise ValueError(f"role = {role!r} is unknown (allowed: {', '.join(ROLES)})")
    return role


def published_by(role: str) -> tuple[Topic, ...]:
    """The topics ``role`` may publish."""
    check_role(role)
    return tuple(t for t in TOPICS if role in t.publishers)


def subscribed_by(role: str) -> tuple[Topic, ...]:
    """The topics ``role`` subscribes to (and may be delivered)."""
    check_role(role)
    return tuple(t for t in TOPICS if role in t.subscribers)


def _check_table() -> None:
    """The table's own invariants, checked at import: a broken row fails loudly, at once."""
    names = [t.name for t in TOPICS]
    paths = [t.path for t in TOPICS]
    if len(set(names)) != len(names) or len(set(paths)) != len(paths):
        raise RuntimeError("wfdmpc.bus.topics: topic names and paths must be unique")
    for t in TOPICS:
        for role in (*t.publishers, *t.subscribers):
            if role not in ROLES:
                raise RuntimeError(f"topic {t.name}: unknown role {role!r}")
        if "monitor" in t.publishers:
            raise RuntimeError(f"topic {t.name}: the monitor publishes nothing")
        if t.index not in ("turbine", "host"):
            raise RuntimeError(f"topic {t.name}: index must be 'turbine' or 'host'")
        if t.per_host and t.publishers not in (("host",), ("plant",)):
            raise RuntimeError(f"topic {t.name}: a per-host key is put by its host only, or "
                               "by the plant (which measures every turbine)")
        if (t.kind is Kind.CONTROL) != (t.name in CONTROL_COMMANDS):
            raise RuntimeError(f"topic {t.name}: control topics need their CONTROL_COMMANDS")


_check_table()


def key_table() -> str:
    """The key table (docs/architecture.md quotes it verbatim), generated from :data:`TOPICS`."""
    rows = [(f"wfdmpc/<farm>/{t.path.replace('{i}', '<h>' if t.per_host else '<i>')}",
             t.kind.name if t.kind is not None else "-",
             ", ".join(t.publishers), ", ".join(t.subscribers),
             "yes" if t.per_turbine else "per host" if t.per_host else "no") for t in TOPICS]
    everyone = "every role (its own)"
    rows += [(f"wfdmpc/<farm>/{name}/<role>/<id>", "UTF-8 text", everyone,
              ", ".join(TEXT_SUBSCRIBERS), "no") for name in TEXT_TOPICS]
    rows += [("wfdmpc/<farm>/alive/<role>/<id>", "liveliness", "every role but monitor (own)",
              "every role", "no"),
             ("wfdmpc/<farm>/probe/<name>", "free bytes", "tool", "tool", "no")]
    head = ("key", "kind", "published by", "subscribed by", "per turbine")
    widths = [max(len(r[c]) for r in (head, *rows)) for c in range(len(head))]
    rule = "  ".join("=" * w for w in widths)

    def line(r: tuple[str, ...]) -> str:
        return "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip()

    return "\n".join([rule, line(head), rule, *map(line, rows), rule])
