"""The topic table is the one source: keys, subscriptions, the ACL and the docs derive from it."""

from __future__ import annotations

import pytest
import zenoh

from wfdmpc.bus.acl_log import DenialParser
from wfdmpc.bus.control_guard import ControlGuard
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import SPECS, Command, Control, Kind
from wfdmpc.bus.security import acl_rights, build_acl, role_cns
from wfdmpc.bus.topics import CONTROL_COMMANDS, TOPICS, key_table, published_by, subscribed_by

KEYS = FarmKeys("tt")
N = 5


def test_every_message_kind_has_a_topic_with_a_publisher_and_a_subscriber() -> None:
    kinds = {t.kind for t in TOPICS if t.kind is not None}
    assert kinds == set(SPECS)
    for t in TOPICS:
        assert t.publishers and t.subscribers, t.name
        index = "<h>" if t.per_host else "<i>"  # a per-host key's index is the host's id
        assert t.name in key_table() or t.path.replace("{i}", index) in key_table()


def test_subscriptions_follow_the_table_and_a_turbine_role_gets_its_own_keys_only() -> None:
    subs = KEYS.subscriptions("agent", (3,))
    assert (KEYS.measurement(3), Kind.MEASUREMENT) in subs
    assert all(KEYS.measurement(i) not in dict(subs) for i in range(N) if i != 3)
    assert {k for k, _ in KEYS.subscriptions("aggregator")} == {
        KEYS.topic_all(t.name) for t in subscribed_by("aggregator")}
    assert KEYS.subscriptions("monitor")  # subscribe-only ...
    assert published_by("monitor") == ()  # ... publishes nothing
    with pytest.raises(ValueError, match="turbines"):
        KEYS.subscriptions("agent")


def _allowed(acl: dict, cn: str, message: str, flow: str, key: str) -> bool:
    subjects = {s["id"] for s in acl["subjects"] if cn in s["cert_common_names"]}
    rules = {r for p in acl["policies"] if subjects & set(p["subjects"]) for r in p["rules"]}
    return any(r["id"] in rules and message in r["messages"] and flow in r["flows"]
               and any(zenoh.KeyExpr(k).includes(zenoh.KeyExpr(key)) for k in r["key_exprs"])
               for r in acl["rules"])


@pytest.mark.parametrize("cn", role_cns(N))
def test_the_acl_grants_what_the_table_says_and_nothing_more(cn: str) -> None:
    """For every CN and every topic key: put iff it publishes it, subscribe and delivery iff it
    subscribes to it (a turbine role: its own turbine's key only)."""
    acl = build_acl("tt", N)
    role = "agent" if cn.startswith("agent-") else cn
    own = int(cn.removeprefix("agent-")) if role == "agent" else None
    for t in TOPICS:
        for i in (range(N) if t.indexed else [None]):  # per-host keys: host ids 0..N-1
            key = KEYS.topic_key(t.name, i)
            mine = own is None or not t.per_turbine or i == own
            pub = role in t.publishers and mine
            sub = role in t.subscribers and mine
            assert _allowed(acl, cn, "put", "ingress", key) is pub, (cn, key)
            assert _allowed(acl, cn, "declare_subscriber", "ingress", key) is sub, (cn, key)
            assert _allowed(acl, cn, "put", "egress", key) is sub, (cn, key)
    assert acl_rights(KEYS, cn, N)["token"] == ([] if role == "monitor" else
                                                 [KEYS.alive("agent", own)] if own is not None
                                                 else [KEYS.alive_all(role)])


def test_control_guard_drops_what_a_key_may_not_carry_and_implausible_steps() -> None:
    g = ControlGuard(KEYS, steps_planned=40, h_s=1.0)

    def ok(key: str, command: Command, step: int, time_s: float | None = None) -> bool:
        return g.admit(key, Control(step=step, time_s=float(step) if time_s is None else time_s,
                                    command=command))

    assert CONTROL_COMMANDS["control"] == {Command.START, Command.STOP}
    assert ok(KEYS.control(), Command.START, 0)
    assert not ok(KEYS.control(), Command.STEP, 0)  # only the plant announces steps
    assert not ok(KEYS.plant_step(), Command.STOP, 0)
    assert not ok(KEYS.control(), Command.START, 5)  # START is step 0
    for t in range(8):
        assert ok(KEYS.plant_step(), Command.STEP, t)
    assert not ok(KEYS.plant_step(), Command.STEP, 508)  # outside the run
    assert not ok(KEYS.plant_step(), Command.STEP, 28)  # skips ahead
    assert not ok(KEYS.plant_step(), Command.STEP, 7)  # not after the last one
    assert not ok(KEYS.plant_step(), Command.STEP, 8, time_s=3.0)  # time is not step·h
    assert ok(KEYS.plant_step(), Command.STEP, 10)  # up to MAX_STEP_GAP lost announcements
    assert not ok(KEYS.plant_end(), Command.STOP, 2)  # the run is at step 10
    assert not ok(KEYS.plant_end(), Command.STOP, 41)
    assert ok(KEYS.plant_end(), Command.STOP, 9)
    assert not g.admit(KEYS.setpoint(0), Control(step=0, time_s=0.0, command=Command.STOP))
    assert g.n_dropped == 10
    assert g.report()["control_dropped_by_reason"]["STEP too far ahead"] == 1


def test_denial_parser_keeps_real_denials_and_skips_cache_evaluations() -> None:
    z = "8f95ca739252d2dc3354d93959ec62e0"
    who = f"{z} on Interface(lo)+CertCommonName(agent-0)+Transport(Tls)+{z}"
    lines = [
        "x rx-1 ThreadId(09) access_control: ACL (ingress): caching permissions for `k/a` ...",
        f"x rx-1 ThreadId(09) access_control: {who} is unauthorized to Query (ingress) on k/a",
        f"x rx-1 ThreadId(09) access_control: {who} is authorized to Put (ingress) on k/a",
        f"x rx-1 ThreadId(09) access_control: Using cached result: {z} is unauthorized to Put "
        "(ingress) on k/a",
        f"x rx-0 ThreadId(08) access_control: {who} is unauthorized to Put (ingress) on k/b",
        f"x rx-0 ThreadId(08) access_control: Using cached result: {z} is authorized to Put "
        "(ingress) on k/c",
    ]
    p = DenialParser()
    got = [d for d in map(p.feed, lines) if d is not None]
    assert got == [("agent-0", "Put", "ingress", "k/a"), ("agent-0", "Put", "ingress", "k/b")]


def test_an_agent_host_gets_exactly_its_own_turbines_keys() -> None:
    hosts = {0: (0, 1), 1: (2, 3, 4)}
    acl = build_acl("tt", N, hosts)
    for i in range(N):
        mine = i in hosts[1]
        assert _allowed(acl, "host-1", "put", "ingress", KEYS.setpoint(i)) is mine, i
        assert _allowed(acl, "host-1", "put", "ingress", KEYS.admm_iterate(i)) is mine, i
        assert _allowed(acl, "host-1", "put", "egress", KEYS.measurement(i)) is mine, i
        assert _allowed(acl, "host-1", "liveliness_token", "ingress",
                        KEYS.alive("agent", i)) is mine, i
    assert _allowed(acl, "host-1", "liveliness_token", "ingress", KEYS.alive("host", 1))
    assert not _allowed(acl, "host-1", "liveliness_token", "ingress", KEYS.alive("host", 0))
    assert not _allowed(acl, "host-1", "put", "ingress", KEYS.control())
    # its own batch key, not another host's; the aggregator is delivered every host's batch
    assert _allowed(acl, "host-1", "put", "ingress", KEYS.host_iterates(1))
    assert not _allowed(acl, "host-1", "put", "ingress", KEYS.host_iterates(0))
    assert not _allowed(acl, "agent-2", "put", "ingress", KEYS.host_iterates(1))
    for h in hosts:
        assert _allowed(acl, "aggregator", "put", "egress", KEYS.host_iterates(h))
        assert _allowed(acl, "aggregator", "declare_subscriber", "ingress",
                        KEYS.host_iterates(h))
    assert not _allowed(acl, "host-1", "put", "egress", KEYS.host_iterates(0))
    for i in range(N):  # its agents' own log and result keys, no other turbine's
        assert _allowed(acl, "host-1", "put", "ingress", KEYS.result("agent", i)) is (
            i in hosts[1]), i
    assert _allowed(acl, "host-1", "put", "ingress", KEYS.log("host", 1))
    assert not _allowed(acl, "host-1", "put", "ingress", KEYS.log("host", 0))
    with pytest.raises(ValueError, match="agent host"):
        build_acl("tt", N, {0: (0, 1), 1: (1, 2)})  # a turbine in two hosts
