"""What the GUI's browser tests and `botlab bench gui` share: the demo stack with the GUI in a thread, and Chromium.

StackThread runs the demo's nodes (simulator, bridge, SLAM, explorer, controller) plus
the GUI node on memq://, paced to the wall clock, and records every drive command
with the wall time it was published. `chromium_context` opens Debian's Chromium
(never a downloaded browser) headless through Playwright, with a fresh profile.
"""

from __future__ import annotations

import shutil
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from botlab.demo.run import DemoParams, build_stack
from botlab.gui.params import GuiParams
from botlab.gui.session import GuiSession, Pacer
from botlab.msgs import registry
from botlab.runtime.inprocess import InProcessRuntime

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]


def chromium_path() -> str | None:
    """Debian's Chromium, if installed (`make test` installs it when it can)."""
    return CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")


@contextmanager
def chromium_context(user_data_dir: Path, width: int = 1280, height: int = 800):
    """A Playwright browser context on Debian's Chromium, headless, in a fresh user-data-dir."""
    from playwright.sync_api import sync_playwright

    path = chromium_path()
    if path is None:
        from botlab.errors import BotlabError

        raise BotlabError("Chromium is not installed: apt-get install chromium (or `make test` as root)")
    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(user_data_dir), executable_path=path, headless=True, args=CHROMIUM_ARGS,
            viewport={"width": width, "height": height},
            bypass_csp=True)  # Playwright's polling predicates are evaluated strings, which the page's CSP forbids
        try:
            yield context
        finally:
            context.close()


@dataclass
class DriveRecord:
    wall: float  # time.monotonic() when it was published
    epoch_ms: float  # the same moment on the wall clock (ms), to compare with the page's Date.now()
    utime: int
    vx: float
    wz: float


class StackThread:
    """The demo stack + GUI on memq in a background thread, at `speed` times real time."""

    def __init__(self, demo_params=None, gui_params=None, speed: float = 1.0, step_s: float = 0.01,
                 particles_published: int | None = None):

        self.demo_params = demo_params or DemoParams()
        self.gui_params = gui_params or GuiParams(port=0)
        self.speed = speed
        self.step_us = int(step_s * 1e6)
        self.particles_published = particles_published  # SLAM_PARTICLES size (None: SLAM's default sub-sample)
        self.drives: list[DriveRecord] = []
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self.lock = threading.Lock()  # held while the stack steps: read node state under it
        self.node_cpu_s = 0.0  # CPU seconds the GUI node's handlers took (bench)

    def start(self) -> str:
        self._thread = threading.Thread(target=self._run, name="botlab-stack", daemon=True)
        self._thread.start()
        if not self._ready.wait(120):
            raise RuntimeError("the stack did not start")
        if self.error is not None:
            raise self.error
        return self.url

    def _build(self):
        rt = InProcessRuntime()
        self.rt = rt
        (self.world, self.sim, self.slam, self.explorer, self.controller,
         self.monitor) = build_stack(rt, self.demo_params)
        if self.particles_published is not None:
            import dataclasses

            self.slam.node_params = dataclasses.replace(self.slam.node_params,
                                                        particles_published=self.particles_published)
        self.session = GuiSession(self.gui_params)
        self.gui = self.session.attach(rt)
        self.url = self.session.start()

        drive_channel = self.session.profile.drive_command

        def record(channel, data):
            msg = registry.decode(data)
            self.drives.append(DriveRecord(time.monotonic(), time.time() * 1000.0, int(msg.utime), float(msg.vx),
                                           float(msg.wz)))

        rt.lc.subscribe(drive_channel, record)

    def _run(self) -> None:
        try:
            self._build()
        except BaseException as exc:
            self.error = exc
            self._ready.set()
            return
        self._ready.set()
        pacer = Pacer(self.speed)
        rt = self.rt
        try:
            while not self._stop.is_set():
                with self.lock:
                    rt.advance_to(rt.utime + self.step_us)
                pacer.wait(rt.utime)
        except BaseException as exc:
            self.error = exc
        finally:
            rt.shutdown()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        session = getattr(self, "session", None)
        if session is not None:
            session.stop()

    def true_pose(self) -> tuple[float, float, float]:
        with self.lock:
            pose = self.sim.physics.true_pose
        return float(pose[0]), float(pose[1]), float(pose[2])
