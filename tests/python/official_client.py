#!/usr/bin/env python3
"""Drive the endoctl Meca500 simulator with Mecademic's official Python client (mecademicpy 3.x).

Usage: official_client.py HOST:PORT

Connects in control mode (mecademicpy asks for the monitoring feed on the control port), activates
and homes, sets the velocity timeout, the monitoring interval and the real-time joint feed (2210),
streams MoveJointsVel for about one second, waits until the robot is idle, reads the joints back
(GetRtJointPos, GetJoints, the cyclic feed) and checks that they moved by about omega * t.
Deactivates and disconnects. Exits 0 only if every check agrees; the whole run is bounded by a
watchdog.
"""
import os
import sys
import threading
import time

import mecademicpy.robot as mdr
from mecademicpy.mx_robot_def import MxRobotStatusCode

WATCHDOG_S = 60.0
STREAM_S = 1.0
TICK_S = 0.01
VEL_TIMEOUT_S = 0.05
OMEGA = [10.0, 0.0, -5.0, 0.0, 0.0, -20.0]  # deg/s
# The robot keeps moving for at most one velocity timeout after the last command (then ramps to
# zero), and the client's sleep jitter adds a little: allow 0.15 s of motion either side.
SLACK_S = 0.15
ZERO_TOL_DEG = 1e-6

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def watchdog():
    print(f"FAIL watchdog: the test did not finish within {WATCHDOG_S} s", flush=True)
    os._exit(3)


def main():
    if len(sys.argv) != 2:
        print("usage: official_client.py HOST:PORT", file=sys.stderr)
        return 2
    address = sys.argv[1]
    timer = threading.Timer(WATCHDOG_S, watchdog)
    timer.daemon = True
    timer.start()

    robot = mdr.Robot()
    robot.Connect(address=address, enable_synchronous_mode=False, timeout=5.0)
    check(robot.IsConnected(), "Connect")
    info = robot.GetRobotInfo()
    check(str(info.version).startswith("9.3"), f"firmware version from the welcome ({info.version})")

    robot.ActivateAndHome()
    robot.WaitActivated(timeout=5.0)
    robot.WaitHomed(timeout=5.0)
    status = robot.GetStatusRobot(synchronous_update=True, timeout=5.0)
    check(status.activation_state and status.homing_state and not status.error_status,
          f"activated and homed without error ({status})")

    robot.SetVelTimeout(VEL_TIMEOUT_S)
    robot.SetMonitoringInterval(0.01)
    robot.SetRealTimeMonitoring(MxRobotStatusCode.MX_ST_RT_JOINT_POS)
    robot.WaitIdle(timeout=5.0)

    q0 = robot.GetRtJointPos(include_timestamp=True, synchronous_update=True, timeout=5.0)
    check(len(q0.data) == 6, "GetRtJointPos returns six joints")

    # Stream one MoveJointsVel per tick for about STREAM_S.
    start = time.monotonic()
    ticks = 0
    while time.monotonic() - start < STREAM_S and ticks < 10 * int(STREAM_S / TICK_S):
        robot.MoveJointsVel(*OMEGA)
        ticks += 1
        time.sleep(TICK_S)
    streamed = time.monotonic() - start

    # The cyclic 2210 feed (enabled above) must update without a synchronous request.
    feed_mid = robot.GetRtJointPos(include_timestamp=True, synchronous_update=False)
    check(feed_mid.timestamp > q0.timestamp, "the cyclic 2210 feed advanced while streaming")

    robot.WaitIdle(timeout=5.0)
    q1 = robot.GetRtJointPos(include_timestamp=True, synchronous_update=True, timeout=5.0)
    target = robot.GetJoints(synchronous_update=True, timeout=5.0)
    check(q1.timestamp > q0.timestamp, f"timestamps advance ({q0.timestamp} -> {q1.timestamp} us)")

    for i, w in enumerate(OMEGA):
        moved = q1.data[i] - q0.data[i]
        if w == 0.0:
            check(abs(moved) <= ZERO_TOL_DEG, f"joint {i + 1} did not move ({moved:.6f} deg)")
        else:
            lo = abs(w) * max(streamed - SLACK_S, 0.0)
            hi = abs(w) * (streamed + SLACK_S)
            check((moved > 0) == (w > 0) and lo <= abs(moved) <= hi,
                  f"joint {i + 1} moved {moved:.4f} deg, expected {w * streamed:.4f} "
                  f"(|d| in [{lo:.4f}, {hi:.4f}])")
        check(abs(target[i] - q1.data[i]) < 1e-3,
              f"joint {i + 1}: GetJoints {target[i]:.4f} agrees with GetRtJointPos {q1.data[i]:.4f}")

    # Stopped: two reads one velocity timeout apart agree.
    time.sleep(2 * VEL_TIMEOUT_S)
    q2 = robot.GetRtJointPos(synchronous_update=True, timeout=5.0)
    check(all(abs(a - b) <= ZERO_TOL_DEG for a, b in zip(q1.data, q2)),
          "the robot stays still after the velocity timeout")

    # One control client at a time: a second official client is refused ([3001]).
    second = mdr.Robot()
    try:
        second.Connect(address=address, timeout=2.0)
        check(False, "a second control client is refused")
        second.Disconnect()
    except Exception as e:  # mecademicpy raises CommunicationError (wrapped in DisconnectError)
        chain, cur = [], e
        while cur is not None and len(chain) < 10:
            chain.append(f"{type(cur).__name__}: {cur}")
            cur = cur.__cause__ or cur.__context__
        text = " <- ".join(chain)
        check("3001" in text or "another user" in text.lower(),
              f"a second control client is refused ({text})")
    check(robot.IsConnected(), "the first client stays connected")

    pose = robot.GetRtTargetCartPos(synchronous_update=True, timeout=5.0)
    check(len(pose) == 6 and all(abs(v) < 1000 for v in pose), f"GetRtTargetCartPos {pose}")

    robot.DeactivateRobot()
    robot.WaitDeactivated(timeout=5.0)
    status = robot.GetStatusRobot(synchronous_update=True, timeout=5.0)
    check(not status.activation_state, "deactivated")
    robot.Disconnect()
    check(not robot.IsConnected(), "Disconnect")

    timer.cancel()
    if failures:
        print(f"{len(failures)} check(s) failed", flush=True)
        return 1
    print("all checks passed", flush=True)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as e:  # any client exception is a disagreement with the simulator
        print(f"FAIL exception: {type(e).__name__}: {e}", flush=True)
        sys.exit(1)
