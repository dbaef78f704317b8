"""What the vehicle's parts read and change while it runs: arming, the mode, the model's state
now and the last GPS fix.

``FakeVehicle`` makes one and hands it to the parts (``telemetry.py`` reads it, ``commands.py``
arms and sets the mode through it), so no part needs the vehicle itself.
"""

from __future__ import annotations

from fake_vehicle.model import GpsFix, State, VehicleModel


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
