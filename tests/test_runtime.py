"""The in-process runtime: real LCM encoding on memq, deterministic dispatch, node ticks."""

from __future__ import annotations

from botlab.msgs.mbot_lcm_msgs import pose2D_t, timestamp_t
from botlab.runtime import Node
from botlab.runtime.inprocess import InProcessRuntime


class Echo(Node):
    """Answers every TIMESYNC with a pose carrying its utime, and counts ticks."""

    tick_us = 100_000

    def __init__(self, bus):
        super().__init__(bus)
        self.ticks: list[int] = []

    def subscriptions(self):
        return {"PING": self.on_ping}

    def on_ping(self, msg):
        out = pose2D_t()
        out.utime = msg.utime
        self.bus.publish("PONG", out)

    def on_time(self, utime):
        self.ticks.append(utime)


class Sink(Node):
    def __init__(self, bus):
        super().__init__(bus)
        self.got: list[int] = []

    def subscriptions(self):
        return {"PONG": lambda m: self.got.append(m.utime)}


def test_messages_chain_through_nodes_before_time_advances() -> None:
    rt = InProcessRuntime()
    echo, sink = rt.add(Echo(rt.bus)), rt.add(Sink(rt.bus))
    for t in (1, 2, 3):
        ping = timestamp_t()
        ping.utime = t
        rt.bus.publish("PING", ping)
        rt.advance_to(t * 1000)
        assert sink.got[-1] == t
    rt.advance_to(350_000)
    assert echo.ticks == [0, 100_000, 200_000, 300_000]
    assert rt.utime == 350_000
