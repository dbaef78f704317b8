"""The link between the two halves: MAVLink connections, NMEA sources, mission files.

Owns every socket, serial port and file handle; turns bytes into typed messages and back.
Knows nothing of waypoints beyond reading them from files.
"""
