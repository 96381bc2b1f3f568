"""Parameters as dataclasses, loadable from a TOML file and overridable from the CLI.

Every node's parameters are a dataclass with documented defaults (the original
botlab's values where known). A TOML file holds one table per dataclass section,
for example `[slam]` or `[controller.pure_pursuit]`; unknown keys are an error, so
that a typo never silently keeps a default.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any, TypeVar

from botlab.errors import BotlabError

T = TypeVar("T")


def from_dict(cls: type[T], values: dict[str, Any], where: str = "") -> T:
    """Build dataclass `cls` (all fields defaulted) from a dict, recursing into nested dataclasses."""
    defaults = cls()
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key not in names:
            raise BotlabError(f"unknown parameter {where}{key!r}; known: {', '.join(sorted(names))}")
        current = getattr(defaults, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            kwargs[key] = from_dict(type(current), value, f"{where}{key}.")
        else:
            kwargs[key] = _checked(value, current, f"{where}{key}")
    return cls(**kwargs)


def _checked(value: Any, default: Any, name: str) -> Any:
    """value, if it has the default's kind (an int serves for a float); a clear error otherwise, so that a
    wrong type in a file stops at loading, not as a traceback deep inside the node that reads it."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
        kind = "true or false"
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
        kind = "an integer"
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        kind = "a number"
        value = float(value) if ok else value
    elif isinstance(default, str):
        ok = isinstance(value, str)
        kind = "a string"
    else:
        return value  # None defaults, tuples, enums: the dataclass validates them
    if not ok:
        raise BotlabError(f"parameter {name} must be {kind}, not {value!r}")
    return value


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML parameter file, with a clear error when it is missing or malformed."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise BotlabError(f"config file {path} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise BotlabError(f"config file {path}: {exc}") from None


def load_section(cls: type[T], path: str | Path | None, section: str) -> T:
    """Dataclass `cls` from table `section` of the TOML file at `path` (defaults when None)."""
    if path is None:
        return cls()
    table: Any = load_toml(path)
    for part in section.split("."):
        table = table.get(part, {}) if isinstance(table, dict) else {}
    return from_dict(cls, table, f"[{section}] ")


def override(params: T, **changes: Any) -> T:
    """A copy of `params` with the CLI flags that were given (None means not given)."""
    given = {k: v for k, v in changes.items() if v is not None}
    return dataclasses.replace(params, **given) if given else params
