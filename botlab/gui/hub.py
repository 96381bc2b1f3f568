"""The hand-over between the thread that hears LCM (the node) and the server's event loop.

The node calls `publish` from its own thread; the hub stamps each frame with the wall
time it was heard (for the page's latency figure), encodes it once, and queues it for
every socket. A socket that falls behind gets only the newest frame of each kind (a
pose, the particles...), never a backlog; the map is diffed per socket against what
that socket already has, so a slow one gets one larger delta rather than many.
Commands go the other way through `inbox`, a thread-safe queue the node drains.
"""

from __future__ import annotations

import asyncio
import itertools
import queue
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from botlab.gui.convert import binary_frame, map_delta_frame, map_full_frame, text_frame
from botlab.gui.params import GuiParams

SNAPSHOT_EVENTS = 20  # the newest event lines a new socket is sent


@dataclass
class MapState:
    cells: np.ndarray  # int8 (h, w), not written after it is handed over
    origin: tuple[float, float]
    res: float
    utime: int
    rx: float  # wall ms when it was heard


@dataclass
class Client:
    """One open socket: what is queued for it and what it already has of the map."""

    id: int
    authed: bool
    pending: dict = field(default_factory=dict)  # key -> encoded frame, newest wins
    map_due: bool = False
    map_cells: np.ndarray | None = None
    map_geometry: tuple | None = None
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    bytes_sent: int = 0
    frames_sent: int = 0
    driving: bool = False  # its last drive message asked for motion (the server's dead-man watches it)
    last_drive: float = 0.0  # time.monotonic() of its last drive message


def wall_ms() -> float:
    return time.time() * 1000.0


class Hub:
    def __init__(self, params: GuiParams | None = None):
        self.params = params or GuiParams()
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()  # (client id, command)
        self.clients: dict[int, Client] = {}
        self.loop: asyncio.AbstractEventLoop | None = None
        self._lock = threading.Lock()
        self._snapshot: dict[str, str | bytes] = {}
        self._events: list[str] = []
        self._map: MapState | None = None
        self._ids = itertools.count(1)
        self._seq = itertools.count()
        self._calls: list = []
        self._wake_pending = False
        self.stats = {"frames_published": 0, "bytes_sent": 0, "frames_sent": 0, "malformed": 0, "oversized": 0,
                      "rate_limited": 0, "unauthenticated": 0, "refused_sockets": 0, "sockets_opened": 0}
        self.hello: dict = {"t": "hello"}

    # ---- from the node's thread -----------------------------------------------------------------
    def publish(self, key: str, header: dict, payload: bytes | None = None, keep: bool = True) -> None:
        """Queue a frame of kind `key` for every socket (newest of a kind wins); keep=True: new sockets get it too."""
        header["rx"] = wall_ms()
        data = text_frame(header) if payload is None else binary_frame(header, payload)
        with self._lock:
            self.stats["frames_published"] += 1
            if keep:
                self._snapshot[key] = data
        self._call(self._deliver, key, data)

    def event(self, text: str, level: str = "info", client_id: int | None = None) -> None:
        """A line for the page's event list: to one socket (a reply) or to all."""
        header = {"t": "event", "level": level, "text": text, "rx": wall_ms()}
        data = text_frame(header)
        if client_id is None:
            with self._lock:
                self._events = (self._events + [data])[-SNAPSHOT_EVENTS:]
        self._call(self._deliver, f"event{next(self._seq)}", data, client_id)

    def reply(self, client_id: int, key: str, header: dict) -> None:
        """A JSON frame for one socket only (an answer to what it asked)."""
        header["rx"] = wall_ms()
        self._call(self._deliver, key, text_frame(header), client_id)

    def set_map(self, cells: np.ndarray, origin: tuple[float, float], res: float, utime: int) -> None:
        state = MapState(cells, origin, res, utime, wall_ms())
        with self._lock:
            self._map = state
            self.stats["frames_published"] += 1
        self._call(self._map_changed)

    def clear(self) -> None:
        """Forget everything shown (a log seek, another log): every socket starts over."""
        with self._lock:
            self._snapshot.clear()
            self._events.clear()
            self._map = None
        self._call(self._reset_clients)

    @property
    def current_map(self) -> MapState | None:
        return self._map

    # ---- inside the loop ------------------------------------------------------------------------
    def _call(self, fn, *args) -> None:
        """Run fn(*args) in the loop: queued, with one wake-up of the loop per batch rather than per frame."""
        loop = self.loop
        if loop is None or loop.is_closed():
            return
        with self._lock:
            self._calls.append((fn, args))
            if self._wake_pending:
                return
            self._wake_pending = True
        try:
            loop.call_soon_threadsafe(self._run_calls)
        except RuntimeError:  # the loop is closing
            pass

    def _run_calls(self) -> None:
        with self._lock:
            calls, self._calls = self._calls, []
            self._wake_pending = False
        for fn, args in calls:
            fn(*args)

    def _deliver(self, key: str, data, client_id: int | None = None) -> None:
        targets = self.clients.values() if client_id is None else [c for c in (self.clients.get(client_id),) if c]
        for client in targets:
            client.pending.pop(key, None)  # re-insert at the end: frames stay in the order they were heard
            client.pending[key] = data
            client.wake.set()

    def _map_changed(self) -> None:
        for client in self.clients.values():
            client.map_due = True
            client.wake.set()

    def _reset_clients(self) -> None:
        reset = text_frame({"t": "reset", "rx": wall_ms()})
        for client in self.clients.values():
            client.pending.clear()
            client.map_cells = client.map_geometry = None
            client.pending["reset"] = reset
            client.wake.set()

    def add_client(self, authed: bool) -> Client:
        client = Client(next(self._ids), authed)
        hello = dict(self.hello, client=client.id, authed=authed)
        client.pending["hello"] = text_frame(hello)
        with self._lock:
            client.pending.update(self._snapshot)
            for i, data in enumerate(self._events):
                client.pending[f"old{i}"] = data
            client.map_due = self._map is not None
        self.clients[client.id] = client
        self.stats["sockets_opened"] += 1
        client.wake.set()
        return client

    def remove_client(self, client: Client) -> None:
        self.clients.pop(client.id, None)

    def next_frames(self, client: Client) -> list:
        """What to send the socket now, in order: the map (full or delta) first, then the queued frames."""
        out = []
        if client.map_due:
            client.map_due = False
            frame = self._map_frame(client)
            if frame is not None:
                out.append(frame)
        out.extend(client.pending.values())
        client.pending.clear()
        return out

    def _map_frame(self, client: Client) -> bytes | None:
        state = self._map
        if state is None:
            return None
        geometry = (state.cells.shape, state.origin, state.res)
        frame = None
        if client.map_cells is not None and client.map_geometry == geometry:
            frame = map_delta_frame(client.map_cells, state.cells, state.utime)
            if frame is None:
                return None
            if frame[0]["n"] > self.params.full_map_fraction * state.cells.size:
                frame = None
        if frame is None:
            frame = map_full_frame(state.cells, state.origin, state.res, state.utime)
        client.map_cells, client.map_geometry = state.cells, geometry
        header, payload = frame
        header["rx"] = state.rx
        return binary_frame(header, payload)
