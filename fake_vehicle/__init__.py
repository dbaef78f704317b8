"""The bundled fake MAVLink vehicle: a kinematic model (model.py) behind an ArduPilot-like
endpoint (vehicle.py and the parts it puts together: see its docstring).

Independence rule. The vehicle stands in for the autopilot that gpsnav is tested against, so it
must not share gpsnav's logic: a test in which the two shared code paths would prove nothing.
It may import from gpsnav only these pure leaves, which load nothing else of gpsnav:

- ``gpsnav.guidance.geodesy`` — distances, bearings, destination points, angle wrapping;
- ``gpsnav.pwm.servo`` (and ``gpsnav.pwm.duty``, which it uses) — the µs ↔ deflection
  arithmetic of a servo channel, as ArduPilot's SERVOn_MIN/TRIM/MAX/REVERSED define it;
- ``gpsnav.pwm.frame`` — the duty-serial frame format, only to count the frames ``mcu.py``
  passes on (the firmware on the simulated chip decodes them and makes the pulse that steers).

It never imports the guidance law (``gpsnav.guidance.law``), the service (``gpsnav.service``),
the link (``gpsnav.link``), the CLI (``gpsnav.cli``) or the simulator driver (``gpsnav.sim``).
The package ``__init__`` files of gpsnav re-export nothing, so importing a leaf loads only the
leaf. tests/test_vehicle_independence.py imports the vehicle in a fresh interpreter and fails
if any forbidden module was loaded.
"""

import os

# Before any module of the vehicle imports pymavlink: MAVLink 2 framing, and ArduPilot's
# dialect as mavutil's first one (its default "all" costs ~80 ms of imports for nothing).
os.environ["MAVLINK20"] = "1"
os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")
