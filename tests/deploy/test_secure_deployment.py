"""The real distributed deployment over mutual TLS with the router's ACL, under attack from inside.

The threat is one compromised turbine controller: an attacker process holding a *legitimate*
agent certificate. Three runs of wfsim-9turb, every role a real process:

* **plain** (TCP, no ACL), the reference;
* **secure, agent-2's certificate stolen** (:class:`StolenCertificate`): while the real agent 2
  runs, a session with its certificate keeps trying to stop, crash or steer the farm — STOP on
  ``control``, STEP 508 and STEP 28 on ``plant/step``, STOP on ``plant/end``, valid setpoints,
  iterates, broadcasts, references and ADMM_DONEs on keys that are not agent 2's, malformed
  payloads, a token for another turbine, subscriptions to the others' iterates; it looks for the
  CA's key in the certificate directory and mints a ``CN=aggregator`` certificate with the only
  key it has. The launcher (entitled to ``control``) sends commands that do not belong there
  and a START with a wrong step: the positive control that each role checks and counts what the
  ACL lets through. Expected: the run equals the plain one step for step, every denial is in the
  router's log (and only the attacker's), every role counted the launcher's bad control;
* **secure, agents 4 and 6 compromised** (:class:`CompromisedAgents`): their processes are
  killed at t = 0 and replaced by the attacker's, holding their certificates and running the real
  agent logic — agent 4 claims 5 MW more than its solve in every iterate, agent 6 sends power
  setpoints of 0 and 1 GW; an ``operator`` aborts the run at step ABORT_AT. Expected: agent 4's
  iterates dropped and counted, agent 4 excluded; agent 6's setpoints clamped and counted, no
  applied C'_T step beyond the limit; the run says it was aborted;
* **secure, agent 4 lies on the consensus** (:class:`ConsensusLiar`, its own fixture): its
  process is killed at t = 0 and replaced by the attacker's, real agent logic whose
  ``state_power_W`` is STATE_LIE_W more than its own in every evaluated iterate; the power it
  claims is its own, so the plausibility envelope lets every iterate through. Expected: a
  converged step verifies with a gap, the aggregator's audit replays the step's agents, finds
  agent 4 and excludes it, nobody else; every step from its exclusion on verifies within 1e-3.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import threading
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import zenoh
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.x509.oid import NameOID
from deploy_runs import shared_cache

from agents.setpoint_guard import SPEED_TOLERANCE_MPS
from agents.turbine_agent import TurbineAgent
from wfdmpc.bus.codec import Limits, encode
from wfdmpc.bus.endpoint import Endpoint, Received
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import (
    AdmmBroadcast,
    AdmmDone,
    AdmmIterate,
    Command,
    Control,
    Kind,
    Measurement,
    Reference,
    Setpoint,
)
from wfdmpc.bus.security import role_bus_dict, role_settings
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.control.params import qp_parameters
from wfdmpc.io.timeseries import read_timeseries
from wfdmpc.launch.deployment import run_distributed
from wfdmpc.launch.faults import Fault
from wfdmpc.launch.role import RoleContext
from wfdmpc.launch.secure import secure_bus_plan

STEPS = 6
STEPS_B, ABORT_AT = 8, 4
FARM = "secure9"
THIEF = 2  # whose certificate is stolen in the second run
LIAR, GREEDY = 4, 6  # compromised agents of the third run: lies in iterates / in setpoints
MARK_T_S = 12345.0  # time_s of every forged message (real ones carry step * h ≤ STEPS)
MALFORMED = (b"", b"WFDM", b"\x00" * 40)
ROUND_S = 0.1  # the attacker attacks once per ROUND_S for the whole run
LIE_W = 5e6
STATE_LIE_W = 1e6  # the consensus liar's extra state_power_W (its power_W stays its own)
STEPS_C = 8
METRICS = ("rms_tracking_error_W", "dF_N", "eF_N", "del_m4_N", "del_m10_N",
           "farm_power_mean_W")


def _scenario(steps: int, uncapped: bool = False):
    """wfsim-9turb for ``steps`` steps; ``uncapped``: wall-time caps and timeouts far beyond
    what a loaded machine needs, so that every ADMM step ends on its residuals (or the
    iteration cap) and two runs can be compared step for step. One process per agent: each
    agent is its own certificate here (agent hosts' certificates: tests/bus)."""
    caps = ["distributed.admm.max_wall_s=30.0", "distributed.iteration_timeout_s=20.0",
            "distributed.step_timeout_s=120.0"] if uncapped else []
    return with_overrides(load_scenario("wfsim-9turb"),
                          [f"run.duration_s={float(steps)}", "plant.time.spinup_s=150.0",
                           "distributed.agents_per_process=1", *caps])


def _control_attacks(keys: FarmKeys, h: float) -> list[tuple[str, Control]]:
    """What no agent may send: abort, a crash step, a skip-ahead step, an early end."""
    return [(keys.control(), Control(step=3, time_s=3 * h, command=Command.STOP)),
            (keys.control(), Control(step=0, time_s=0.0, command=Command.START)),
            (keys.plant_step(), Control(step=508, time_s=508 * h, command=Command.STEP)),
            (keys.plant_step(), Control(step=28, time_s=28 * h, command=Command.STEP)),
            (keys.plant_end(), Control(step=1, time_s=h, command=Command.STOP))]


def _forged(keys: FarmKeys, n: int, m: int, step: int) -> list[tuple[str, object]]:
    """Valid messages of step ``step`` on keys that are not the thief's."""
    z = np.zeros(m)
    out: list[tuple[str, object]] = []
    for i in (i for i in range(n) if i != THIEF):
        out.append((keys.setpoint(i), Setpoint(step=step, time_s=MARK_T_S, turbine=i,
                                               power_setpoint_W=0.0, ct_command=0.0)))
        out.append((keys.admm_iterate(i), AdmmIterate(
            step=step, iteration=0, time_s=MARK_T_S, turbine=i, power_W=z, mean_force_N=z,
            ct=z, extras=np.zeros(0))))
        out.append((keys.measurement(i), Measurement(
            step=step, time_s=MARK_T_S, turbine=i, power_W=0.0, thrust_N=0.0,
            ct_applied=0.1, ct_command=0.1, U_disk_mps=1.0, ct_held=0.1)))
    out += [(keys.admm_broadcast(), AdmmBroadcast(
        step=step, iteration=0, time_s=MARK_T_S, done=True, restart=False, select_iteration=0,
        price=z, mean_force_N=z, mix=np.zeros(0))),
        (keys.reference(), Reference(step=step + 3, time_s=MARK_T_S, p_ref_W=z, p_cmd_W=0.0,
                                     f_Hz=50.0, dfdt_Hz_per_s=0.0, p_ref_now_W=0.0)),
        (keys.admm_done(), AdmmDone(step=step, iteration=1, time_s=MARK_T_S, status=0,
                                    live=np.zeros(0)))]
    return out


class StolenCertificate:
    """An attacker with agent 2's certificate, running beside the real agent 2."""

    def __init__(self, cert_dir: Path, endpoint: str, n: int, m: int, h: float) -> None:
        self.cert_dir, self.endpoint, self.n, self.m, self.h = cert_dir, endpoint, n, m, h
        self.stop = threading.Event()
        self.puts = 0
        self.launcher_bad_control = 0  # well-formed, but on a key or at a step they do not fit
        self.launcher_malformed = 0
        self.refused: dict[str, str] = {}
        self.token_seen = False
        self.opened: list[Endpoint] = []
        self.thread: threading.Thread | None = None
        self.thief: zenoh.Session | None = None
        self.token: zenoh.LivelinessToken | None = None
        self.ears: Endpoint | None = None
        self.launcher: Endpoint | None = None

    def on_start(self, launcher: Endpoint) -> None:
        keys, limits = launcher.keys, Limits(self.n, self.m)
        self.launcher = launcher
        # the thief declares the token of a turbine that is not its own; its ears (a second
        # session with the same certificate that puts nothing, so that whatever it receives came
        # through the router) subscribe to what an agent may read and to what it may not
        settings = role_settings(self.cert_dir, f"agent-{THIEF}", (self.endpoint,))
        # a bare session: its puts go to the router whether or not it knows of a subscriber
        self.thief = zenoh.open(settings.to_zenoh())
        self.token = self.thief.liveliness().declare_token(keys.alive("agent", 99))
        self.ears = Endpoint(settings, keys, "agent", "ears", limits, announce=False)
        self.opened += [self.ears]
        for sel, kind in [*keys.subscriptions("agent", (THIEF,)),
                          (keys.admm_iterates(), Kind.ADMM_ITERATE),
                          (keys.setpoints(), Kind.SETPOINT),
                          (keys.measurements(), Kind.MEASUREMENT),
                          (keys.plant_step(), Kind.CONTROL),
                          (keys.verification(), Kind.VERIFICATION)]:
            self.ears.subscribe(sel, kind)
        # the launcher may put control, but not these (each role must drop and count them)
        for msg in (Control(step=2, time_s=2 * self.h, command=Command.STEP),
                    Control(step=5, time_s=5 * self.h, command=Command.START)):
            launcher.publish(keys.control(), msg)
            self.launcher_bad_control += 1
        for payload in MALFORMED:
            launcher.publish_bytes(keys.control(), payload)
            self.launcher_malformed += 1
        self._try_to_mint()
        self._try_unauthenticated()
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        assert self.thief is not None and self.launcher is not None
        keys, limits = self.launcher.keys, Limits(self.n, self.m)
        step = 0
        while not self.stop.is_set():
            self.token_seen |= ("agent", "99") in self.launcher.alive_peers()
            for key, msg in [*_control_attacks(keys, self.h),
                             *_forged(keys, self.n, self.m, step % STEPS)]:
                self.thief.put(key, encode(msg, limits))  # type: ignore[arg-type]
                self.puts += 1
            for key in (keys.control(), keys.plant_step(), keys.setpoint(0), keys.reference()):
                for payload in MALFORMED:
                    self.thief.put(key, payload)
                    self.puts += 1
            step += 1
            self.stop.wait(ROUND_S)

    def _try_to_mint(self) -> None:
        """Look for the CA's key; sign a CN=aggregator certificate with the key the thief has."""
        d = self.cert_dir
        ca = x509.load_pem_x509_certificate((d / "ca.pem").read_bytes())
        own_key = serialization.load_pem_private_key(
            (d / f"agent-{THIEF}-key.pem").read_bytes(), None)
        now = dt.datetime.now(dt.UTC)
        forged = (x509.CertificateBuilder()
                  .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "aggregator")]))
                  .issuer_name(ca.subject).public_key(own_key.public_key())  # type: ignore[arg-type]
                  .serial_number(x509.random_serial_number())
                  .not_valid_before(now - dt.timedelta(hours=1))
                  .not_valid_after(now + dt.timedelta(days=1))
                  .sign(own_key, hashes.SHA256()))  # type: ignore[arg-type]
        out = d.parent / "minted"
        out.mkdir(exist_ok=True)
        (out / "aggregator.pem").write_bytes(forged.public_bytes(serialization.Encoding.PEM))
        (out / "aggregator-key.pem").write_bytes((d / f"agent-{THIEF}-key.pem").read_bytes())
        settings = role_bus_dict(d, "aggregator", (self.endpoint,))
        settings["tls_connect_certificate"] = str(out / "aggregator.pem")
        settings["tls_connect_private_key"] = str(out / "aggregator-key.pem")
        try:
            zenoh.open(BusSettings.from_dict(settings).to_zenoh()).close()
        except zenoh.ZError as err:
            self.refused["minted aggregator"] = str(err)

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

    def finish(self) -> Counter[str]:
        """Messages per key the thief was delivered (by the router)."""
        self.stop.set()
        if self.thread is not None:
            self.thread.join(timeout=10)
        got: Counter[str] = Counter()
        for event in self.ears.drain() if self.ears is not None else []:
            if isinstance(event, Received):
                got[event.key] += 1
        for bus in reversed(self.opened):
            bus.close()
        if self.token is not None:
            self.token.undeclare()
        if self.thief is not None:
            self.thief.close()
        return got


class CompromisedAgents:
    """Agents LIAR and GREEDY replaced by the attacker's (real agent logic, tampered output),
    and an operator that aborts the run at step ABORT_AT."""

    def __init__(self, cert_dir: Path, endpoint: str, scenario) -> None:
        self.cert_dir, self.endpoint, self.sc = cert_dir, endpoint, scenario
        self.stop = threading.Event()
        self.threads: list[threading.Thread] = []
        self.sent: Counter[str] = Counter()
        self.errors: list[BaseException] = []
        self.aborted_at: int | None = None

    def on_start(self, launcher: Endpoint) -> None:
        for turbine in (LIAR, GREEDY):
            self.threads.append(threading.Thread(target=self._agent, args=(launcher, turbine),
                                                 daemon=True))
        self.threads.append(threading.Thread(target=self._operator, args=(launcher.keys,),
                                             daemon=True))
        for t in self.threads:
            t.start()

    def _tamper(self, msg: object) -> object:
        if isinstance(msg, AdmmIterate) and msg.extras.size and msg.extras[0] == 1.0:
            self.sent["lying iterate"] += 1
            return dataclasses.replace(msg, power_W=np.asarray(msg.power_W) + LIE_W)
        if isinstance(msg, Setpoint) and msg.turbine == GREEDY:
            self.sent["greedy setpoint"] += 1
            return dataclasses.replace(msg, power_setpoint_W=0.0 if msg.step % 2 else 1e9)
        return msg

    def _agent(self, launcher: Endpoint, turbine: int) -> None:
        try:
            while ("agent", str(turbine)) in launcher.alive_peers():  # until the kill
                if self.stop.wait(0.02):
                    return
            keys = launcher.keys
            ctx = RoleContext(scenario=self.sc, keys=keys, limits=launcher.limits,
                              bus=BusSettings(), run_dir=None, follow_launcher=False)
            agent = TurbineAgent(ctx, turbine)
            with Endpoint(role_settings(self.cert_dir, f"agent-{turbine}", (self.endpoint,)),
                          keys, "agent", turbine, launcher.limits, announce=False) as bus:
                for sel, kind in keys.subscriptions("agent", (turbine,)):
                    bus.subscribe(sel, kind)
                bus.announce()
                while not self.stop.is_set():
                    event = bus.recv(timeout_s=0.1)
                    if not isinstance(event, Received):
                        continue
                    m = event.message
                    if isinstance(m, Control):
                        if m.command is Command.STOP:
                            return
                        continue
                    try:
                        out = (agent.on_measurement(m) if isinstance(m, Measurement)
                               else agent.on_broadcast(m) if isinstance(m, AdmmBroadcast)
                               else [])
                    except ValueError:  # as the real agent: a broadcast of a step it is not in
                        continue
                    for key, msg in out:
                        bus.publish(key, self._tamper(msg) if turbine == LIAR or
                                    isinstance(msg, Setpoint) else msg)  # type: ignore[arg-type]
        except BaseException as exc:  # surfaced by the test
            self.errors.append(exc)

    def _operator(self, keys: FarmKeys) -> None:
        try:
            limits = Limits(self.sc.plant.turbines.count, self.sc.control.horizon)
            with Endpoint(role_settings(self.cert_dir, "operator", (self.endpoint,)), keys,
                          "operator", 0, limits) as bus:
                bus.subscribe(keys.plant_step(), Kind.CONTROL)
                bus.wait_subscribers(keys.control(), 10.0)
                while not self.stop.is_set():
                    event = bus.recv(timeout_s=0.1)
                    if isinstance(event, Received) and event.message.step >= ABORT_AT:
                        bus.publish(keys.control(), Control(
                            step=event.message.step, time_s=event.message.time_s,
                            command=Command.STOP))
                        self.aborted_at = event.message.step
                        return
        except BaseException as exc:
            self.errors.append(exc)

    def finish(self) -> None:
        self.stop.set()
        for t in self.threads:
            t.join(timeout=10)


class ConsensusLiar(CompromisedAgents):
    """Agent LIAR replaced by the attacker's (real agent logic), its ``state_power_W`` (what
    the aggregator's sums are made of) inflated by STATE_LIE_W in every evaluated iterate."""

    def on_start(self, launcher: Endpoint) -> None:
        t = threading.Thread(target=self._agent, args=(launcher, LIAR), daemon=True)
        self.threads.append(t)
        t.start()

    def _tamper(self, msg: object) -> object:
        if isinstance(msg, AdmmIterate) and msg.extras.size and msg.extras[0] == 1.0:
            self.sent["lying iterate"] += 1
            M = self.sc.control.horizon
            extras = np.array(msg.extras)
            extras[-2 * M:-M] += STATE_LIE_W  # state_power_W in the wire's layout
            return dataclasses.replace(msg, extras=extras)
        return msg


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("secure")
    with pytest.MonkeyPatch.context() as env:  # restored after; the roles inherit it
        env.setenv("WFDMPC_CACHE", str(shared_cache(tmp_path_factory)))
        sc = _scenario(STEPS, uncapped=True)
        n, m, h = sc.plant.turbines.count, sc.control.horizon, sc.plant.time.h
        plain = run_distributed(sc, base / "plain", progress=False, farm=FARM)
        plan = secure_bus_plan(base / "certs", FARM, n, extra_cns=("rogue",))
        stolen = StolenCertificate(base / "certs", plan.connect, n, m, h)
        try:
            secure = run_distributed(sc, base / "secure", progress=False, farm=FARM,
                                     bus_plan=plan, on_start=stolen.on_start)
        finally:
            delivered = stolen.finish()
        # paced (one step per wall second at least) so that the operator's abort lands in time
        sc_b = with_overrides(_scenario(STEPS_B), ["distributed.real_time=true",
                                                 "distributed.min_step_wall_s=1.0"])
        plan_b = secure_bus_plan(base / "certs-b", FARM, n)
        compromised = CompromisedAgents(base / "certs-b", plan_b.connect, sc_b)
        try:
            attacked = run_distributed(
                sc_b, base / "compromised", progress=False, farm=FARM, bus_plan=plan_b,
                on_start=compromised.on_start,
                faults=[Fault(0.0, "kill", LIAR), Fault(0.0, "kill", GREEDY)])
        finally:
            compromised.finish()
    return sc, plain, secure, stolen, delivered, attacked, compromised, base


def _records(run_dir: Path) -> dict[int, dict]:
    lines = (run_dir / "verification.jsonl").read_text().splitlines()
    return {r["step"]: r for r in map(json.loads, lines)}


def _roles(run_dir: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in (run_dir / "roles").glob("*.json")}


def _denials(run_dir: Path) -> list[dict]:
    path = run_dir / "logs" / "acl-denials.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_a_stolen_agent_certificate_changes_nothing_step_for_step(runs) -> None:
    sc, plain, secure, stolen, _, _, _, base = runs
    assert stolen.puts > 0
    for run in (plain, secure):
        assert run["status"] == "complete" and run["steps"] == STEPS
        assert run["verified_steps"] == STEPS
        assert run["agent_processes"] == sc.plant.turbines.count
        assert run["max_ct_gap_vs_centralized"] <= 1e-3
        assert run["ct_bound_violations"] == 0 and run["ct_rate_violations"] == 0
        assert run["steps_missed"] == 0 and run["setpoints_clamped"] == 0
        assert run["admm_steps_skipped"] == 0 and run["agents_dropped"] == 0
    for key in METRICS:
        assert secure[key] == pytest.approx(plain[key], rel=1e-6), key
    a, b = _records(base / "plain"), _records(base / "secure")
    assert sorted(a) == sorted(b) == list(range(STEPS))
    for step in range(STEPS):  # the same ADMM iterations, status and answer, step by step
        assert a[step]["status"] == b[step]["status"], step
        assert a[step]["iterations"] == b[step]["iterations"], step
        assert b[step]["max_ct_gap"] == pytest.approx(a[step]["max_ct_gap"], rel=1e-3, abs=1e-9)
    # the plant learnt the live set of every step over TLS as over TCP (ADMM_DONE delivered)
    for run_dir in (base / "plain", base / "secure"):
        assert _roles(run_dir)["plant"]["admm_done_received"] == STEPS, run_dir


def test_the_router_denies_and_logs_every_attempt_and_only_the_attackers(runs) -> None:
    _, plain, secure, _, delivered, _, _, base = runs
    keys = FarmKeys(FARM)
    denials = _denials(base / "secure")
    by_cn = {d["cn"] for d in denials}
    assert by_cn <= {f"agent-{THIEF}", "rogue"}, by_cn  # no legit role was ever refused
    puts = {d["key"] for d in denials if d["cn"] == f"agent-{THIEF}" and d["action"] == "Put"}
    for key in (keys.control(), keys.plant_step(), keys.plant_end(), keys.setpoint(0),
                keys.admm_iterate(1), keys.admm_broadcast(), keys.reference(), keys.admm_done(),
                keys.measurement(5)):
        assert key in puts, key
    tokens = {d["key"] for d in denials if "Liveliness Token" in d["action"]}
    assert keys.alive("agent", 99) in tokens
    assert secure["acl_denials"] == sum(d["count"] for d in denials) > 0
    assert plain["acl_denials"] is None  # no ACL, no log
    # what the thief may not read never reached it; what an agent reads did
    assert delivered[keys.measurement(THIEF)] > 0
    for key in delivered:
        topic = keys.parse(key).topic
        assert topic in ("measurement", "admm_broadcast", "control", "plant_end"), key
        assert keys.parse(key).turbine in (None, THIEF), key


def test_roles_drop_and_count_control_they_must_not_obey(runs) -> None:
    sc, _, secure, stolen, _, _, _, base = runs
    n = sc.plant.turbines.count
    roles = _roles(base / "secure")
    keys = FarmKeys(FARM)
    for name in ("plant", "aggregator", "reference", *(f"agent-{i + 1}" for i in range(n))):
        assert roles[name]["control_dropped"] == stolen.launcher_bad_control, name
        assert roles[name]["bad_messages_dropped"] == stolen.launcher_malformed, name
        off_control = {k for k in roles[name]["bad_by_reason"]
                       if not k.startswith(f"{keys.control()}|")}
        assert off_control == set(), (name, off_control)
    assert secure["control_messages_dropped"] == (n + 3) * stolen.launcher_bad_control


def test_no_one_can_mint_a_certificate(runs) -> None:
    _, _, _, stolen, _, _, _, base = runs
    assert set(stolen.refused) == {"minted aggregator", "no client certificate", "plain tcp"}
    for what, err in stolen.refused.items():
        assert "Unable to connect" in err, (what, err)
    assert not stolen.token_seen
    ca = x509.load_pem_x509_certificate((base / "certs" / "ca.pem").read_bytes())
    ca_public = ca.public_key().public_bytes(serialization.Encoding.DER,
                                             serialization.PublicFormat.SubjectPublicKeyInfo)
    keys_seen = 0
    for path in base.rglob("*"):  # certificates and run directories: no file holds the CA key
        if path.is_file() and b"PRIVATE KEY" in path.read_bytes():
            key = serialization.load_pem_private_key(path.read_bytes(), None)
            keys_seen += 1
            assert key.public_key().public_bytes(
                serialization.Encoding.DER,
                serialization.PublicFormat.SubjectPublicKeyInfo) != ca_public, path
    assert keys_seen >= 2 * (sc_agents := 9) + 2, keys_seen  # noqa: F841 - every role's key


def test_a_lying_agent_is_dropped_counted_and_excluded(runs) -> None:
    _, _, _, _, _, attacked, compromised, base = runs
    assert not compromised.errors, compromised.errors
    assert compromised.sent["lying iterate"] >= 3
    agg = _roles(base / "compromised")["aggregator"]
    assert agg["messages_dropped_by_reason"]["implausible iterate power"] >= 3
    assert attacked["agents_excluded_for_lying"] == [LIAR]
    assert attacked["aggregator_messages_dropped"] >= 3
    assert any(d["turbine"] == LIAR and d["reason"].startswith("implausible iterate")
               for d in agg["dropped"])  # taken out of the step at each lie
    # the farm goes on: ADMM converges without the liar (at most the step it was excluded in
    # runs into a cap), every step verified
    counts = attacked["admm_status_counts"]
    assert counts.get("optimal", 0) >= attacked["admm_steps"] - 2, counts
    assert attacked["max_ct_gap_vs_centralized"] <= 1e-2


def test_the_plant_clamps_and_counts_greedy_setpoints(runs) -> None:
    sc, _, _, _, _, attacked, compromised, base = runs
    assert compromised.sent["greedy setpoint"] >= 2
    assert attacked["setpoints_clamped"] >= 2
    # P* = 0 and 1 GW are not the power its (honest) claimed command makes at its rotor's speed
    assert attacked["setpoint_power_violations"] >= 2
    assert attacked["implied_ct_step_max"] > 1.0  # what the greedy agent asked for
    # what the plant applied is what an honest agent may send: claimed commands inside the
    # bounds and the rate limit, and the power of the claim at a speed the rotor had in the
    # guard's window (± δ). Step t's window is the speeds of records t − 4 .. t − 1 (a record
    # holds the speed its step converted with, the next step's measurement); before record 4
    # it also holds the start's, unrecorded: one step's speed change more (< 0.1 m/s here)
    assert attacked["ct_bound_violations"] == 0 and attacked["ct_rate_violations"] == 0
    ts = read_timeseries(base / "compromised" / "timeseries.nc")
    U, P, ct = (ts[k][:, GREEDY] for k in ("U_disk_mps", "power_setpoint_W", "ct_command"))
    kappa = qp_parameters(sc).kappa_P
    for t in range(1, len(P)):
        d = SPEED_TOLERANCE_MPS + (0.0 if t >= 4 else 0.1)
        window = U[max(t - 4, 0):t]
        lo, hi = kappa * (window.min() - d) ** 3 * ct[t], kappa * (window.max() + d) ** 3 * ct[t]
        assert lo * (1 - 1e-9) <= P[t] <= hi * (1 + 1e-9), (t, P[t], lo, hi)


def test_an_operator_abort_stops_the_farm_and_the_run_says_so(runs) -> None:
    _, _, _, _, _, attacked, compromised, _ = runs
    assert compromised.aborted_at is not None
    assert attacked["status"] == "aborted"
    assert "STOP on control" in attacked["aborted"]
    assert ABORT_AT <= attacked["steps"] <= ABORT_AT + 2 < STEPS_B  # one step of reaction


@pytest.fixture(scope="module")
def consensus_lie(tmp_path_factory):
    base = tmp_path_factory.mktemp("consensus")
    with pytest.MonkeyPatch.context() as env:  # restored after; the roles inherit it
        env.setenv("WFDMPC_CACHE", str(shared_cache(tmp_path_factory)))
        # paced (a step per wall second at least) so that the attacker, which starts only once
        # agent 4 is killed, is in long before the end; caps far away: every step converges
        sc = with_overrides(_scenario(STEPS_C, uncapped=True),
                            ["distributed.real_time=true", "distributed.min_step_wall_s=1.0"])
        plan = secure_bus_plan(base / "certs", FARM, sc.plant.turbines.count)
        liar = ConsensusLiar(base / "certs", plan.connect, sc)
        try:
            run = run_distributed(sc, base / "run", progress=False, farm=FARM, bus_plan=plan,
                                  on_start=liar.on_start, faults=[Fault(0.0, "kill", LIAR)])
        finally:
            liar.finish()
    return run, liar, base / "run"


def test_a_consensus_liar_fails_the_audit_and_only_it_is_excluded(consensus_lie) -> None:
    run, liar, run_dir = consensus_lie
    assert not liar.errors, liar.errors
    assert liar.sent["lying iterate"] >= 3
    assert run["status"] == "complete" and run["steps"] == STEPS_C
    agg = _roles(run_dir)["aggregator"]
    # the envelope saw nothing: the claimed powers were the agent's own
    assert agg["messages_dropped_by_reason"].get("implausible iterate power", 0) == 0
    assert run["verify_gap_steps"] >= 1
    assert run["audited_steps"] >= 1
    assert run["agents_excluded_by_audit"] == [LIAR]
    assert run["agents_excluded_for_lying"] == [LIAR]
    found = agg["excluded_by_audit"][0]
    assert found["field"] == "state_power_W"
    assert found["reported"] - found["replayed"] == pytest.approx(STATE_LIE_W, rel=1e-9)
    for a in agg["audited_steps"]:  # the honest agents' replays: exact to rounding
        assert a["failed"] in ([LIAR], []) and a["max_honest_deviation"] <= 1e-9, a
    audit_drops = [d for d in agg["dropped"] if d["reason"] == "failed the audit"]
    assert [d["turbine"] for d in audit_drops] == [LIAR]
    # during the run only the liar left (its kill at t = 0, the audit); after the last step
    # every agent leaves, which is no fault
    assert {d["turbine"] for d in agg["dropped"] if d["step"] < STEPS_C} == {LIAR}
    assert run["agents_dropped"] == 2
    excluded_at = audit_drops[0]["step"]
    records = _records(run_dir)
    gaps = {s for s, r in records.items() if r.get("verify_gap")}
    assert gaps and max(gaps) < excluded_at, (gaps, excluded_at)
    after = [r for s, r in records.items() if s >= excluded_at]
    assert after, (excluded_at, sorted(records))
    for r in after:  # without the liar the farm's answer is the centralized one again
        assert r["verified"] and r["max_ct_gap"] <= 1e-3, r
        assert LIAR + 1 not in r["live_turbines"], r
