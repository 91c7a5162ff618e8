"""The Zenoh key space of wfdmpc: every key and selector is built here and nowhere else.

One prefix per farm, ``wfdmpc/<farm>``, so several deployments can share a Zenoh network.
Turbine ids ``<i>`` are zero-based array indices (turbine ``i`` is the paper's WT(i+1)).
``<role>`` and ``<id>`` are chunks of ``[A-Za-z0-9_-]``; an agent's id is its turbine index.

================================  ==============  ========================  ===========
key                               payload (kind)  publisher → subscribers   per turbine
================================  ==============  ========================  ===========
wfdmpc/<farm>/plant/meas/<i>      MEASUREMENT     plant → agent i           yes
wfdmpc/<farm>/plant/setpoint/<i>  SETPOINT        agent i / controller →    yes
                                                  plant
wfdmpc/<farm>/reference           REFERENCE       reference → aggregator,   no
                                                  agents
wfdmpc/<farm>/agent/stepdata/<i>  STEP_DATA       agent i → aggregator      yes
                                                  (data it used; verified)
wfdmpc/<farm>/admm/iterate/<i>    ADMM_ITERATE    agent i → aggregator      yes
wfdmpc/<farm>/admm/host/<h>       HOST_ITERATES   agent host h →            per host
                                                  aggregator (its agents'
                                                  iterates, one message)
wfdmpc/<farm>/admm/broadcast      ADMM_BROADCAST  aggregator → agents       no
wfdmpc/<farm>/admm/done           ADMM_DONE       aggregator → plant        no
                                                  (step decided; live set)
wfdmpc/<farm>/verify              VERIFICATION    aggregator → recorder     no
wfdmpc/<farm>/control             CONTROL         launcher / plant → all    no
                                                  (start / step / stop)
wfdmpc/<farm>/log/<role>/<id>     UTF-8 text      any process → recorder    no
wfdmpc/<farm>/result/<role>/<id>  UTF-8 (JSON)    any process → launcher    no
wfdmpc/<farm>/alive/<role>/<id>   liveliness      every live process        no
wfdmpc/<farm>/probe/<name>        free bytes      diagnostics (bench)       no
================================  ==============  ========================  ===========

Selectors (for subscribers): ``*`` matches one chunk, ``**`` any number of chunks; e.g.
:meth:`FarmKeys.measurements` is ``wfdmpc/<farm>/plant/meas/*`` and :meth:`FarmKeys.alive_all`
is ``wfdmpc/<farm>/alive/**``. A dead process is seen as the DELETE of its ``alive`` token.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Final

ROOT: Final = "wfdmpc"

# Roles that declare a liveliness token. The launcher/recorder are processes too; "tool" is any
# diagnostic process (benchmarks, monitors).
ROLES: Final = ("plant", "agent", "host", "aggregator", "reference", "launcher", "recorder",
                 "tool")

_CHUNK = re.compile(r"[A-Za-z0-9_-]+")
_INDEX = re.compile(r"0|[1-9][0-9]*")

# topic name -> path below the farm prefix; "{i}" marks a per-turbine key.
TOPICS: Final[dict[str, str]] = {
    "measurement": "plant/meas/{i}",
    "setpoint": "plant/setpoint/{i}",
    "reference": "reference",
    "step_data": "agent/stepdata/{i}",
    "admm_iterate": "admm/iterate/{i}",
    "host_iterates": "admm/host/{i}",  # {i}: the agent host's id (not a turbine)
    "admm_broadcast": "admm/broadcast",
    "admm_done": "admm/done",
    "verification": "verify",
    "control": "control",
}
PER_TURBINE_TOPICS: Final = frozenset(t for t, p in TOPICS.items() if "{i}" in p)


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
    """What a concrete key names: its topic and turbine (or role/id for alive/log/result)."""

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
        if topic in PER_TURBINE_TOPICS:
            if turbine is None:
                raise ValueError(f"topic {topic!r} is per turbine: a turbine index is required")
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
        return self.topic_key("control")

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
        if info.turbine is None:
            raise ValueError(f"key {key!r} ({info.topic}) is not a per-turbine key")
        return info.turbine
