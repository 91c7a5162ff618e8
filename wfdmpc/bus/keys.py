"""The Zenoh key space of wfdmpc: every key and selector is built here and nowhere else.

One prefix per farm, ``wfdmpc/<farm>``, so several deployments can share a Zenoh network.
Turbine ids ``<i>`` are zero-based array indices (turbine ``i`` is the paper's WT(i+1)).
``<role>`` and ``<id>`` are chunks of ``[A-Za-z0-9_-]``; an agent's id is its turbine index.

The keys, who publishes and who subscribes to each, are rows of THE topic table
:data:`wfdmpc.bus.topics.TOPICS` (printed by :func:`wfdmpc.bus.topics.key_table`, quoted in
docs/architecture.md); this module only turns its paths into keys and selectors.

Selectors (for subscribers): ``*`` matches one chunk, ``**`` any number of chunks; e.g.
:meth:`FarmKeys.measurements` is ``wfdmpc/<farm>/plant/meas/*`` and :meth:`FarmKeys.alive_all`
is ``wfdmpc/<farm>/alive/**``. A dead process is seen as the DELETE of its ``alive`` token.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from wfdmpc.bus.schema import Kind
from wfdmpc.bus.topics import ROLES, TURBINE_ROLES, subscribed_by
from wfdmpc.bus.topics import TOPICS as TOPIC_ROWS
from wfdmpc.bus.topics import topic as topic_row

ROOT: Final = "wfdmpc"

_CHUNK = re.compile(r"[A-Za-z0-9_-]+")
_INDEX = re.compile(r"0|[1-9][0-9]*")

# topic name -> path below the farm prefix ("{i}" marks a per-turbine key, or a per-host key
# of the topics in PER_HOST_TOPICS: there {i} is the agent host's id), from the table.
TOPICS: Final[dict[str, str]] = {t.name: t.path for t in TOPIC_ROWS}
PER_TURBINE_TOPICS: Final = frozenset(t.name for t in TOPIC_ROWS if t.per_turbine)
PER_HOST_TOPICS: Final = frozenset(t.name for t in TOPIC_ROWS if t.per_host)
INDEXED_TOPICS: Final = PER_TURBINE_TOPICS | PER_HOST_TOPICS


def check_chunk(value: str, what: str) -> str:
    """Return ``value`` if it is one key chunk of ``[A-Za-z0-9_-]``, else raise ValueError."""
    if not isinstance(value, str) or _CHUNK.fullmatch(value) is None:
        raise ValueError(
            f"{what} = {value!r} is not a valid key chunk "
            "(allowed: one or more of A-Z a-z 0-9 _ -; no '/', '*', '$', '?', '#')")
    return value


def _check_turbine(turbine: int) -> int:
    if isinstance(turbine, bool) or not isinstance(turbine, int) or turbine < 0:
        raise ValueError(f"turbine = {turbine!r} is out of range (allowed: an integer ≥ 0)")
    return turbine


@dataclass(frozen=True)
class KeyInfo:
    """What a concrete key names: its topic and turbine (or role/id for alive/log/result).

    For a per-host topic (``admm/host/<h>``) ``turbine`` is the key's index, the host's id, as
    the message's ``turbine`` field is: the endpoint checks the two agree."""

    topic: str
    turbine: int | None = None
    role: str | None = None
    ident: str | None = None


@dataclass(frozen=True)
class FarmKeys:
    """Keys and selectors of one farm deployment (prefix ``wfdmpc/<farm>``)."""

    farm: str

    def __post_init__(self) -> None:
        check_chunk(self.farm, "farm")

    @property
    def prefix(self) -> str:
        return f"{ROOT}/{self.farm}"

    # ---- concrete keys -------------------------------------------------------------------
    def topic_key(self, topic: str, turbine: int | None = None) -> str:
        """Key of ``topic`` (a name of :data:`TOPICS`), with ``turbine`` for per-turbine topics."""
        path = TOPICS.get(topic)
        if path is None:
            raise ValueError(f"topic = {topic!r} is unknown (allowed: {', '.join(TOPICS)})")
        if topic in INDEXED_TOPICS:
            what = "host" if topic in PER_HOST_TOPICS else "turbine"
            if turbine is None:
                raise ValueError(f"topic {topic!r} is per {what}: a {what} index is required")
            return f"{self.prefix}/{path.format(i=_check_turbine(turbine))}"
        if turbine is not None:
            raise ValueError(f"topic {topic!r} is farm-wide: no turbine index allowed")
        return f"{self.prefix}/{path}"

    def measurement(self, turbine: int) -> str:
        return self.topic_key("measurement", turbine)

    def setpoint(self, turbine: int) -> str:
        return self.topic_key("setpoint", turbine)

    def reference(self) -> str:
        return self.topic_key("reference")

    def step_data(self, turbine: int) -> str:
        return self.topic_key("step_data", turbine)

    def admm_iterate(self, turbine: int) -> str:
        return self.topic_key("admm_iterate", turbine)

    def host_measurements(self, host: int) -> str:
        """Key of agent host ``host``'s turbines' measurements, one message per step."""
        return self.topic_key("host_measurements", host)

    def host_setpoints(self, host: int) -> str:
        """Key of agent host ``host``'s agents' setpoints, one message per step."""
        return self.topic_key("host_setpoints", host)

    def host_step_data(self, host: int) -> str:
        """Key of agent host ``host``'s agents' QP data, one message per step."""
        return self.topic_key("host_step_data", host)

    def host_iterates(self, host: int) -> str:
        """Key of agent host ``host``'s batched iterates (the index is the host's id)."""
        return self.topic_key("host_iterates", host)

    def admm_broadcast(self) -> str:
        return self.topic_key("admm_broadcast")

    def admm_done(self) -> str:
        return self.topic_key("admm_done")

    def verification(self) -> str:
        return self.topic_key("verification")

    def control(self) -> str:
        """Run control from the launcher or an operator (START, STOP = abort)."""
        return self.topic_key("control")

    def plant_step(self) -> str:
        """The plant's step announcements (STEP)."""
        return self.topic_key("plant_step")

    def plant_end(self) -> str:
        """The plant's end of the run (STOP)."""
        return self.topic_key("plant_end")

    def fault_event(self) -> str:
        return self.topic_key("fault_event")

    def log(self, role: str, ident: str | int) -> str:
        return f"{self.prefix}/log/{check_chunk(role, 'role')}/{check_chunk(str(ident), 'id')}"

    def result(self, role: str, ident: str | int) -> str:
        return f"{self.prefix}/result/{check_chunk(role, 'role')}/{check_chunk(str(ident), 'id')}"

    def probe(self, name: str) -> str:
        """Diagnostics key (round-trip benchmarks); payloads there are not schema messages."""
        return f"{self.prefix}/probe/{check_chunk(name, 'probe name')}"

    def alive(self, role: str, ident: str | int) -> str:
        """Liveliness token key of process (``role``, ``ident``); ``role`` one of :data:`ROLES`."""
        if role not in ROLES:
            raise ValueError(f"role = {role!r} is unknown (allowed: {', '.join(ROLES)})")
        return f"{self.prefix}/alive/{role}/{check_chunk(str(ident), 'id')}"

    # ---- selectors (wildcards) -----------------------------------------------------------
    def topic_all(self, topic: str) -> str:
        """Selector of every turbine's key of a per-turbine ``topic`` (or the one farm key)."""
        if topic not in TOPICS:
            raise ValueError(f"topic = {topic!r} is unknown (allowed: {', '.join(TOPICS)})")
        return f"{self.prefix}/{TOPICS[topic].format(i='*')}"

    def measurements(self) -> str:
        return self.topic_all("measurement")

    def setpoints(self) -> str:
        return self.topic_all("setpoint")

    def step_data_all(self) -> str:
        return self.topic_all("step_data")

    def admm_iterates(self) -> str:
        return self.topic_all("admm_iterate")

    def host_measurements_all(self) -> str:
        return self.topic_all("host_measurements")

    def host_iterates_all(self) -> str:
        return self.topic_all("host_iterates")

    def logs(self) -> str:
        return f"{self.prefix}/log/**"

    def results(self) -> str:
        return f"{self.prefix}/result/**"

    def alive_all(self, role: str | None = None) -> str:
        """Selector of every liveliness token (of one ``role`` if given)."""
        if role is None:
            return f"{self.prefix}/alive/**"
        if role not in ROLES:
            raise ValueError(f"role = {role!r} is unknown (allowed: {', '.join(ROLES)})")
        return f"{self.prefix}/alive/{role}/*"

    def everything(self) -> str:
        return f"{self.prefix}/**"

    # ---- derived from the topic table ----------------------------------------------------
    def topic_selectors(self, topic: str, turbines: Sequence[int] | None = None,
                        host: int | None = None) -> list[str]:
        """Keys/selectors of ``topic`` for an identity owning ``turbines`` (None: all turbines;
        farm-wide topics ignore it); a per-host topic gives agent host ``host``'s own key
        (None: every host's)."""
        row = topic_row(topic)
        if row.per_host:
            return [self.topic_all(topic)] if host is None else [self.topic_key(topic, host)]
        if not row.per_turbine or turbines is None:
            return [self.topic_all(topic)]
        return [self.topic_key(topic, i) for i in turbines]

    def subscriptions(self, role: str, turbines: Sequence[int] | None = None,
                      host: int | None = None) -> list[tuple[str, Kind]]:
        """(selector, kind) of every schema topic ``role`` subscribes to, per the topic table.

        A turbine role (``agent``, ``host``) must name its ``turbines``: it gets their keys
        only; an agent host names its id too, for its own per-host keys.
        """
        if role in TURBINE_ROLES and turbines is None:
            raise ValueError(f"role {role!r} subscribes per turbine: give its turbines")
        if role == "host" and host is None:
            raise ValueError("role 'host' subscribes to its own per-host keys: give its id")
        return [(sel, t.kind) for t in subscribed_by(role) if t.kind is not None
                for sel in self.topic_selectors(t.name, turbines, host)]

    # ---- parsing -------------------------------------------------------------------------
    def parse(self, key: str) -> KeyInfo:
        """Name the topic (and turbine or role/id) of a concrete key of this farm.

        Raises ValueError for a key outside this farm's key space or with a malformed id.
        """
        head = self.prefix + "/"
        if not key.startswith(head):
            raise ValueError(f"key {key!r} is not under this farm's prefix {head!r}")
        parts = key[len(head):].split("/")
        if len(parts) == 2 and parts[0] == "probe" and _CHUNK.fullmatch(parts[1]):
            return KeyInfo(topic="probe", ident=parts[1])
        if len(parts) == 3 and parts[0] in ("alive", "log", "result"):
            role, ident = parts[1], parts[2]
            if _CHUNK.fullmatch(role) is None or _CHUNK.fullmatch(ident) is None:
                raise ValueError(f"key {key!r}: malformed role/id")
            if parts[0] == "alive" and role not in ROLES:
                raise ValueError(f"key {key!r}: unknown role {role!r}")
            return KeyInfo(topic=parts[0], role=role, ident=ident)
        for topic, path in TOPICS.items():
            pattern = path.split("/")
            if len(pattern) != len(parts):
                continue
            turbine = None
            for want, got in zip(pattern, parts, strict=True):
                if want == "{i}":
                    # Canonical decimal only: "07" or "+7" would alias turbine 7.
                    if _INDEX.fullmatch(got) is None:
                        break
                    turbine = int(got)
                elif want != got:
                    break
            else:
                return KeyInfo(topic=topic, turbine=turbine)
        raise ValueError(f"key {key!r} is not in the wfdmpc key space (see wfdmpc.bus.keys)")

    def turbine_of(self, key: str) -> int:
        """Turbine index of a per-turbine key (``…/plant/meas/7`` → 7); ValueError otherwise."""
        info = self.parse(key)
        if info.turbine is None or info.topic in PER_HOST_TOPICS:
            raise ValueError(f"key {key!r} ({info.topic}) is not a per-turbine key")
        return info.turbine
