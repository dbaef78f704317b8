"""What the vehicle's parts read and change while it runs: arming, the mode, the model's state
now and the last GPS fix.

``FakeVehicle`` makes one and hands it to the parts (``telemetry.py`` reads it, ``commands.py``
arms and sets the mode through it), so no part needs the vehicle itself.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.model import GpsFix, State, VehicleModel

_MAVUTIL_SPELLING = {
    "FLY_BY_WIRE_A": "FBWA",
    "FLY_BY_WIRE_B": "FBWB",
    "INITIALIZING": "INITIALISING",
    "LOITER_ALT_QLAND": "LOITERALTQLAND",
}
"""Where pymavlink's mavutil (and so MAVProxy and gpsnav) names a mode otherwise."""


def ardupilot_modes(mav_type: int) -> dict[int, str]:
    """custom_mode number → ArduPilot mode name, as mavutil's ``mode_mapping_bynumber`` gives
    them, from the ardupilotmega dialect's own enum: importing mavutil would add a sixth of a
    second to the vehicle's start-up (its MAVLink 1 dialect and ssl), which ``gpsnav sim``
    waits for."""
    enum = "PLANE_MODE" if mav_type == mav2.MAV_TYPE_FIXED_WING else "ROVER_MODE"  # rover, boat
    modes = {}
    for number, entry in mav2.enums[enum].items():
        if not entry.name.endswith("_ENUM_END"):
            name = entry.name.removeprefix(enum + "_")
            modes[number] = _MAVUTIL_SPELLING.get(name, name)
    return modes


class VehicleStatus:
    """Arming, the ArduPilot mode, the true state of ``model`` (built at most once per physics
    step) and the last fix the receiver drew.

    Mutable on purpose: a command arms or changes the mode, the physics step moves the model,
    the fix sender records the fix; each reader sees the change at once. The vehicle's lock
    guards it as it guards the rest.
    """

    def __init__(self, model: VehicleModel, modes: dict[int, str], armed: bool) -> None:
        self._model = model
        self.modes = modes
        """custom_mode number → ArduPilot mode name."""
        self.armed = armed
        self.custom_mode = 0
        """The ArduPilot mode's custom_mode number (a key of ``modes``)."""
        self.last_fix: GpsFix | None = None
        """The receiver's last fix (sent or not), None before the first."""
        self._state_now: State | None = model.state

    @property
    def state(self) -> State:
        """The model's true state now, built at most once per step."""
        if self._state_now is None:
            self._state_now = self._model.state
        return self._state_now

    def moved(self) -> None:
        """The model has stepped: the next ``state`` is built again (only if one is asked)."""
        self._state_now = None

    @property
    def mode_name(self) -> str:
        """The current ArduPilot mode's name."""
        return self.modes[self.custom_mode]
