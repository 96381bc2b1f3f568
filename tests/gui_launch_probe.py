"""Run inside a private network namespace by test_gui_launch: `botlab launch sim --gui`, then a socket client.

Prints one JSON line: what the socket saw, the drive echo, and how the launch ended.
"""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import sys
import tempfile
import time

import aiohttp

PORT = 8765
WANTED = {"hello", "map", "pose:slam", "pose:truth", "particles", "lidar", "explore", "slam", "rates"}


async def watch(result: dict) -> None:
    url = f"http://127.0.0.1:{PORT}/ws"
    deadline = time.monotonic() + 100
    async with aiohttp.ClientSession() as session:
        ws = None
        while ws is None and time.monotonic() < deadline:
            try:
                ws = await session.ws_connect(url)
            except aiohttp.ClientError:
                await asyncio.sleep(0.5)
        if ws is None:
            result["error"] = "the GUI never answered"
            return
        result["connected_after_s"] = round(time.monotonic() - result["t0"], 1)
        kinds: dict[str, int] = {}
        drove = False
        while time.monotonic() < deadline:
            msg = await ws.receive(timeout=10)
            if msg.type == aiohttp.WSMsgType.TEXT:
                frame = json.loads(msg.data)
                kind = frame["t"] + (":" + frame["role"] if frame["t"] == "pose" else "")
                if frame["t"] == "drive" and frame["source"] == "gui" and frame["vx"] > 0:
                    result["gui_drive_seen"] = frame["vx"]
            elif msg.type == aiohttp.WSMsgType.BINARY:
                n = int.from_bytes(msg.data[:4], "little")
                kind = json.loads(msg.data[4:4 + n])["t"]
            else:
                break
            kinds[kind] = kinds.get(kind, 0) + 1
            if not drove and kinds.get("pose:slam", 0) > 20 and kinds.get("map"):
                drove = True
                for _ in range(5):
                    await ws.send_str(json.dumps({"t": "drive", "vx": 0.15, "wz": 0.0}))
                    await asyncio.sleep(0.1)
                await ws.send_str(json.dumps({"t": "stop"}))
            if drove and "gui_drive_seen" in result and WANTED <= set(kinds):
                break
        result["kinds"] = kinds
        await ws.close()


def main() -> int:
    log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
    launch = subprocess.Popen([sys.executable, "-m", "botlab", "launch", "sim", "--gui", "--gui-port", str(PORT),
                               "--duration", "150"], stdout=log, stderr=subprocess.STDOUT)
    result: dict = {"t0": time.monotonic()}
    try:
        asyncio.run(watch(result))
    finally:
        launch.send_signal(signal.SIGTERM)
        try:
            result["launch_exit_code"] = launch.wait(10)
        except subprocess.TimeoutExpired:
            launch.kill()
            result["launch_exit_code"] = None
    log.seek(0)
    result["launch_log"] = log.read()[-3000:]
    del result["t0"]
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
