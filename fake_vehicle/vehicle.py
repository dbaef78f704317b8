"""The fake vehicle's MAVLink endpoint: a small ArduPilot in MANUAL mode around ``model.py``.

Any MAVLink client (gpsnav, MAVSDK, MAVProxy, QGroundControl) sees system ``sysid`` (1),
component 1, autopilot ARDUPILOTMEGA, type from the profile, MANUAL mode. MAVLink 2 over
every output (``links.py``); one encoder, so each message is packed once and written to
every output. The steering servo (and the throttle) can be overridden with
RC_CHANNELS_OVERRIDE as on ArduPilot (SPEC §3).

``FakeVehicle`` puts together parts of one job each:

=================  ==========================================================================
file               job
=================  ==========================================================================
``config.py``      VehicleConfig (every tunable, unit and default), Snapshot
``status.py``      what the parts share while running: arming, mode, model state, last fix
``scheduling.py``  simulation time, stream schedule, pacing and the lock-step rule
``wire.py``        the MAVLink encoder (sequence, signing), per-step datagrams, parsers, and
                   ArduPilot's routing (a client's broadcasts forwarded to the others)
``faults.py``      FaultSpec, ``--fault`` syntax, active/scheduled faults, seeded link faults
``parameters.py``  the parameter table, its range checks and the PARAM_* messages
``rc.py``          pilot sticks, RC_CHANNELS_OVERRIDE and RC_OVERRIDE_TIME, RCn → SERVOn
``telemetry.py``   the streams, the GPS fix (GPS_RAW_INT, NMEA), one-shot messages
``commands.py``    COMMAND_LONG/INT, SET_MODE, REQUEST_DATA_STREAM
``missions.py``    the mission store: upload, download, the current item (MISSION_CURRENT)
``model.py``       the physics and the GPS receiver model
``links.py``       the byte transports (UDP, TCP, pty)
``mcu.py``         the firmware on a simulated chip (duty-serial input instead of overrides)
=================  ==========================================================================

Each part is given what it uses (the wire, the clock, the streams, the status, …), never the
vehicle, so none imports this module. Time, speed-up and the lock-step rule:
``scheduling.py``. Faults: ``faults.py``.
"""

from __future__ import annotations

import contextlib
import math
import os
import select
import signal
import socket
import struct
import threading
from collections.abc import Callable
from datetime import datetime, timezone
from typing import Any

os.environ["MAVLINK20"] = "1"

from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from fake_vehicle.airspeed import AIRSPEED_MODES, AirspeedStick  # noqa: E402
from fake_vehicle.commands import DATA_STREAM_GROUPS, Commands  # noqa: E402
from fake_vehicle.config import (  # noqa: E402
    DEFAULT_HOME,
    DEFAULT_RATES_HZ,
    Snapshot,
    VehicleConfig,
)
from fake_vehicle.faults import FAULT_CODES, Faults, FaultSpec, parse_fault  # noqa: E402
from fake_vehicle.gcs import GroundStations  # noqa: E402
from fake_vehicle.links import Endpoint, Peer, has_reader, open_endpoint  # noqa: E402
from fake_vehicle.mcu import FRAME_S as MCU_FRAME_S  # noqa: E402
from fake_vehicle.mcu import McuUnavailable, PtyServoController  # noqa: E402
from fake_vehicle.missions import MissionStore, load_waypoints  # noqa: E402
from fake_vehicle.model import PROFILES, GpsFix, State, VehicleModel  # noqa: E402
from fake_vehicle.parameters import (  # noqa: E402
    PILOT_START_US,
    ParamTable,
    initial_params,
    mode_slot,
)
from fake_vehicle.rc import (  # noqa: E402
    NUM_PARAM_CHANNELS,
    NUM_RC,
    NUM_SERVO,
    RC_STEERED_MODES,
    RcMixer,
)
from fake_vehicle.scheduling import (  # noqa: E402
    LOCKSTEP_DEFAULT_SPEEDUP,
    Pacer,
    SimClock,
    Streams,
)
from fake_vehicle.status import VehicleStatus, ardupilot_modes  # noqa: E402
from fake_vehicle.telemetry import CAPABILITIES, FLIGHT_SW_VERSION, Telemetry  # noqa: E402
from fake_vehicle.wire import MavlinkWire  # noqa: E402

__all__ = [
    "CAPABILITIES",
    "DATA_STREAM_GROUPS",
    "DEFAULT_HOME",
    "DEFAULT_RATES_HZ",
    "FAULT_CODES",
    "FLIGHT_SW_VERSION",
    "LOCKSTEP_DEFAULT_SPEEDUP",
    "NUM_PARAM_CHANNELS",
    "NUM_RC",
    "NUM_SERVO",
    "RC_STEERED_MODES",
    "FakeVehicle",
    "FaultSpec",
    "Snapshot",
    "VehicleConfig",
    "parse_fault",
]

_SIGNED_ONLY = frozenset(
    {
        mav2.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE,
        mav2.MAVLINK_MSG_ID_PARAM_SET,
        mav2.MAVLINK_MSG_ID_COMMAND_LONG,
        mav2.MAVLINK_MSG_ID_COMMAND_INT,
        mav2.MAVLINK_MSG_ID_SET_MODE,
    }
)
"""With a signing key, only signed messages of these may change the vehicle."""

_COUNTERS = (
    "messages_sent",
    "bytes_sent",
    "packets_dropped",
    "packets_corrupted",
    "messages_received",
    "messages_forwarded",
    "bad_packets_received",
    "rc_in_bad",
    "received_while_silent",
    "overrides_accepted",
    "overrides_ignored",
    "fixes_sent",
    "fixes_answered",
    "lockstep_timeouts",
    "boots",
)


class FakeVehicle:
    """The vehicle: ``start()`` in a thread or ``run()`` blocking; controls are thread-safe."""

    def __init__(self, config: VehicleConfig | None = None) -> None:
        cfg = self.config = config or VehicleConfig()
        self.profile = PROFILES[cfg.profile]
        self.modes = ardupilot_modes(self.profile.mav_type)
        """custom_mode number → ArduPilot mode name."""
        self._mode_numbers = {name: num for num, name in self.modes.items()}
        if cfg.mode.upper() not in self._mode_numbers:
            raise ValueError(f"unknown mode {cfg.mode!r} for {cfg.profile}")
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        self._rc_in: socket.socket | None = None
        if cfg.rc_in_port is not None:  # the pilot's transmitter, as SITL's RC input socket
            self._rc_in = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._rc_in.bind(("127.0.0.1", cfg.rc_in_port))
            self._rc_in.setblocking(False)
        self.rc_in_port = self._rc_in.getsockname()[1] if self._rc_in is not None else None
        """The bound UDP port of the pilot's RC input (None without one)."""
        self.counters: dict[str, int] = dict.fromkeys(_COUNTERS, 0)
        self.model = VehicleModel(
            self.profile,
            cfg.home_lat_deg,
            cfg.home_lon_deg,
            cfg.home_alt_m,
            cfg.home_heading_deg,
            seed=cfg.seed,
            wind=cfg.wind,
            gps=cfg.gps,
        )
        status = self.status = VehicleStatus(self.model, self.modes, cfg.armed)
        """Arming, mode, the model's state now and the last fix: what the parts share."""
        self.utc0 = cfg.utc_start or datetime.now(timezone.utc)
        """UTC at simulation time 0."""
        # the parts (the module docstring's table); set_up by _boot(): arming, mode, streams
        self.clock = SimClock(cfg.physics_dt_s)
        self.streams = Streams(self.clock)
        speedup = cfg.speedup or (LOCKSTEP_DEFAULT_SPEEDUP if cfg.lockstep else 1.0)
        self.pacer = Pacer(
            self.clock, self.streams, speedup, cfg.lockstep, cfg.lockstep_timeout_s, self.counters
        )
        self.rc = RcMixer(
            self.profile, cfg.profile == "plane", self._outputs_live, lambda: status.mode_name
        )
        self.airspeed = AirspeedStick() if cfg.profile == "plane" else None
        """A plane's throttle stick as its airspeed demand in FBWB / CRUISE (airspeed.py)."""
        self.faults = Faults(cfg.faults, cfg.seed, self.counters, self.rc.invalidate, self._boot)
        self.wire = MavlinkWire(cfg.sysid, cfg.compid, cfg.signing_key, self.faults, self.counters)
        self.params = ParamTable(initial_params(cfg, self.profile), self.wire, self._apply_params)
        self._apply_params()
        self.gcs = GroundStations(
            cfg.profile == "plane", self.params.__getitem__, self.set_mode, self._statustext
        )
        """Heartbeats forwarded between clients; the GCS failsafe (gcs.py)."""
        # RC inputs (µs): the pilot's sticks
        self.rc.pilot_us[self.rc.throttle_ch - 1] = (
            cfg.pilot_throttle_us
            if cfg.pilot_throttle_us is not None
            else self.model.throttle_us_for_speed(self.profile.cruise_speed_mps)
            if self.airspeed is None
            else self.airspeed.stick_us_for(self.profile.cruise_speed_mps)  # FBWB: cruise
        )
        for channel, us in PILOT_START_US.items():  # as SITL's RC input starts
            self.rc.pilot_us[channel - 1] = us
        self.rc.pilot_us[cfg.switch_channel - 1] = cfg.switch_us
        self._model_armed = True
        self.nmea_eps: list[Endpoint] = []
        """The NMEA outputs (opened below, emptied by close(): the same list throughout)."""
        self.telemetry = Telemetry(
            config=cfg,
            wire=self.wire,
            clock=self.clock,
            streams=self.streams,
            status=status,
            model=self.model,
            rc=self.rc,
            faults=self.faults,
            nmea_outputs=self.nmea_eps,
            utc0=self.utc0,
            counters=self.counters,
        )
        self.missions = MissionStore(
            self.wire.send,
            lambda: self.wire.sysid,
            load_waypoints(cfg.mission) if cfg.mission else None,
        )
        self.telemetry.senders["MISSION_CURRENT"] = self.missions.send_current
        self._start_rates_hz = {**DEFAULT_RATES_HZ, **dict(cfg.rates_hz)}
        """Each stream's rate at boot (Hz)."""
        self.commands = Commands(
            wire=self.wire,
            clock=self.clock,
            streams=self.streams,
            status=status,
            faults=self.faults,
            missions=self.missions,
            telemetry=self.telemetry,
            start_rates_hz=self._start_rates_hz,
        )
        self._handlers: dict[int, Callable[[Any, Peer], None]] = {
            mav2.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE: self._on_override,
            mav2.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self.params.on_request_list,
            mav2.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self.params.on_request_read,
            mav2.MAVLINK_MSG_ID_PARAM_SET: self.params.on_set,
            mav2.MAVLINK_MSG_ID_COMMAND_LONG: self.commands.on_command,
            mav2.MAVLINK_MSG_ID_COMMAND_INT: self.commands.on_command,
            mav2.MAVLINK_MSG_ID_SET_MODE: self.commands.on_set_mode,
            mav2.MAVLINK_MSG_ID_REQUEST_DATA_STREAM: self.commands.on_request_data_stream,
            mav2.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: self.missions.on_request_list,
            mav2.MAVLINK_MSG_ID_MISSION_REQUEST_INT: self.missions.on_request,
            mav2.MAVLINK_MSG_ID_MISSION_REQUEST: self.missions.on_request,
            mav2.MAVLINK_MSG_ID_MISSION_ACK: self.missions.on_ack,
            mav2.MAVLINK_MSG_ID_MISSION_COUNT: self.missions.on_count,
            mav2.MAVLINK_MSG_ID_MISSION_ITEM_INT: self.missions.on_item,
            mav2.MAVLINK_MSG_ID_MISSION_ITEM: self.missions.on_item,
            mav2.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: self.missions.on_clear_all,
            mav2.MAVLINK_MSG_ID_MISSION_SET_CURRENT: self.missions.on_set_current,
        }
        self._boot(first=True)
        self.mcu: PtyServoController | None = None
        """With ``servo_mcu``: the servo controller firmware on a simulated chip drives the
        steering servo (the RC mixing still drives the throttle)."""
        try:
            self.wire.endpoints = [open_endpoint(s) for s in cfg.outs]
            self.nmea_eps.extend(open_endpoint(s, hold_pty=False) for s in cfg.nmea_outs)
            if cfg.servo_mcu:
                self.mcu = PtyServoController(self.rc.pilot_us[self.rc.steer_ch - 1])
        except (OSError, ValueError, McuUnavailable):
            self.close()
            raise

    # -- public: addresses, life cycle ---------------------------------------------------------

    @property
    def mavlink_addresses(self) -> list[str]:
        """Resolved MAVLink outputs, e.g. ``udpin:127.0.0.1:40123``, ``pty:/dev/pts/4``."""
        return [ep.description for ep in self.wire.endpoints]

    @property
    def nmea_addresses(self) -> list[str]:
        """Resolved NMEA outputs."""
        return [ep.description for ep in self.nmea_eps]

    def start(self) -> FakeVehicle:
        """Run the simulation in a background thread; returns self."""
        if self._thread is not None:
            raise RuntimeError("vehicle already started")
        self._thread = threading.Thread(target=self._loop, name="fake-vehicle", daemon=True)
        self._thread.start()
        return self

    def run(self) -> None:
        """Run in this thread until ``stop()``, SIGTERM/SIGINT (main thread) or ``duration_s``."""
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                signal.signal(sig, lambda *_: self._request_stop())
        self._loop()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the simulation (joins the thread) and close every output."""
        self._request_stop()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
        self.close()

    def close(self) -> None:
        """Close sockets, pseudo-terminals and the wake-up pipe (idempotent)."""
        wire = getattr(self, "wire", None)
        mav_eps = wire.endpoints if wire is not None else []
        mcu = getattr(self, "mcu", None)
        if mcu is not None:
            mcu.close()
            self.mcu = None
        for ep in mav_eps + getattr(self, "nmea_eps", []):
            ep.close()
        if wire is not None:
            wire.endpoints = []
        if hasattr(self, "nmea_eps"):
            self.nmea_eps.clear()
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._wake_r = self._wake_w = -1
        rc_in = getattr(self, "_rc_in", None)
        if rc_in is not None:
            rc_in.close()
            self._rc_in = None

    def __enter__(self) -> FakeVehicle:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _request_stop(self) -> None:
        self._stop.set()
        with contextlib.suppress(OSError):
            os.write(self._wake_w, b"x")

    # -- public: run-time controls (thread-safe) -------------------------------------------

    def set_rc(self, channel: int, pwm_us: int) -> None:
        """Move the pilot's stick on ``channel`` (1..18) to ``pwm_us``."""
        if not 1 <= channel <= NUM_RC:
            raise ValueError(f"RC channel {channel} outside 1..{NUM_RC}")
        with self._lock:
            before = self.rc.pilot_us[channel - 1]
            self.rc.pilot_us[channel - 1] = int(pwm_us)
            self.rc.invalidate()
            prefix = "FLTMODE" if self.config.profile == "plane" else "MODE"
            if channel == int(self.params[f"{prefix}_CH"]):  # the pilot's mode switch
                slot = mode_slot(int(pwm_us))
                if slot != mode_slot(before):  # ArduPilot acts on a change of position
                    number = int(self.params[f"{prefix}{slot}"])
                    if number in self.modes:
                        self.status.custom_mode = number

    def set_switch(self, pwm_us: int) -> None:
        """Flip the takeover switch channel: > 1500 µs = the pilot takes over."""
        self.set_rc(self.config.switch_channel, pwm_us)

    def arm(self, armed: bool = True) -> None:
        """Arm (True) or disarm (False); disarmed outputs sit at trim and the vehicle stops."""
        with self._lock:
            self.status.armed = bool(armed)
            self.rc.invalidate()

    def set_mode(self, mode: str | int) -> None:
        """Set the ArduPilot mode by name (``"MANUAL"``) or custom_mode number."""
        with self._lock:
            number = mode if isinstance(mode, int) else self._mode_numbers.get(mode.upper())
            if number not in self.modes:
                raise ValueError(f"unknown mode {mode!r} for {self.config.profile}")
            self.status.custom_mode = number
            self.rc.invalidate()

    def inject_fault(self, kind: str, duration_s: float = math.inf, magnitude: float = 0.0) -> None:
        """Start a fault now (see faults.py); reboot: ``duration_s`` down, default 0."""
        if kind == "reboot" and duration_s == math.inf:
            duration_s = 0.0
        spec = FaultSpec(kind, None, duration_s, magnitude)
        with self._lock:
            self.faults.start(spec, self.clock.t)

    def clear_faults(self) -> None:
        """End every active fault now (a reboot in progress completes)."""
        with self._lock:
            self.faults.end_all()

    def set_param(self, name: str, value: float) -> bool:
        """Set a parameter as PARAM_SET would; False when unknown, read-only or out of range."""
        with self._lock:
            ok = self.params.set(name, value)
            self.wire.flush()
            return ok

    def snapshot(self) -> Snapshot:
        """A consistent copy of the vehicle's state for tests and tools."""
        with self._lock:
            channels = range(1, NUM_SERVO + 1)
            return Snapshot(
                time_s=self.clock.t,
                boot_time_s=self.clock.t - self.clock.boot_t,
                state=self.state,
                servo_us={ch: self.rc.output_us(ch) for ch in channels},
                rc_in_us={ch: self.rc.pilot_us[ch - 1] for ch in channels},
                overrides={
                    ch: (v, sysid)
                    for ch, (v, sysid, _) in self.rc.live_overrides(self.clock.t).items()
                },
                armed=self.status.armed,
                mode=self.status.mode_name,
                faults=dict(self.faults.active),
                params=self.params.values(),
                counters=dict(self.counters),
                last_fix=self.status.last_fix,
            )

    # -- state the parts share -----------------------------------------------------------------

    @property
    def state(self) -> State:
        """The model's true state now, built at most once per step."""
        return self.status.state

    @property
    def armed(self) -> bool:
        """Armed (outputs live) or disarmed; change it with ``arm()``."""
        return self.status.armed

    @property
    def custom_mode(self) -> int:
        """The ArduPilot mode's custom_mode number; change it with ``set_mode()``."""
        return self.status.custom_mode

    @property
    def mode_name(self) -> str:
        """The current ArduPilot mode's name."""
        return self.status.mode_name

    @property
    def last_fix(self) -> GpsFix | None:
        """The receiver's last fix (sent or not), None before the first."""
        return self.status.last_fix

    def _statustext(self, text: str) -> None:
        """Say ``text`` as a STATUSTEXT (warning), as ArduPilot announces a failsafe."""
        self.wire.send(mav2.MAVLink_statustext_message(mav2.MAV_SEVERITY_WARNING, text.encode()))

    def _outputs_live(self) -> bool:
        return self.status.armed and "reboot" not in self.faults

    def _airspeed_demand(self) -> float | None:
        """A plane in FBWB / CRUISE: the airspeed (m/s) its throttle stick (the override or
        the pilot's) asks for; None in the other modes, which fly the cruise speed."""
        if self.airspeed is None or self.status.mode_name not in AIRSPEED_MODES:
            return None
        return self.airspeed.demand_mps(self.rc.input_us(self.rc.throttle_ch))

    def _apply_params(self) -> None:
        """Recompute what the hot path uses from the parameters."""
        self.rc.apply_params(self.params.__getitem__)
        if self.airspeed is not None:
            self.airspeed.apply_params(self.params.__getitem__, self.rc.throttle_ch)

    # -- the loop ----------------------------------------------------------------------------

    def _loop(self) -> None:
        def heartbeat() -> None:
            self.telemetry.send_heartbeat()
            self.wire.flush()

        self.pacer.run(
            stop=self._stop,
            lock=self._lock,
            poll=self._poll,
            step=self._step,
            heartbeat=heartbeat,
            duration_s=self.config.duration_s,
            start_wait_s=self.config.lockstep_start_wait_s,
            readers=lambda: all(has_reader(ep) for ep in self.nmea_eps),
        )

    def _poll(self, timeout_s: float) -> None:
        """Wait up to timeout_s for input and handle it (the lock is not held while waiting)."""
        owners = {fd: ep for ep in self.wire.endpoints + self.nmea_eps for fd in ep.fds()}
        mcu = self.mcu
        extra = [self._wake_r] if mcu is None else [self._wake_r, mcu.master]
        rc_in = self._rc_in
        if rc_in is not None:
            extra.append(rc_in.fileno())
        try:
            ready, _, _ = select.select([*extra, *owners], [], [], max(0.0, timeout_s))
        except (OSError, ValueError):  # closed under us by stop()
            self._stop.set()
            return
        for fd in ready:
            if fd == self._wake_r:
                with contextlib.suppress(OSError):
                    os.read(self._wake_r, 64)
                continue
            if rc_in is not None and fd == rc_in.fileno():
                self._on_rc_datagram(rc_in)
                continue
            if mcu is not None and fd == mcu.master:
                with self._lock:
                    # a valid frame from the navigator answers the fix, as an override does
                    if mcu.read() and self.pacer.answered():
                        self.counters["fixes_answered"] += 1
                continue
            ep = owners[fd]
            received = ep.on_readable(fd)
            if ep in self.nmea_eps or not received:
                continue
            with self._lock:
                for data, peer in received:
                    self._receive(data, peer)
                self.wire.flush()

    def _on_rc_datagram(self, sock: socket.socket) -> None:
        """The pilot's RC input: 8 or 16 little-endian uint16 µs (others are ignored)."""
        try:
            data = sock.recv(64)
        except (BlockingIOError, InterruptedError):
            return
        if len(data) not in (16, 32):
            self.counters["rc_in_bad"] += 1
            return
        for channel, us in enumerate(struct.unpack(f"<{len(data) // 2}H", data), 1):
            self.set_rc(channel, us)

    def _step(self) -> None:
        """One physics step of dt, then the faults, streams and GPS fix due at the new time."""
        t = self.clock.advance()
        streams, faults = self.streams, self.faults
        if faults.active or faults.scheduled:  # (the checks inline: this runs 50 times a second)
            faults.due(t)
        if self.rc.overrides:
            self.rc.live_overrides(t)
        if self.gcs.last_gcs_s is not None:
            self.gcs.check(t, self._outputs_live())
        live = self._outputs_live()
        if live != self._model_armed:
            self.model.armed = self._model_armed = live
        rc = self.rc
        self.model.bank_steering = rc.bank_steering
        if self.airspeed is not None:
            self.model.airspeed_demand_mps = self._airspeed_demand()
        if self.mcu is None:
            steer_us = rc.output_us(rc.steer_ch)
            self.model.advance(self.clock.dt_s, steer_us, rc.output_us(rc.throttle_ch))
        else:
            self._advance_with_mcu(self.clock.dt_s)
        self.status.moved()  # the state is built again only if a stream or a snapshot asks
        if t + 1e-9 >= streams.next_s:
            streams.send_due(t)
        if t + 1e-9 >= streams.next_fix_s and streams.fix_due(t):
            answerable = self.telemetry.send_gps_fix()
            self.wire.flush()
            self.pacer.fix_sent(answerable)
        if not self.pacer.free_run:  # running free, the steps up to the fix go out with it
            self.wire.flush()

    def _advance_with_mcu(self, dt_s: float) -> None:
        """The physics over ``dt_s`` in servo frames: each frame's pulse, measured at the
        simulated chip's pin, steers for that frame (the RC mixing gives the throttle)."""
        mcu, rc = self.mcu, self.rc
        assert mcu is not None
        mcu.pilot(rc.pilot_us[rc.steer_ch - 1])
        n = max(1, round(dt_s / MCU_FRAME_S))
        throttle_us = rc.output_us(rc.throttle_ch)
        for _ in range(n):
            steer_us = mcu.advance(dt_s / n)
            self.model.advance(dt_s / n, steer_us, throttle_us)
        rc.set_external(rc.steer_ch, mcu.pulse_us)

    def _boot(self, first: bool = False) -> None:
        """(Re)boot: boot time from 0, overrides cleared, start arm/mode/rates, seq 0."""
        cfg = self.config
        self.clock.boot_t = self.clock.t
        self.rc.overrides = {}
        self.status.armed = cfg.armed
        self.status.custom_mode = self._mode_numbers[cfg.mode.upper()]
        self.streams.reset(self._start_rates_hz, self.telemetry.senders, cfg.gps.rate_hz)
        self.rc.invalidate()
        self.pacer.reset()
        if not first:
            self.wire.reboot(int(self.params["SYSID_THISMAV"]))
        self.counters["boots"] += 1

    # -- receiving -----------------------------------------------------------------------------

    def _receive(self, data: bytes, peer: Peer) -> None:
        if self.faults.silent:
            self.counters["received_while_silent"] += 1
            return
        signing = self.config.signing_key is not None
        for msg in self.wire.parse(data, peer):
            # a heartbeat is routed by gcs.py (not to a peer with the same ids), the rest here
            if self.gcs.heard(msg, peer, self.clock.t, self.rc.gcs_sysid):
                self.counters["messages_forwarded"] += 1
            else:
                self.wire.route(msg, peer)
            msg_id = msg.get_msgId()
            handler = self._handlers.get(msg_id)
            if handler is None:
                continue
            if signing and not msg.get_signed() and msg_id in _SIGNED_ONLY:
                if msg_id == mav2.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE:
                    self.counters["overrides_ignored"] += 1
                continue  # with a key, only signed messages may change the vehicle
            handler(msg, peer)
            self.rc.invalidate()  # overrides, params, arming or mode may have changed

    def _on_override(self, msg: Any, peer: Peer) -> None:
        if not self.rc.accept_override(msg, self.wire.sysid, self.config.compid, self.clock.t):
            self.counters["overrides_ignored"] += 1
            return
        self.counters["overrides_accepted"] += 1
        self.gcs.seen(self.clock.t)  # an override from the GCS id keeps the GCS alive too
        # one to all components (0) is a client's timer or failsafe: it answers no fix
        if msg.target_component != 0 and self.pacer.answered():
            self.counters["fixes_answered"] += 1
