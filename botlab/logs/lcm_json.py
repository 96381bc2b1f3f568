"""LCM messages as JSON, and their types as JSON Schema: how every channel of a log goes into MCAP.

Foxglove and Lichtblick read MCAP channels with `jsonschema` schemas and `json` messages on their
own, so each LCM type becomes a JSON Schema named after it ('mbot_lcm_msgs.pose2D_t'), and each
message an object with the same field names. Non-finite floats (not JSON) become null.
"""

from __future__ import annotations

import importlib
import json
import math
from typing import Any

_INTEGER = {"int8_t", "int16_t", "int32_t", "int64_t", "byte"}
_NUMBER = {"float", "double"}


def _field_schema(typename: str) -> dict[str, Any]:
    if typename in _INTEGER:
        return {"type": "integer"}
    if typename in _NUMBER:
        return {"type": ["number", "null"]}
    if typename == "boolean":
        return {"type": "boolean"}
    if typename == "string":
        return {"type": "string"}
    cls = _resolve(typename)
    return _object_schema(cls)


def _resolve(typename: str) -> type:
    module, _, name = typename.rpartition(".")
    return getattr(importlib.import_module(f"{module}.{name}"), name)


def _object_schema(cls: type) -> dict[str, Any]:
    props: dict[str, Any] = {}
    for name, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        schema = _field_schema(typename)
        for _ in dims or ():
            schema = {"type": "array", "items": schema}
        props[name] = schema
    return {"type": "object", "properties": props, "required": list(cls.__slots__)}


def json_schema(cls: type, title: str) -> dict[str, Any]:
    """The JSON Schema of an LCM message class."""
    schema = _object_schema(cls)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, **schema}


def to_plain(msg: Any) -> Any:
    """An LCM message as dicts and lists (floats as Python floats)."""
    if hasattr(msg, "__slots__") and hasattr(msg, "__typenames__"):
        out = {}
        for name, typename in zip(msg.__slots__, msg.__typenames__):
            value = getattr(msg, name)
            if typename in _INTEGER or typename in _NUMBER or typename in ("boolean", "string"):
                if isinstance(value, bytes):
                    value = list(value)
                out[name] = value
            else:
                out[name] = to_plain(value)
        return out
    if isinstance(msg, (list, tuple)):
        return [to_plain(v) for v in msg]
    return msg


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def dumps(value: Any) -> bytes:
    """Compact JSON bytes; NaN and infinities become null (JSON has neither)."""
    try:
        return json.dumps(value, separators=(",", ":"), allow_nan=False).encode()
    except ValueError:
        return json.dumps(_finite(value), separators=(",", ":"), allow_nan=False).encode()
