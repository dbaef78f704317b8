"""The link between the two halves: MAVLink connections, NMEA sources, mission files.

Owns every socket, serial port and file handle; turns bytes into typed messages and back.
Knows nothing of waypoints beyond reading them from files.
"""

import os

# Before any module of the link imports pymavlink: MAVLink 2 framing (signing, RC channels
# 9-18), and ArduPilot's dialect as mavutil's first one (its own default, "all", imports
# both versions of the "all" dialect, ~80 ms, only to be replaced by set_dialect at once).
os.environ["MAVLINK20"] = "1"
os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")
