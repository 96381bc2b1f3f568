"""The serial port the bridge talks through: opened from a pyserial URL / device path, or given as an object.

Any object with pyserial's `read(n)`, `write(b)` and `in_waiting` works (a
`serial.Serial`, `serial_for_url("loop://")`, a pty, the simulator's in-process
board). A port opened from a name can be reopened when it comes back.
"""

from __future__ import annotations

from typing import Any


class PortError(OSError):
    """The port could not be opened."""


def open_port(spec: str, baudrate: int = 115200) -> Any:
    """Open a device path or pyserial URL non-blocking (read timeout 0, short write timeout)."""
    import serial

    try:
        return serial.serial_for_url(spec, baudrate=baudrate, timeout=0, write_timeout=0.2)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise PortError(f"cannot open serial port {spec!r}: {exc}") from None


class PortLink:
    """Holds the port, turns its failures into 'lost', and reopens it when it was opened by name."""

    def __init__(self, port: Any, baudrate: int = 115200):
        self.baudrate = baudrate
        if isinstance(port, str):
            self.spec: str | None = port
            self.port: Any = None
        else:
            self.spec = None
            self.port = port
        self._ok = self.port is not None  # False after a failure, until reopened
        self.lost_count = 0
        self.write_failures = 0
        self.last_error = ""

    @property
    def connected(self) -> bool:
        return self._ok and self.port is not None and bool(getattr(self.port, "is_open", True))

    def try_open(self) -> bool:
        """(Re)open the port; True when it is open now."""
        if self.connected:
            return True
        try:
            if self.spec is not None:
                self.port = open_port(self.spec, self.baudrate)
            elif self.port is not None and not getattr(self.port, "is_open", True) and hasattr(self.port, "open"):
                self.port.open()
        except Exception as exc:  # noqa: BLE001 - any driver failure means "not yet"
            self.last_error = str(exc)
            if self.spec is not None:
                self.port = None
            return False
        self._ok = self.port is not None
        return self.connected

    def read(self) -> bytes | None:
        """All bytes waiting (maybe b""), or None when the port was lost (then it is closed)."""
        if not self.connected:
            return None
        try:
            n = self.port.in_waiting
            return bytes(self.port.read(n)) if n else b""
        except Exception as exc:  # noqa: BLE001 - serial drivers raise SerialException, OSError, TypeError...
            self._lost(exc)
            return None

    def flush_input(self) -> int:
        """Discard every byte waiting to be read (stale frames from before a (re)connect); returns how many."""
        if not self.connected:
            return 0
        try:
            n = int(self.port.in_waiting)
            if hasattr(self.port, "reset_input_buffer"):
                self.port.reset_input_buffer()
            elif n:
                self.port.read(n)
            return n
        except Exception as exc:  # noqa: BLE001 - a port that fails here is lost like on a read
            self._lost(exc)
            return 0

    def write(self, data: bytes) -> bool:
        if not self.connected:
            return False
        try:
            self.port.write(data)
            return True
        except Exception as exc:  # noqa: BLE001
            name = type(exc).__name__
            if "Timeout" in name:  # the other end is not reading: drop this frame, keep the port
                self.write_failures += 1
                return False
            self._lost(exc)
            return False

    def _lost(self, exc: BaseException) -> None:
        self.lost_count += 1
        self.last_error = f"{type(exc).__name__}: {exc}"
        self.close()

    def close(self) -> None:
        """Close a port this link opened (or a pyserial object, which can be reopened); others are kept."""
        self._ok = False
        port = self.port
        if port is None:
            return
        if self.spec is not None or hasattr(port, "open"):
            try:
                port.close()
            except Exception:  # noqa: BLE001 - closing a dead port may fail; it is closed either way
                pass
        if self.spec is not None:
            self.port = None
