"""The wire layer: everything a node hears passes one guard (type by fingerprint, values, time window, rate).

Hooked once into both runtimes (botlab.runtime), so every node gets it without code of its own.
"""

from botlab.wire.guard import INVALID, RATE, UNDECODABLE, WRONG_TYPE, WireGuard
from botlab.wire.params import WireParams
from botlab.wire.time_window import FUTURE, PAST, UNANCHORED, TimeWindow
from botlab.wire.types import ROLE_TYPES, accepted_fingerprints
from botlab.wire.validators import problem

__all__ = [
    "FUTURE", "INVALID", "PAST", "RATE", "ROLE_TYPES", "UNANCHORED", "UNDECODABLE", "WRONG_TYPE",
    "TimeWindow", "WireGuard", "WireParams", "accepted_fingerprints", "problem",
]
