"""What the wire layer lets through (TOML table [wire]); every bound is far outside what a healthy robot sends."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class WireParams:
    # --- time: a message is checked against the clock of the node that receives it
    max_future_s: float = 2.0
    """A message stamped this far ahead of the node's clock is dropped (and never moves the clock)."""
    max_past_s: float = 60.0
    """A message stamped this far behind the node's clock is dropped."""
    anchor_messages: int = 3
    """A process node trusts no stamp until this many stamped messages agree (within the window) ..."""
    anchor_span_s: float = 0.05
    """... over at least this many wall seconds (a burst sent at once is not a clock)."""
    reanchor_after_s: float = 2.0
    """Wall seconds without one in-window message, while agreeing out-of-window ones keep coming, after which the
    node follows them (its source restarted with another clock); a flood beside live traffic never does this."""
    # --- values
    max_abs_value: float = 1e9
    """Any float field beyond this (or not finite) is a corrupt or hostile message."""
    max_abs_position_m: float = 1e5
    max_abs_angle_rad: float = 1e3
    max_linear_speed: float = 5.0
    """m/s: a drive command faster than this is no MBot's."""
    max_angular_speed: float = 20.0
    max_wheel_speed: float = 100.0
    """rad/s, MBOT_MOTOR_VEL(_CMD)."""
    max_lidar_range_m: float = 100.0
    max_array_length: int = 1_000_000
    """rays, path poses, particles."""
    max_grid_side: int = 20_000
    max_string_length: int = 4096
    # --- rates (token buckets on the node's clock; burst = one second's worth, at least 3)
    lidar_hz: float = 40.0
    """The Sweep and RPLidar scan at 5-15 Hz."""
    map_hz: float = 10.0
    reset_hz: float = 5.0
    """MBOT_SYSTEM_RESET, MBOT_ODOMETRY_RESET."""
    path_hz: float = 50.0
    default_hz: float = 2000.0
    """Every other channel."""
