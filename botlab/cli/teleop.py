"""Drive the robot and its lift from the keyboard (raw keys; the robot stops when the keys stop).

  botlab teleop                          on $LCM_DEFAULT_URL (or the robot's multicast URL)
  botlab teleop --speed 0.4 --lcm-url udpm://239.255.76.67:7667?ttl=1

Keys: w/s or arrows: drive; a/d: turn; space: stop; r/f: lift up/down 5 mm; 1-4: lift to
the floor, carry height, one and two cubes up; h: home the lift; +/-: speed; q or Ctrl-C:
quit. Publishes MBOT_VEL_CMD (at --rate while a key is held, zero when it stops: the
dead-man), MBOT_LIFT_CMD and MBOT_LIFT_HOME; reads MBOT_LIFT_STATE for the lift height.
Needs a terminal (a pty works: it is how the tests drive it).
"""

from __future__ import annotations

import argparse
import sys
import time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--lcm-url", "--url", dest="url", default=None,
                        help="LCM URL (default: $LCM_DEFAULT_URL or the robot's multicast URL)")
    parser.add_argument("--profile", default="F24", help="channel profile: F24 (default) or W20")
    parser.add_argument("--config", default=None, help="TOML file with a [teleop] table")
    parser.add_argument("--speed", type=float, default=None, help="forward speed, m/s (default 0.25)")
    parser.add_argument("--turn-rate", type=float, default=None, help="turn rate, rad/s (default 1.5)")
    parser.add_argument("--rate", type=float, default=20.0, help="drive commands per second while driving")


def run(args: argparse.Namespace) -> int:
    import lcm

    from botlab.channels import get_profile
    from botlab.config import load_section, override
    from botlab.errors import BotlabError
    from botlab.msgs import registry
    from botlab.runtime.process import lcm_url
    from botlab.teleop import HELP, KeyTeleop, RawTerminal, TeleopParams
    from botlab.wire.generations import generation
    from firmware_bridge.lift_messages import lift_command, lift_home_request

    params = override(load_section(TeleopParams, args.config, "teleop"), speed=args.speed, turn_rate=args.turn_rate)
    if not (0 < params.speed <= params.max_speed and params.turn_rate > 0 and args.rate > 0):
        raise BotlabError(f"speed must be in (0, {params.max_speed}] m/s, turn rate and --rate positive")
    profile = get_profile(args.profile)
    url = lcm_url(args.url)
    try:
        lc = lcm.LCM(url)
    except Exception as exc:  # noqa: BLE001 - lcm raises a bare RuntimeError / IOError on a bad URL
        raise BotlabError(f"cannot open LCM at {url!r}: {exc}") from None
    teleop = KeyTeleop(params)

    def on_lift(_channel, data) -> None:
        try:
            msg = registry.decode(data)
        except ValueError:
            return
        if msg is not None and hasattr(msg, "height"):
            teleop.lift_height = float(msg.height)

    lc.subscribe(profile.lift_state, on_lift)

    def utime() -> int:
        return time.time_ns() // 1000

    gen = generation(profile)

    def send_drive(vx: float, wz: float) -> None:
        msg = gen.drive_command(utime(), vx, wz)
        lc.publish(profile.drive_command, msg.encode())

    fd = sys.stdin.fileno()
    if not sys.stdin.isatty():
        raise BotlabError("botlab teleop needs a terminal for raw keys (run it in a terminal or over ssh -t)")
    period = 1.0 / args.rate
    out = sys.stdout
    with RawTerminal(fd) as term:
        out.write(HELP.replace("\n", "\r\n") + "\r\n")
        out.flush()
        last_sent, was_active, lift_sent = 0.0, False, None
        try:
            while not teleop.quit:
                keys = term.keys(0.02)
                now = time.monotonic()
                if keys is None:
                    break  # end of input: stop
                for key in keys:
                    teleop.press(key, now)
                lc.handle_timeout(0)
                cmd = teleop.drive(now)
                if teleop.active and now - last_sent >= period:
                    send_drive(cmd.vx, cmd.wz)
                    last_sent = now
                elif was_active and not teleop.active:
                    for _ in range(3):
                        send_drive(0.0, 0.0)
                was_active = teleop.active
                if teleop.home_requested:
                    lc.publish(profile.lift_home, lift_home_request(utime()).encode())
                    teleop.home_requested = False
                    lift_sent = None
                if teleop.lift_target is not None and teleop.lift_target != lift_sent:
                    lc.publish(profile.lift_command, lift_command(utime(), teleop.lift_target).encode())
                    lift_sent = teleop.lift_target
                    out.write(f"lift -> {teleop.lift_target * 1000:.0f} mm\r\n")
                    out.flush()
        finally:
            for _ in range(3):
                send_drive(0.0, 0.0)
    print(f"botlab teleop: stopped ({teleop.stopped_by_deadman} dead-man stops)", file=sys.stderr)
    return 0
