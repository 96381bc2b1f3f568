"""Watch the LCM channels: lcm-spy with botlab's Java types, or a terminal view (--tui).

`botlab spy` starts the lcm wheel's lcm-spy with a jar of botlab's types on its class path, so
every botlab channel decodes there (the jar is built with lcm-gen, javac and the wheel's lcm.jar
on first use, and again whenever lcmtypes/ changes). It needs a JDK; without one, `--tui` shows
channels, types, counts, rates and the last message decoded in the terminal.

examples:
  botlab spy                                    (lcm-spy, botlab's types)
  botlab spy --tui                              (no Java needed)
  botlab spy --build --jar build/botlab_lcmtypes.jar
  botlab spy --check logs/demo.log              (headless: what lcm-spy's type database decodes in a log)
"""

from __future__ import annotations

import argparse
import os
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tui", action="store_true", help="a terminal view instead of lcm-spy (no Java needed)")
    parser.add_argument("--build", action="store_true", help="build the jar of botlab's Java types and exit")
    parser.add_argument("--jar", default=None, help="the jar to build or use (default: the user cache, by types hash)")
    parser.add_argument("--check", metavar="LOG", default=None,
                        help="decode every event of LOG with lcm-spy's own type database, headless; print per channel")
    parser.add_argument("--lcm-url", default=None, help="LCM URL (default $LCM_DEFAULT_URL or the one-host multicast URL)")
    parser.add_argument("--duration", type=float, default=None, help="--tui: stop after this many seconds")
    parser.add_argument("--refresh", type=float, default=4.0, help="--tui: redraws per second (default 4)")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from botlab.errors import BotlabError

    if args.tui:
        return _tui(args)
    from botlab.msgs import java

    jar = Path(args.jar) if args.jar else None
    if args.build:
        path = java.build_jar(jar)
        print(f"built {path} ({len(java.sources())} LCM types)")
        return 0
    if args.check:
        return _check(args.check, java.ensure_jar(jar))
    if java.java_tools() is None:
        raise BotlabError("lcm-spy needs Java (java and javac on PATH; apt-get install default-jdk); "
                          "`botlab spy --tui` needs none")
    jar = java.ensure_jar(jar)
    import shutil
    import sysconfig

    spy = shutil.which("lcm-spy", path=sysconfig.get_path("scripts")) or shutil.which("lcm-spy")
    if spy is None:
        raise BotlabError("lcm-spy not found: install the lcm wheel (pip install lcm)")
    from botlab.runtime.process import lcm_url

    env = dict(os.environ)
    env["CLASSPATH"] = os.pathsep.join(p for p in (str(jar), env.get("CLASSPATH", "")) if p)
    print(f"botlab spy: lcm-spy with {jar}", file=sys.stderr, flush=True)
    os.execve(spy, [spy, f"--lcm-url={lcm_url(args.lcm_url)}"], env)
    return 0  # not reached


def _check(log: str, jar) -> int:
    from botlab.errors import BotlabError
    from botlab.msgs import java, registry

    result = java.spy_decodes(log, jar)
    bad = 0
    print(f"{'channel':24s} {'events':>7s} {'decoded':>7s}  class (lcm-spy's type database, {jar.name})")
    for channel, (events, decoded, cls) in result.items():
        internal = channel in registry.LCM_INTERNAL_CHANNELS
        if decoded < events and not internal:
            bad += 1
        print(f"{channel:24s} {events:7d} {decoded:7d}  {cls}{'  (LCM-internal)' if internal else ''}")
    if bad:
        raise BotlabError(f"{bad} channel(s) of {log} do not fully decode in lcm-spy")
    return 0


def _tui(args: argparse.Namespace) -> int:
    import time

    import lcm
    from rich.console import Console
    from rich.live import Live

    from botlab.errors import BotlabError
    from botlab.runtime.process import lcm_url
    from botlab.spy.monitor import ChannelMonitor, render

    if args.refresh <= 0:
        raise BotlabError("--refresh must be positive")
    url = lcm_url(args.lcm_url)
    try:
        lc = lcm.LCM(url)
    except Exception as exc:  # lcm raises a bare RuntimeError on a bad URL / no multicast route
        raise BotlabError(f"cannot open LCM at {url}: {exc}") from None
    monitor = ChannelMonitor()
    lc.subscribe(".*", lambda channel, data: monitor.add(channel, data, time.monotonic()))
    console = Console()
    t_end = None if args.duration is None else time.monotonic() + args.duration
    title = f"botlab spy — {url} (Ctrl-C quits)"
    try:
        with Live(render([], title), console=console, refresh_per_second=args.refresh, transient=False) as live:
            next_draw = 0.0
            while t_end is None or time.monotonic() < t_end:
                lc.handle_timeout(50)
                now = time.monotonic()
                if now >= next_draw:
                    live.update(render(monitor.rows(now), title))
                    next_draw = now + 1.0 / args.refresh
    except KeyboardInterrupt:
        pass
    return 0
