"""The shipped deploy/secure templates are what the code generates, and they load."""

from __future__ import annotations

import json
from pathlib import Path

from deploy.secure import make_templates
from wfdmpc.bus.zconfig import BusSettings

SECURE = Path(make_templates.__file__).parent


def test_templates_are_up_to_date() -> None:
    for name, text in make_templates.templates().items():
        shipped = (SECURE / name).read_text()
        assert shipped == text, (f"deploy/secure/{name} is stale: run "
                                 "python -m deploy.secure.make_templates")


def test_role_templates_load_once_the_placeholder_is_filled(tmp_path: Path) -> None:
    for name in ("plant.bus.json", "aggregator.bus.json", "agent-0.bus.json"):
        cn = name.removesuffix(".bus.json")
        for f in ("ca.pem", f"{cn}.pem", f"{cn}-key.pem"):
            (tmp_path / f).write_text("placeholder")  # BusSettings checks the files exist
        text = (SECURE / name).read_text().replace(make_templates.PLACEHOLDER, str(tmp_path))
        s = BusSettings.from_dict(json.loads(text))
        assert s.mode == "client" and s.link_protocols == ("tls",) and s.tls_enable_mtls
    router = json.loads((SECURE / "router.json5").read_text())
    assert router["access_control"]["default_permission"] == "deny"
    assert {s["cert_common_names"][0] for s in router["access_control"]["subjects"]} == {
        "plant", "aggregator", "reference", "launcher", "operator", "recorder", "monitor",
        "agent-0", "agent-1", "agent-2"}
