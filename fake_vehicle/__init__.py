"""The bundled fake MAVLink vehicle: a kinematic model (model.py) behind an ArduPilot-like
endpoint (vehicle.py). It never imports the navigator: tests that shared code paths with it
would prove nothing.
"""
