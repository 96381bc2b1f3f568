"""The GUI server over real sockets on 127.0.0.1: the page, the token, size / rate / origin limits, socket drops."""

from __future__ import annotations

import asyncio
import contextlib
import json
import queue
import time

import aiohttp
import pytest

from botlab.gui import commands as cmd
from botlab.gui.hub import Hub
from botlab.gui.params import GuiParams
from botlab.gui.server import GuiServer, TokenBucket


@pytest.fixture
def server(request):
    token = getattr(request, "param", None)
    hub = Hub(GuiParams(port=0, max_messages_per_s=50, burst_messages=20))
    srv = GuiServer(hub, token=token)
    srv.start()
    yield srv
    srv.stop()


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 20))


async def receive_until(ws, pred, timeout=5.0):
    """Frames (decoded JSON text frames) until one satisfies pred; returns that one."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        msg = await ws.receive(timeout=max(0.01, end - time.monotonic()))
        if msg.type == aiohttp.WSMsgType.TEXT:
            frame = json.loads(msg.data)
            if pred(frame):
                return frame
        elif msg.type in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED, aiohttp.WSMsgType.CLOSING):
            return msg
    raise AssertionError("no such frame")


@contextlib.asynccontextmanager
async def page_socket(srv, query=""):
    """A socket as the page opens one, once its hello frame came: yields (ws, hello)."""
    async with aiohttp.ClientSession() as s:
        async with s.ws_connect(ws_url(srv, query)) as ws:
            yield ws, await receive_until(ws, lambda f: f["t"] == "hello")


def inbox(hub, wait=0.5):
    out = []
    end = time.monotonic() + wait
    while time.monotonic() < end:
        try:
            out.append(hub.inbox.get(timeout=0.02))
        except queue.Empty:
            pass
    return out


def ws_url(srv, query=""):
    return f"http://127.0.0.1:{srv.port}/ws{query}"


def test_the_page_and_its_assets_come_from_the_package(server):
    async def go():
        async with aiohttp.ClientSession() as s:
            async with s.get(f"http://127.0.0.1:{server.port}/") as r:
                assert r.status == 200 and "default-src 'self'" in r.headers["Content-Security-Policy"]
                page = await r.text()
            assert "/static/app.js" in page and "http" not in page.replace("http-equiv", "")  # no CDN
            for name in ("app.js", "style.css"):
                async with s.get(f"http://127.0.0.1:{server.port}/static/{name}") as r:
                    assert r.status == 200 and len(await r.read()) > 1000
            async with s.get(f"http://127.0.0.1:{server.port}/static/..%2Fserver.py") as r:
                assert r.status == 404

    run(go())


def test_malformed_and_oversized_messages_get_a_clear_answer_and_the_server_lives_on(server):
    hub = server.hub

    async def go():
        async with page_socket(server) as (ws, hello):
            assert hello["authed"] is True  # loopback without a token: this page may drive
            await ws.send_str("{nope")
            err = await receive_until(ws, lambda f: f["t"] == "event")
            assert err["level"] == "error" and "not JSON" in err["text"]
            await ws.send_str(json.dumps({"t": "drive", "vx": 99, "wz": 0}))
            err = await receive_until(ws, lambda f: f["t"] == "event")
            assert "outside" in err["text"]
            await ws.send_bytes(b"\x00" * 10)
            err = await receive_until(ws, lambda f: f["t"] == "event")
            assert "binary" in err["text"]
            await ws.send_str(json.dumps({"t": "goal", "x": 0, "y": 0, "pad": "x" * 5000}))
            err = await receive_until(ws, lambda f: f["t"] == "event")
            assert "refused a message of" in err["text"] and "4096" in err["text"]
            await ws.send_str("x" * (4096 * 17))  # far beyond the limit: the socket is closed (1009)
            closed = await receive_until(ws, lambda f: False)
            assert ws.close_code == 1009 or closed.type != aiohttp.WSMsgType.TEXT
        async with page_socket(server) as (ws, _):  # and the next socket works
            await ws.send_str(json.dumps({"t": "estop"}))
            await asyncio.sleep(0.2)

    run(go())
    got = [c for _, c in inbox(hub)]
    assert cmd.EStop(True) in got and not any(isinstance(c, cmd.Drive) for c in got)
    assert hub.stats["malformed"] == 3 and hub.stats["oversized"] == 1


@pytest.mark.parametrize("server", ["s3cret-token"], indirect=True)
def test_a_socket_without_the_token_may_watch_but_not_drive(server):
    hub = server.hub

    async def go():
        async with page_socket(server) as (ws, hello):
            assert hello["authed"] is False
            await ws.send_str(json.dumps({"t": "drive", "vx": 0.2, "wz": 0}))
            err = await receive_until(ws, lambda f: f["t"] == "event")
            assert "not authenticated" in err["text"]
            await ws.send_str(json.dumps({"t": "auth", "token": "guess"}))
            err = await receive_until(ws, lambda f: f["t"] == "event")
            assert "wrong token" in err["text"]
            assert inbox(hub, 0.2) == []
            await ws.send_str(json.dumps({"t": "auth", "token": "s3cret-token"}))
            ok = await receive_until(ws, lambda f: f["t"] == "auth" and f["authed"])  # after the wrong one's
            assert ok["authed"] is True
            await ws.send_str(json.dumps({"t": "drive", "vx": 0.2, "wz": 0}))
            await asyncio.sleep(0.2)
        async with page_socket(server, "?token=s3cret-token") as (ws, hello):
            assert hello["authed"] is True

    run(go())
    assert [c for _, c in inbox(hub) if isinstance(c, cmd.Drive)] == [cmd.Drive(0.2, 0.0)]
    assert hub.stats["unauthenticated"] == 1


def test_another_host_needs_a_token_and_the_url_carries_it():
    srv = GuiServer(Hub(GuiParams(host="0.0.0.0", port=0)))
    assert srv.token and len(srv.token) >= 20
    srv.port = 8765
    assert srv.url.endswith(f"/?token={srv.token}")
    assert GuiServer(Hub(GuiParams())).token is None


def test_a_page_from_another_origin_cannot_open_the_socket(server):
    async def go():
        async with aiohttp.ClientSession() as s:
            with pytest.raises(aiohttp.WSServerHandshakeError) as exc:
                await s.ws_connect(ws_url(server), headers={"Origin": "http://evil.example"})
            assert exc.value.status == 403
            async with s.ws_connect(ws_url(server), headers={"Origin": f"http://localhost:{server.port}"}) as ws:
                await receive_until(ws, lambda f: f["t"] == "hello")

    run(go())


def test_a_flood_is_rate_limited_and_said_so(server):
    hub = server.hub

    async def go():
        async with page_socket(server) as (ws, _):
            for _ in range(200):
                await ws.send_str(json.dumps({"t": "drive", "vx": 0.1, "wz": 0}))
            err = await receive_until(ws, lambda f: f["t"] == "event" and "too many" in f["text"])
            assert err["level"] == "error"

    run(go())
    passed = [c for _, c in inbox(hub) if isinstance(c, cmd.Drive)]
    assert 20 <= len(passed) < 120 and hub.stats["rate_limited"] >= 80


def test_a_closed_socket_is_reported_to_the_node(server):
    hub = server.hub

    async def go():
        async with page_socket(server) as (ws, hello):
            await ws.send_str(json.dumps({"t": "drive", "vx": 0.1, "wz": 0}))
            await asyncio.sleep(0.1)
            return hello["client"]

    client = run(go())
    got = inbox(hub)
    assert (client, cmd.Drive(0.1, 0.0)) in got and (client, cmd.Disconnected()) in got


def test_frames_reach_every_socket_and_new_ones_get_the_latest_state(server):
    hub = server.hub

    async def go():
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(ws_url(server)) as first:
                await receive_until(first, lambda f: f["t"] == "hello")
                hub.publish("explore", {"t": "explore", "state": "EXPLORING_MAP"})
                got = await receive_until(first, lambda f: f["t"] == "explore")
                assert got["state"] == "EXPLORING_MAP" and got["rx"] > 0
                async with s.ws_connect(ws_url(server)) as second:
                    got = await receive_until(second, lambda f: f["t"] == "explore")
                    assert got["state"] == "EXPLORING_MAP"

    run(go())


def test_token_bucket():
    t = [0.0]
    bucket = TokenBucket(10.0, 5, clock=lambda: t[0])
    assert sum(bucket.take() for _ in range(20)) == 5
    t[0] = 0.5
    assert sum(bucket.take() for _ in range(20)) == 5


def test_a_page_that_drives_then_goes_silent_trips_the_dead_man(server):
    hub = server.hub

    async def go():
        async with page_socket(server) as (ws, hello):
            await ws.send_str(json.dumps({"t": "drive", "vx": 0.1, "wz": 0}))
            sent = time.monotonic()
            got = []
            while time.monotonic() - sent < 1.0:  # the socket stays open, the page just stops sending
                try:
                    got.append((time.monotonic() - sent, hub.inbox.get(timeout=0.01)))
                except queue.Empty:
                    pass
            await ws.send_str(json.dumps({"t": "stop"}))
            await asyncio.sleep(0.5)
            return hello["client"], got

    client, got = run(go())
    silent = [(t, c) for t, (cid, c) in got if isinstance(c, cmd.Silent)]
    assert len(silent) == 1 and 0.45 <= silent[0][0] < 0.9 and silent[0][1].seconds == 0.5
    assert not any(isinstance(c, cmd.Silent) for _, c in inbox(hub))  # a stop is not silence
