"""The pilot's part for a flight on the mock autopilot: arm and switch to
AUTO (ArduPilot Copter custom mode 3; PX4 AUTO.MISSION), asking again until
the heartbeat shows both. On a real vehicle the pilot does this in the
ground station.

    python tools/mock_pilot.py udpout:127.0.0.1:14551 [--px4]
"""

from __future__ import annotations

import argparse
import sys
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("url", help="udpout:HOST:PORT of a link the vehicle serves")
    ap.add_argument("--px4", action="store_true", help="the vehicle is PX4")
    ap.add_argument("--timeout", type=float, default=20.0)
    a = ap.parse_args()
    m = mavutil.mavlink_connection(a.url, source_system=254, source_component=190)
    deadline = time.monotonic() + a.timeout
    while time.monotonic() < deadline:
        m.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
        if hb is None or hb.type == mavlink.MAV_TYPE_GCS:
            continue
        armed = bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        auto = hb.custom_mode == ((4 << 16) | (4 << 24) if a.px4 else 3)
        if armed and auto:
            print("armed, mission started")
            return 0
        if not armed:
            m.mav.command_long_send(hb.get_srcSystem(), 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        if not auto:
            if a.px4:
                m.mav.command_long_send(hb.get_srcSystem(), 1, 176, 0, 1, 4, 4, 0, 0, 0, 0)
            else:
                m.mav.set_mode_send(hb.get_srcSystem(), 1, 3)
    print("no armed AUTO heartbeat within the timeout", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
