"""Every event of every shared log decodes (LCM's own channels aside); skips when ../shared/data is absent."""

from __future__ import annotations

import pytest

from botlab.channels import W20, detect_profile
from botlab.logs import iter_messages, log_channels, read_events
from botlab.logs.inventory import inventory
from botlab.msgs import registry
from conftest import DATA, shared_path

SHARED_LOGS = [p.relative_to(DATA).as_posix() for p in sorted(DATA.glob("botlab_logs/*.log"))
               + sorted(DATA.glob("odometry_logs/*.log"))] or ["botlab_logs/sweep_drive_square_10mx10m_5cm.log"]


@pytest.mark.parametrize("name", SHARED_LOGS)
def test_every_event_decodes(name: str) -> None:
    path = shared_path("data", name)
    events = list(read_events(path))
    assert events, "a shared log has events"
    assert [e.eventnum for e in events] == sorted(e.eventnum for e in events)
    messages = iter_messages(path)
    decoded = sum(1 for _ in messages)
    assert dict(messages.unknown) == {} and dict(messages.undecodable) == {}
    assert set(messages.internal) <= registry.LCM_INTERNAL_CHANNELS
    assert decoded + sum(messages.internal.values()) == len(events)
    unknown = {e.channel for e in events if registry.type_for(e.data) is None}
    assert unknown <= registry.LCM_INTERNAL_CHANNELS


@pytest.mark.parametrize("name", SHARED_LOGS)
def test_shared_logs_are_w20(name: str) -> None:
    assert detect_profile(log_channels(shared_path("data", name))) is W20


def test_sweep_drive_square_inventory() -> None:
    inv = inventory(shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.log"))
    assert inv.error is None
    ch = inv.channels
    assert (ch["TRUE_POSE"].count, ch["TRUE_POSE"].type_name) == (2428, "pose2D_t")
    assert (ch["LIDAR"].count, ch["LIDAR"].type_name) == (125, "lidar_t")
    assert ch["ODOMETRY"].rate_hz == pytest.approx(50, abs=1)
    assert ch["MBOT_ENCODERS"].rate_hz == pytest.approx(25, abs=1)
    assert ch["TRUE_POSE"].rate_hz == pytest.approx(95, abs=5)
    assert ch["LIDAR"].rate_hz == pytest.approx(5, abs=0.5)
    assert ch["LCM_SELF_TEST"].type_name == "lcm-internal"
    assert inv.duration_s == pytest.approx(25, abs=1)
    assert sum(c.undecodable + c.unknown for c in ch.values()) == 0
    assert inv.profile is W20
