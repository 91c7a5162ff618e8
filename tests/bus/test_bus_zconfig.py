"""BusSettings → zenoh.Config: docs/design.md §6 defaults, checked endpoints, accepted by Zenoh."""

from __future__ import annotations

import json
import socket

import pytest
import zenoh

from wfdmpc.bus.zconfig import BusSettings, check_endpoint, free_loopback_port


def _get(config: zenoh.Config, key: str) -> object:
    return json.loads(config.get_json(key))


def test_defaults_are_peer_loopback_no_multicast_short_lease() -> None:
    config = BusSettings().to_zenoh()
    assert _get(config, "mode") == "peer"
    assert _get(config, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    assert _get(config, "connect/endpoints") == []
    assert _get(config, "scouting/multicast/enabled") is False
    assert _get(config, "transport/link/tx/lease") == 1000


def test_hub_and_spoke_layouts() -> None:
    hub = BusSettings.hub(7450).to_zenoh()
    assert _get(hub, "listen/endpoints") == ["tcp/127.0.0.1:7450"]
    spoke = BusSettings.spoke(7450, lease_ms=2500).to_zenoh()
    assert _get(spoke, "connect/endpoints") == ["tcp/127.0.0.1:7450"]
    assert _get(spoke, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    assert _get(spoke, "transport/link/tx/lease") == 2500
    router = BusSettings(mode="router", listen=("tcp/0.0.0.0:7447",)).to_zenoh()
    assert _get(router, "mode") == "router"


@pytest.mark.parametrize("endpoint", ["tcp/127.0.0.1:7447", "udp/10.0.0.2:1", "tls/host.lan:7447",
                                      "quic/[::1]:7447", "tcp/localhost:65535"])
def test_good_endpoints(endpoint: str) -> None:
    assert check_endpoint(endpoint, "x", allow_port_zero=False) == endpoint
    BusSettings(connect=(endpoint,))


@pytest.mark.parametrize(("endpoint", "match"), [
    ("127.0.0.1:7447", "form"), ("tcp://127.0.0.1:7447", "form"), ("tcp/127.0.0.1", "form"),
    ("http/127.0.0.1:80", "protocol"), ("tcp/127.0.0.1:70000", "port"),
    ("tcp/127.0.0.1:0", "port"), ("tcp/bad host:1", "form"),
])
def test_bad_connect_endpoints_name_the_field(endpoint: str, match: str) -> None:
    with pytest.raises(ValueError, match=match) as info:
        BusSettings(connect=(endpoint,))
    assert "bus.connect[0]" in str(info.value)


def test_listen_may_use_port_zero_connect_may_not() -> None:
    BusSettings(listen=("tcp/127.0.0.1:0",))
    with pytest.raises(ValueError, match=r"bus\.connect\[1\].*port 0"):
        BusSettings(connect=("tcp/127.0.0.1:5", "tcp/127.0.0.1:0"))


def test_other_fields_are_validated() -> None:
    with pytest.raises(ValueError, match="mode"):
        BusSettings(mode="broker")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="client mode"):
        BusSettings(mode="client")
    with pytest.raises(ValueError, match="lease_ms"):
        BusSettings(lease_ms=10)
    with pytest.raises(ValueError, match="tuple"):
        BusSettings(listen=["tcp/127.0.0.1:1"])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="does not exist"):
        BusSettings(tls_root_ca_certificate="/nonexistent/ca.pem")
    with pytest.raises(ValueError, match="go together"):
        BusSettings(auth_user="alice")


def test_from_dict_refuses_unknown_keys_with_a_suggestion() -> None:
    s = BusSettings.from_dict({"mode": "peer", "listen": ["tcp/127.0.0.1:7447"], "lease_ms": 800})
    assert s.listen == ("tcp/127.0.0.1:7447",) and s.lease_ms == 800
    with pytest.raises(ValueError, match="did you mean 'lease_ms'"):
        BusSettings.from_dict({"lease_msec": 800})


def test_tls_and_auth_are_passed_through(tmp_path) -> None:
    ca = tmp_path / "ca.pem"
    ca.write_text("-----BEGIN CERTIFICATE-----\n")
    pw = tmp_path / "pw"
    pw.write_text("s3cret\n")
    d = tmp_path / "users"
    d.write_text("alice:s3cret\n")
    s = BusSettings(tls_root_ca_certificate=str(ca), tls_enable_mtls=True, auth_user="alice",
                    auth_password_file=str(pw), auth_dictionary_file=str(d))
    assert "s3cret" not in repr(s)
    config = s.to_zenoh()
    assert _get(config, "transport/link/tls/root_ca_certificate") == str(ca)
    assert _get(config, "transport/link/tls/enable_mtls") is True
    assert _get(config, "transport/auth/usrpwd/user") == "alice"
    assert _get(config, "transport/auth/usrpwd/password") == "s3cret"
    assert _get(config, "transport/auth/usrpwd/dictionary_file") == str(d)


def test_extra_settings_and_refused_keys() -> None:
    config = BusSettings(extra=(("transport/link/tx/keep_alive", "8"),)).to_zenoh()
    assert _get(config, "transport/link/tx/keep_alive") == 8
    with pytest.raises(ValueError, match="zenoh refused config no/such/key"):
        BusSettings(extra=(("no/such/key", "1"),)).to_zenoh()


def test_free_loopback_port_is_bindable() -> None:
    port = free_loopback_port()
    assert 1 <= port <= 65535
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", port))
