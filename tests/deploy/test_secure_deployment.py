"""The real distributed deployment over mutual TLS with the router's ACL, under attack.

Two runs of wfsim-9turb (6 steps): a plain one (TCP, no ACL) and a secure one
(:func:`secure_bus_plan`: fresh certificates, ``wfdmpc router --secure``, every role a TLS
client with its own certificate). During the secure run

* a ``rogue`` session (certificate signed by the deployment CA, no role in the ACL) keeps
  putting *valid* setpoints, ADMM iterates and broadcasts for the steps being run (marked by
  ``time_s = MARK_T_S``), malformed payloads on every role's keys, and declares the token of
  an extra agent 99 (which, if it got through, would make the plant wait for agent 99);
* the launcher (certificate ``launcher``, entitled to ``control`` only) puts the same forged
  messages on the other roles' keys, and malformed payloads on ``control`` — which it may put:
  the positive control that hostile messages do reach the roles and get counted when allowed;
* a session with no client certificate, and a plain-TCP one, try to connect;
* a ``recorder`` witness (entitled to receive everything) counts what the router delivers.

Expected: the secure run completes with every step verified and the plain run's metrics; no
forged message reaches the witness, no role counts a bad message except on ``control``; the
unauthenticated sessions cannot connect.
"""

from __future__ import annotations

import json
import os
import threading
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import zenoh
from deploy_runs import shared_cache

from wfdmpc.bus.codec import Limits, encode
from wfdmpc.bus.endpoint import Endpoint, Received
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import AdmmBroadcast, AdmmIterate, Kind, Setpoint
from wfdmpc.bus.security import role_settings
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.launch.deployment import run_distributed
from wfdmpc.launch.secure import secure_bus_plan

STEPS = 6
FARM = "secure9"
MARK_T_S = 12345.0  # time_s of every forged message (real ones carry step * h ≤ STEPS)
MALFORMED = (b"", b"WFDM", b"\x00" * 40)
ROUND_S = 0.1  # the rogue attacks once per ROUND_S for the whole run
METRICS = ("rms_tracking_error_W", "dF_N", "eF_N", "del_m4_N", "del_m10_N",
           "farm_power_mean_W")


def _forged(keys: FarmKeys, n: int, m: int, step: int) -> list[tuple[str, bytes]]:
    """Valid messages of step ``step`` on every agent's setpoint/iterate key and the broadcast."""
    limits = Limits(n, m)
    out = []
    for i in range(n):
        out.append((keys.setpoint(i), encode(Setpoint(
            step=step, time_s=MARK_T_S, turbine=i, power_setpoint_W=0.0, ct_command=0.0),
            limits)))
        out.append((keys.admm_iterate(i), encode(AdmmIterate(
            step=step, iteration=0, time_s=MARK_T_S, turbine=i, power_W=np.zeros(m),
            mean_force_N=np.zeros(m), ct=np.zeros(m), extras=np.zeros(0)), limits)))
    out.append((keys.admm_broadcast(), encode(AdmmBroadcast(
        step=step, iteration=0, time_s=MARK_T_S, done=True, restart=False, select_iteration=0,
        price=np.zeros(m), mean_force_N=np.zeros(m), mix=np.zeros(0)), limits)))
    return out


def _role_keys(keys: FarmKeys) -> list[str]:
    """Keys the roles listen to, other than control."""
    return [keys.measurement(3), keys.setpoint(2), keys.reference(), keys.step_data(1),
            keys.admm_iterate(5), keys.admm_broadcast()]


class Attack:
    """The rogue's thread, the witness, the launcher's forgeries and the connection attempts."""

    def __init__(self, cert_dir: Path, endpoint: str, n: int, m: int) -> None:
        self.cert_dir, self.endpoint, self.n, self.m = cert_dir, endpoint, n, m
        self.stop = threading.Event()
        self.rogue_puts = 0
        self.control_malformed = 0
        self.refused: dict[str, str] = {}
        self.token_seen = False  # did any legit session ever see the rogue's agent-99 token?
        self.opened: list[Endpoint] = []
        self.thread: threading.Thread | None = None
        self.witness: Endpoint | None = None

    def on_start(self, launcher: Endpoint) -> None:
        keys, limits = launcher.keys, Limits(self.n, self.m)
        self.witness = Endpoint(role_settings(self.cert_dir, "recorder", (self.endpoint,)),
                                keys, "recorder", "witness", limits)
        self.opened.append(self.witness)
        for sel, kind in ((keys.setpoints(), Kind.SETPOINT),
                          (keys.admm_iterates(), Kind.ADMM_ITERATE),
                          (keys.admm_broadcast(), Kind.ADMM_BROADCAST),
                          (keys.measurements(), Kind.MEASUREMENT),
                          (keys.step_data_all(), Kind.STEP_DATA),
                          (keys.reference(), Kind.REFERENCE)):
            self.witness.subscribe(sel, kind)
        rogue = Endpoint(role_settings(self.cert_dir, "rogue", (self.endpoint,)), keys,
                         "agent", 99, limits)
        self.opened.append(rogue)
        # the launcher: forged messages on keys it may not put, malformed ones on control
        for step in range(STEPS):
            for key, payload in _forged(keys, self.n, self.m, step):
                launcher.publish_bytes(key, payload)
        for key in _role_keys(keys):
            for payload in MALFORMED:
                launcher.publish_bytes(key, payload)
        for payload in MALFORMED:
            launcher.publish_bytes(keys.control(), payload)
            self.control_malformed += 1
        self._try_unauthenticated()
        self.thread = threading.Thread(target=self._rogue_loop, args=(rogue, launcher),
                                       daemon=True)
        self.thread.start()

    def _rogue_loop(self, rogue: Endpoint, launcher: Endpoint) -> None:
        keys = rogue.keys
        step = 0
        while not self.stop.is_set():
            for bus in (launcher, self.witness):
                self.token_seen |= ("agent", "99") in bus.alive_peers()
            for key, payload in _forged(keys, self.n, self.m, step % STEPS):
                rogue.publish_bytes(key, payload)
                self.rogue_puts += 1
            for key in [*_role_keys(keys), keys.control()]:
                for payload in MALFORMED:
                    rogue.publish_bytes(key, payload)
                    self.rogue_puts += 1
            step += 1
            self.stop.wait(ROUND_S)

    def _try_unauthenticated(self) -> None:
        tries = {
            "no client certificate": BusSettings(
                mode="client", connect=(self.endpoint,),
                tls_root_ca_certificate=str(self.cert_dir / "ca.pem")),
            "plain tcp": BusSettings(mode="client",
                                     connect=(self.endpoint.replace("tls/", "tcp/"),)),
        }
        for what, settings in tries.items():
            try:
                zenoh.open(settings.to_zenoh()).close()
            except zenoh.ZError as err:
                self.refused[what] = str(err)

    def finish(self) -> tuple[Counter[str], Counter[str], int]:
        """(forged messages per key at the witness, legit ones, the witness's bad count)."""
        self.stop.set()
        if self.thread is not None:
            self.thread.join(timeout=10)
        forged: Counter[str] = Counter()
        legit: Counter[str] = Counter()
        assert self.witness is not None
        for event in self.witness.drain():
            if isinstance(event, Received):
                (forged if event.message.time_s == MARK_T_S else legit)[event.key] += 1
        bad = self.witness.counters().n_bad
        for bus in reversed(self.opened):
            bus.close()
        return forged, legit, bad


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("secure")
    old = os.environ.get("WFDMPC_CACHE")
    os.environ["WFDMPC_CACHE"] = str(shared_cache(tmp_path_factory))
    try:
        sc = with_overrides(load_scenario("wfsim-9turb"),
                            [f"run.duration_s={float(STEPS)}", "plant.time.spinup_s=150.0",
                             "distributed.agents_per_process=1"])
        n, m = sc.plant.turbines.count, sc.control.horizon
        plain = run_distributed(sc, base / "plain", progress=False, farm=FARM)
        plan = secure_bus_plan(base / "certs", FARM, n, extra_cns=("rogue",))
        attack = Attack(base / "certs", plan.connect, n, m)
        try:
            secure = run_distributed(sc, base / "secure", progress=False, farm=FARM,
                                     bus_plan=plan, on_start=attack.on_start)
        finally:
            seen = attack.finish()
    finally:
        if old is None:
            os.environ.pop("WFDMPC_CACHE", None)
        else:
            os.environ["WFDMPC_CACHE"] = old
    return sc, plain, secure, attack, seen, base


def _records(run_dir: Path) -> dict[int, dict]:
    lines = (run_dir / "verification.jsonl").read_text().splitlines()
    return {r["step"]: r for r in map(json.loads, lines)}


def test_secure_run_completes_verified_with_the_plain_runs_metrics(runs) -> None:
    sc, plain, secure, _, _, base = runs
    for run in (plain, secure):
        assert run["status"] == "complete" and run["steps"] == STEPS
        assert run["verified_steps"] == STEPS
        assert run["agent_processes"] == sc.plant.turbines.count
        assert run["max_ct_gap_vs_centralized"] <= 1e-3
        assert run["ct_bound_violations"] == 0 and run["ct_rate_violations"] == 0
        assert run["steps_missed"] == 0 and run["setpoints_clamped"] == 0
    for key in METRICS:
        assert secure[key] == pytest.approx(plain[key], rel=1e-6), key
    a, b = _records(base / "plain"), _records(base / "secure")
    assert sorted(a) == sorted(b) == list(range(STEPS))
    for step in range(STEPS):  # the same ADMM iterations wherever neither hit a wall cap
        if a[step]["status"] == b[step]["status"] == "optimal":
            assert a[step]["iterations"] == b[step]["iterations"], step


def test_forged_messages_are_accepted_zero_times(runs) -> None:
    sc, _, secure, attack, (forged, legit, witness_bad), base = runs
    n = sc.plant.turbines.count
    assert attack.rogue_puts > 0
    assert sum(forged.values()) == 0, forged  # the router delivered none of them
    keys = FarmKeys(FARM)
    # ... while it did deliver the run's own traffic to the witness (so it was listening)
    assert sum(legit[keys.setpoint(i)] for i in range(n)) >= n * (STEPS - 1)
    assert legit[keys.admm_broadcast()] > 0
    assert witness_bad == 0  # nor any malformed payload
    assert not attack.token_seen  # the rogue's token was refused
    roles = {p.stem: json.loads(p.read_text()) for p in (base / "secure" / "roles")
             .glob("*.json")}
    for name, report in roles.items():
        off_control = {k: v for k, v in report["bad_by_reason"].items()
                       if not k.startswith(f"{keys.control()}|")}
        assert off_control == {}, (name, off_control)
    # the positive control: what the launcher may put does arrive, and is counted and dropped
    for name in ("plant", "aggregator", *(f"agent-{i}" for i in range(n))):
        assert roles[name]["bad_messages_dropped"] == attack.control_malformed, name
    assert secure["bad_messages_dropped"] >= (n + 2) * attack.control_malformed


def test_unauthenticated_sessions_cannot_connect(runs) -> None:
    _, _, _, attack, _, _ = runs
    assert set(attack.refused) == {"no client certificate", "plain tcp"}
    for what, err in attack.refused.items():
        assert "Unable to connect" in err, (what, err)
