"""Strict, typed, frozen configuration sections with range-checked fields.

Every scenario section derives from :class:`Section`: unknown keys are refused (with the closest
valid name suggested), values are type-checked without silent coercion, NaN/inf are refused, and
each field carries its unit and allowed range so that error messages and the generated scenario
reference can name them.
"""

from __future__ import annotations

import difflib
import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError


class UsageError(ValueError):
    """Bad input from a person: a file, a field, an option or an endpoint was refused.

    The message is one short line (or one line per problem) naming the file, field or endpoint
    and what is allowed; the CLI prints it and exits 2, without a traceback.
    """


class ScenarioError(UsageError):
    """A scenario (or CLI override) was refused. The message names every bad key."""


class Section(BaseModel):
    """Base of all configuration sections: strict, frozen, no unknown keys, finite numbers."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, strict=True, allow_inf_nan=False, validate_default=True
    )


def field(
    default: Any = ...,
    *,
    doc: str,
    unit: str = "",
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    default_factory: Any = None,
) -> Any:
    """A described field. ``unit`` and the bounds are shown in errors and in the reference."""
    extra: dict[str, Any] = {"unit": unit}
    if default_factory is not None:
        return Field(
            default_factory=default_factory, description=doc, ge=ge, gt=gt, le=le, lt=lt,
            json_schema_extra=extra,
        )
    return Field(default, description=doc, ge=ge, gt=gt, le=le, lt=lt, json_schema_extra=extra)


def allowed_range(model: type[BaseModel], name: str) -> str:
    """Human-readable allowed range of field ``name`` of ``model`` (e.g. ``"> 0 m"``)."""
    info = model.model_fields.get(name)
    if info is None:
        return ""
    parts = []
    for meta in info.metadata:
        for attr, sym in (("ge", "≥"), ("gt", ">"), ("le", "≤"), ("lt", "<")):
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{sym} {value:g}" if isinstance(value, float) else f"{sym} {value}")
    unit = (info.json_schema_extra or {}).get("unit", "") if isinstance(
        info.json_schema_extra, dict) else ""
    text = " and ".join(parts)
    if unit and text:
        text += f" {unit}"
    return text


def _model_at(root: type[BaseModel], loc: tuple[Any, ...]) -> tuple[type[BaseModel] | None, str]:
    """Walk ``loc`` through nested Section models; return the owning model and the leaf name."""
    model: type[BaseModel] | None = root
    leaf = ""
    for part in loc:
        if not isinstance(part, str) or model is None:
            continue
        info = model.model_fields.get(part)
        leaf = part
        if info is None:
            return model, leaf
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
            leaf = ""
    return model, leaf


def format_validation_error(err: ValidationError, root: type[BaseModel], prefix: str = "") -> str:
    """One line per problem: ``plant.mesh.Nx: must be ≥ 5; got 2``."""
    lines = []
    for e in err.errors():
        loc = tuple(e["loc"])
        key = ".".join(str(p) for p in loc)
        if prefix:
            key = f"{prefix}.{key}" if key else prefix
        kind = e["type"]
        if kind == "extra_forbidden":
            owner, _ = _model_at(root, loc[:-1])
            name = str(loc[-1])
            valid = sorted(owner.model_fields) if owner is not None else []
            close = difflib.get_close_matches(name, valid, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            lines.append(f"{key}: unknown key{hint}; valid keys here: {', '.join(valid)}")
            continue
        owner, leaf = _model_at(root, loc)
        rng = allowed_range(owner, leaf) if owner is not None and leaf else ""
        got = e.get("input")
        got_text = ""
        if kind != "missing":
            if isinstance(got, float) and not math.isfinite(got):
                got_text = f"; got {got}"
            elif not isinstance(got, dict):
                text = repr(got)
                got_text = f"; got {text if len(text) < 80 else text[:77] + '...'}"
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        allowed = f" (allowed: {rng})" if rng and kind != "missing" else ""
        lines.append(f"{key}: {msg}{allowed}{got_text}")
    return "\n".join(lines)


def build(model: type[Section], data: dict[str, Any], prefix: str = "") -> Any:
    """Validate ``data`` into ``model`` or raise :class:`ScenarioError` listing every problem."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(format_validation_error(err, model, prefix)) from None
