"""Decode any LCM event by its fingerprint, whatever the channel (what lcm-spy does).

Where two generations share a fingerprint (pose2D_t and odometry_t, path2D_t and
robot_path_t) the F24 class is used: the bytes, and so the fields, are the same.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any

_PACKAGES = ("botlab.msgs.mbot_lcm_msgs", "botlab.msgs.mbot_classic")  # first wins on a shared fingerprint
_BY_FINGERPRINT: dict[bytes, type] = {}
_BY_NAME: dict[str, type] = {}

# Channels that LCM itself publishes (lcm-logger's self test, the tunnel); not messages of ours.
LCM_INTERNAL_CHANNELS = frozenset({"LCM_SELF_TEST", "LCM_TUNNEL_INTROSPECT"})


def _load() -> None:
    if _BY_FINGERPRINT:
        return
    for package_name in _PACKAGES:
        package = importlib.import_module(package_name)
        short = package_name.rsplit(".", 1)[1]
        for info in pkgutil.iter_modules(package.__path__):
            cls = getattr(importlib.import_module(f"{package_name}.{info.name}"), info.name, None)
            if cls is None or not hasattr(cls, "_get_packed_fingerprint"):
                continue
            _BY_FINGERPRINT.setdefault(cls._get_packed_fingerprint(), cls)
            _BY_NAME[f"{short}.{info.name}"] = cls
            _BY_NAME.setdefault(info.name, cls)


def type_for(data: bytes) -> type | None:
    """The message class whose fingerprint starts `data`, or None when unknown."""
    _load()
    return _BY_FINGERPRINT.get(bytes(data[:8]))


def decode(data: bytes) -> Any:
    """Decoded message, or None when the fingerprint is unknown. Raises ValueError on a bad body."""
    cls = type_for(data)
    if cls is None:
        return None
    try:
        return cls.decode(data)
    except Exception as exc:  # generated decoders raise struct.error, ValueError, IndexError...
        raise ValueError(f"{cls.__name__}: cannot decode {len(data)} bytes: {exc}") from None


def type_named(name: str) -> type:
    """Class by type name, optionally package-qualified ('mbot_classic.mbot_imu_t')."""
    _load()
    return _BY_NAME[name]


def all_types() -> dict[bytes, type]:
    _load()
    return dict(_BY_FINGERPRINT)
