"""GuiParams: the web GUI's limits and rates, as a dataclass loadable from the `[gui]` TOML table."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class GuiParams:
    host: str = "127.0.0.1"
    """Address to bind. Anything but a loopback address needs a token (printed at start)."""
    port: int = 8765
    """TCP port of the page and its WebSocket (0: any free port)."""
    max_message_bytes: int = 4096
    """A browser message longer than this is refused (counted, answered with an error)."""
    max_messages_per_s: float = 60.0
    """Sustained browser messages per second per socket; more are dropped (token bucket)."""
    burst_messages: int = 120
    """How many messages a socket may send at once before the rate limit applies."""
    max_clients: int = 16
    """Open sockets at most; one more is refused."""
    max_linear_speed: float = 0.8
    """m/s: the fastest forward speed teleop may command (the speed slider's top)."""
    max_angular_speed: float = 3.0
    """rad/s: the fastest turn teleop may command."""
    deadman_s: float = 0.5
    """A driving socket that sends no drive message for this long (wall time, timed by the server) is stopped.
    The page repeats its command every 0.1 s while a key is held."""
    drive_repeat_s: float = 0.05
    """Teleop commands are re-published this often while a key is held (the bridge stops after 0.5 s)."""
    trail_min_step_m: float = 0.02
    """A pose joins the trail when it is this far from the trail's last point."""
    trail_points: int = 5000
    """Trail points kept (the oldest go first)."""
    max_pose_hz: float = 30.0
    """Pose and drive frames of one channel at most this often (message time); the page draws at 60 Hz at best,
    and fewer messages leave its main thread free to draw."""
    max_particles_sent: int = 5000
    """Particles per frame at most (evenly sub-sampled beyond)."""
    full_map_fraction: float = 0.3
    """Send the whole map instead of a delta when more than this share of the cells changed."""
    rates_period_s: float = 1.0
    """How often channel rates go to the page (message time)."""
    rates_window_s: float = 2.0
    """Channel rates are averaged over this window (message time)."""
    analog_channel: str = "MBOT_ANALOG_IN"
    """Where the board reports its analog inputs (mbot_analog_t: battery volts on input 0)."""
    save_dir: str = "maps"
    """Where the page's "save map" writes NAME.map, NAME.pgm and NAME.yaml."""

    def __post_init__(self) -> None:
        from botlab.errors import BotlabError

        if not 0 <= self.port <= 65535:
            raise BotlabError(f"gui port must be 0..65535, not {self.port}")
        for name in ("max_message_bytes", "burst_messages", "max_clients", "trail_points", "max_particles_sent"):
            if getattr(self, name) < 1:
                raise BotlabError(f"gui {name} must be at least 1, not {getattr(self, name)}")
        for name in ("max_messages_per_s", "max_pose_hz", "max_linear_speed", "max_angular_speed", "deadman_s",
                     "drive_repeat_s", "rates_period_s", "rates_window_s"):
            if not getattr(self, name) > 0:
                raise BotlabError(f"gui {name} must be positive, not {getattr(self, name)}")
