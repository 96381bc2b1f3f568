"""Flatten an LCM message into named columns for CSV export.

Scalars are one column (nested structs as `pose.x`); fixed-size arrays one column per
element (`ticks[0]`); variable-length arrays (ranges[num_ranges], path[path_length])
one column holding a JSON list, since their length changes from row to row.
"""

from __future__ import annotations

import json
import math
from typing import Any
from collections.abc import Iterator

import numpy as np

_PRIMITIVES = {"int8_t", "int16_t", "int32_t", "int64_t", "byte", "float", "double", "boolean", "string"}


def _plain(value: Any, typename: str) -> Any:
    if typename == "boolean":
        return int(bool(value))
    if typename == "float" and isinstance(value, float) and math.isfinite(value):
        return float(str(np.float32(value)))  # shortest text that is the same float32: 0.2, not 0.200000003
    return value


def _to_json(value: Any, typename: str = "") -> Any:
    """Message / array -> JSON-able value (structs become objects, float32 values shortest)."""
    if hasattr(value, "__slots__") and hasattr(value, "__typenames__"):
        return {name: _to_json(getattr(value, name), tn) for name, tn in zip(value.__slots__, value.__typenames__)}
    if isinstance(value, (list, tuple)):
        return [_to_json(v, typename) for v in value]
    if isinstance(value, bytes):
        return value.hex()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return _plain(value, typename)


def _fixed_indices(dims: list[Any]) -> Iterator[tuple[int, ...]]:
    if not dims:
        yield ()
        return
    for i in range(int(dims[0])):
        for rest in _fixed_indices(dims[1:]):
            yield (i, *rest)


def flatten(msg: Any, prefix: str = "") -> dict[str, Any]:
    """Column name -> value for one message, in field order."""
    out: dict[str, Any] = {}
    for name, typename, dims in zip(msg.__slots__, msg.__typenames__, msg.__dimensions__):
        value = getattr(msg, name)
        column = prefix + name
        if dims is None:
            if typename in _PRIMITIVES:
                out[column] = _plain(value, typename)
            else:
                out.update(flatten(value, column + "."))
        elif all(isinstance(d, int) for d in dims):
            for index in _fixed_indices(dims):
                item = value
                for i in index:
                    item = item[i]
                label = column + "".join(f"[{i}]" for i in index)
                if typename in _PRIMITIVES:
                    out[label] = _plain(item, typename)
                else:
                    out.update(flatten(item, label + "."))
        else:
            out[column] = json.dumps(_to_json(value, typename), separators=(",", ":"))
    return out
