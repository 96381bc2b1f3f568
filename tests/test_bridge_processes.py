"""`botlab sim` and `botlab bridge` as two real processes over a pty, driven by a third over LCM.

Everything runs inside a private network namespace (unshare -rn) with multicast routed
on its loopback, so the test's LCM traffic cannot leak or collide with other tests.
"""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import run_in_netns

REPO = Path(__file__).resolve().parents[1]

DRIVER = textwrap.dedent('''
    import json, sys, time, lcm
    from botlab.msgs import registry
    from botlab.msgs.mbot_lcm_msgs import twist2D_t
    lc = lcm.LCM(sys.argv[1])
    got = {"MBOT_ODOMETRY": [], "TRUE_POSE": [], "MBOT_MOTOR_PWM": []}
    for ch in got:
        lc.subscribe(ch, lambda c, d: got[c].append((time.time(), registry.decode(d))))
    deadline = time.time() + 40
    while not got["MBOT_ODOMETRY"] and time.time() < deadline:  # until the bridge is up
        lc.handle_timeout(50)
    cmd = twist2D_t(); cmd.vx = 0.2
    t_end = time.time() + 3.0
    while time.time() < t_end:  # 20 Hz drive command for 3 s
        cmd.utime = int(time.time() * 1e6)
        lc.publish("MBOT_VEL_CMD", cmd.encode())
        stop = time.time() + 0.05
        while time.time() < stop:
            lc.handle_timeout(10)
    t_last_cmd = time.time()
    while time.time() < t_last_cmd + 2.5:  # then silence: the watchdog must stop the robot
        lc.handle_timeout(20)
    def at(ch, t):
        rows = [m for (w, m) in got[ch] if w <= t]
        return rows[-1] if rows else None
    o_end, p_end = got["MBOT_ODOMETRY"][-1][1], got["TRUE_POSE"][-1][1]
    p_mid = at("TRUE_POSE", t_last_cmd + 1.5)
    pwm_after = [m.pwm[:2] for (w, m) in got["MBOT_MOTOR_PWM"] if w > t_last_cmd + 0.7]
    pwm_during = [m.pwm[:2] for (w, m) in got["MBOT_MOTOR_PWM"] if w < t_last_cmd]
    print(json.dumps({"odo": [o_end.x, o_end.y, o_end.theta], "true": [p_end.x, p_end.y, p_end.theta],
                      "true_mid": [p_mid.x, p_mid.y], "n_odo": len(got["MBOT_ODOMETRY"]),
                      "max_pwm_during": max(max(abs(a), abs(b)) for a, b in pwm_during),
                      "max_pwm_after": max((max(abs(a), abs(b)) for a, b in pwm_after), default=None)}))
''')

# Inside the namespace (multicast on its loopback, set up by conftest.run_in_netns): the
# simulator on a pty, then the bridge on that pty; $1 python, $2 driver script, $3 output folder.
START = r'''
set -e
URL='udpm://239.255.76.67:7667?ttl=0'
PY="$1"; DRIVER="$2"; OUT="$3"
$PY -m botlab sim --world {world} --no-lidar --speed 1 --lcm-url "$URL" --status 0 > "$OUT/sim.out" 2> "$OUT/sim.err" &
SIM=$!
for i in $(seq 100); do grep -q '^pty: ' "$OUT/sim.out" 2>/dev/null && break; sleep 0.1; done
PTY=$(sed -n 's/^pty: //p' "$OUT/sim.out")
$PY -m botlab bridge --port "$PTY" --lcm-url "$URL" --status 0 2> "$OUT/bridge.err" &
BRIDGE=$!
'''

SCRIPT = START.format(world="empty") + r'''
$PY "$DRIVER" "$URL" > "$OUT/driver.out" 2> "$OUT/driver.err" || true
kill -INT $BRIDGE; wait $BRIDGE; echo "bridge exit $?" >> "$OUT/rc"
kill -INT $SIM; wait $SIM; echo "sim exit $?" >> "$OUT/rc"
'''


@pytest.mark.slow
@pytest.mark.netns
def test_bridge_and_sim_as_processes_over_a_pty_driven_over_lcm(tmp_path):
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    r = run_in_netns(["bash", "-c", SCRIPT, "bash", sys.executable, str(driver), str(tmp_path)],
                     timeout=120, cwd=REPO)
    logs = {p.name: p.read_text() for p in tmp_path.iterdir() if p.suffix in (".out", ".err") or p.name == "rc"}
    assert r.returncode == 0, (r.stderr, logs)
    assert "bridge exit 0" in logs.get("rc", ""), logs
    assert "motors zeroed" in logs["bridge.err"], logs
    result = json.loads(logs["driver.out"])
    print(result)
    odo, true = result["odo"], result["true"]
    # 3 s at 0.2 m/s (less the low-pass ramp, plus up to 0.5 s until the watchdog), then stopped.
    assert 0.35 < true[0] < 0.85, result
    assert abs(odo[0] - true[0]) / true[0] < 0.03, result
    assert abs(odo[1] - true[1]) < 0.02, result
    assert result["max_pwm_during"] > 0.2
    assert result["max_pwm_after"] == 0.0, result  # watchdog: zero duty 0.7 s after the last command
    assert abs(true[0] - result["true_mid"][0]) < 0.01, result  # and the robot is standing still


CTRL_C_DRIVER = textwrap.dedent('''
    import sys, time, lcm
    from botlab.msgs.mbot_lcm_msgs import twist2D_t
    lc = lcm.LCM(sys.argv[1])
    seen = []
    lc.subscribe("MBOT_ODOMETRY", lambda c, d: seen.append(1))
    deadline = time.time() + 40
    while not seen and time.time() < deadline:
        lc.handle_timeout(50)
    cmd = twist2D_t(); cmd.vx = 0.25
    t0 = time.time()
    while time.time() < t0 + 8.0:  # keeps commanding: only the bridge's exit can stop the motors
        lc.publish("MBOT_VEL_CMD", cmd.encode())
        if time.time() > t0 + 1.5:
            open(sys.argv[2], "w").close()  # tell the script the robot is driving
        time.sleep(0.05)
''')

CTRL_C_SCRIPT = START.format(world="arena") + r'''
$PY "$DRIVER" "$URL" "$OUT/driving" > "$OUT/driver.out" 2> "$OUT/driver.err" &
DRV=$!
for i in $(seq 400); do [ -e "$OUT/driving" ] && break; sleep 0.1; done
kill -INT $BRIDGE; wait $BRIDGE; echo "bridge exit $?" >> "$OUT/rc"
# at once: the board's own watchdog (1 s without timesync) cannot have fired yet
kill -INT $SIM; wait $SIM; echo "sim exit $?" >> "$OUT/rc"
kill $DRV 2>/dev/null || true
'''


@pytest.mark.slow
@pytest.mark.netns
def test_ctrl_c_on_the_bridge_stops_the_motors_at_once(tmp_path):
    """The driver never stops commanding; SIGINT on the bridge must leave the board at zero duty."""
    driver = tmp_path / "driver.py"
    driver.write_text(CTRL_C_DRIVER)
    r = run_in_netns(["bash", "-c", CTRL_C_SCRIPT, "bash", sys.executable, str(driver), str(tmp_path)],
                     timeout=120, cwd=REPO)
    logs = {p.name: p.read_text() for p in tmp_path.iterdir() if p.suffix in (".out", ".err") or p.name == "rc"}
    assert r.returncode == 0, (r.stderr, logs)
    assert "bridge exit 0" in logs["rc"] and "sim exit 0" in logs["rc"], logs
    assert "motors zeroed" in logs["bridge.err"], logs
    final = logs["sim.err"].strip().splitlines()[-1]  # the simulator's last status line
    print(final)
    assert "duty=(+0.00, +0.00)" in final, final
    assert "pose=(+0.00" not in final, final  # and it had been driving
