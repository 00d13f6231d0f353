"""The DBC codec: signal values <-> frame payloads, through cantools and ``dbc/scooter.dbc``.

Apart from any transport, so the SIL loop and the bus nodes encode and decode identically. Every
frame is E2E protected by ``firmware.e2e`` (counter in byte 1, CRC8 in byte 0, data id = frame id).
"""

from __future__ import annotations

import functools
import os
from importlib import resources
from pathlib import Path
from typing import Any, Callable, NamedTuple, Optional, Union

import can
import can.typechecking
import cantools

from firmware import e2e
from firmware.io import AdcFrame, Outputs, RiderFrame, TargetFrame, WheelFrame

from . import packing
from .errors import UserError

DBC_PATH = Path(str(resources.files("dbc") / "scooter.dbc"))

#: Message names the project relies on, by role.
ESC_CMD, SENSOR_ADC, WHEEL_SPEED, RIDER_INPUT, SPEED_TARGET, FW_STATUS, HIL_CTRL = (
    "ESC_CMD", "SENSOR_ADC", "WHEEL_SPEED", "RIDER_INPUT", "SPEED_TARGET", "FW_STATUS", "HIL_CTRL")

CMD_NONE, CMD_START, CMD_STOP, CMD_CLEAR_FAULTS, CMD_REFUSE = 0, 1, 2, 3, 4
#: HIL_CTRL Mode (START and REFUSE): how the sender steps; 0 = unstated, not checked.
MODES = {"lockstep": 1, "realtime": 2}
#: HIL_CTRL Outcome (STOP): how the sender's ride ended, from 1 (0: None, no outcome: any other
#: command, or a STOP not stating one, whose record says "unstated").
OUTCOMES = ("completed", "failed", "interrupted")
#: Why a frame on the bus is none of the DBC's (``Codec.not_taken``): an id the DBC does not
#: have; a DBC id number in the other 11/29-bit or classic/FD format (another node's traffic);
#: a DBC id as a remote frame or with another length than the DBC's (no node here sends such:
#: ``MALFORMED``); an error frame.
NOT_TAKEN = ("unknown_id", "other_format", "remote", "wrong_length", "error_frame")
MALFORMED = ("remote", "wrong_length")


class EscCmd(NamedTuple):
    """ESC_CMD as the plant's inverter and bank receive it."""

    counter: int
    crc_ok: bool
    motor_current_cmd_a: float
    supercap_switch_closed: bool
    supercap_current_cmd_a: float
    brake_light: bool


class FwStatus(NamedTuple):
    counter: int
    crc_ok: bool
    state: int
    fault_bits: int
    last_fault_code: int
    speed_est_mps: float
    soc_est_pct: float
    bank_soe_pct: float


class HilCtrl(NamedTuple):
    counter: int
    crc_ok: bool
    command: int
    mode: Optional[str] = None  # START, REFUSE: "lockstep", "realtime" or None (unstated)
    period_us: int = 0  # START, REFUSE: the sender's control period, 0 = unstated
    outcome: Optional[str] = None  # STOP: how the sender's ride ended (OUTCOMES, "unstated")


Decoded = Union[AdcFrame, WheelFrame, RiderFrame, TargetFrame, EscCmd, FwStatus, HilCtrl]


#: The signals ``Codec.decode`` needs of each of the project's messages (WHEEL_SPEED's
#: HallReverse it reads where the DBC has it, forward where not).
PROJECT_SIGNALS = {
    SENSOR_ADC: {"BusCurrentRaw", "BatteryVoltageRaw", "SupercapVoltageRaw", "SupercapCurrentRaw"},
    WHEEL_SPEED: {"HallPeriod", "HallEdges"},
    RIDER_INPUT: {"ThrottleRaw", "BrakeRaw", "CruiseButton", "KersLevel"},
    SPEED_TARGET: {"TargetSpeed", "TargetEnable"},
    ESC_CMD: {"MotorCurrentCmd", "SupercapSwitch", "SupercapCurrentCmd", "BrakeLight"},
    FW_STATUS: {"State", "FaultBits", "LastFaultCode", "SpeedEstimate", "SocEstimate", "BankSoe"},
    HIL_CTRL: {"Command", "Mode", "ControlPeriod", "Outcome"},
}


@functools.lru_cache(maxsize=8)
def _load_database(path: str, mtime_ns: int, size: int) -> Any:
    """The DBC at ``path`` parsed once per process while the file stays as it was (its
    modification time and size are in the key): parsing it took 75 ms, a sweep's check of 2000
    cases 2.5 min of it, as every case built a codec and validated against one. Nothing
    changes a loaded database."""
    return cantools.database.load_file(path, strict=True)


def _clamped_zero(low: Optional[float], high: Optional[float]) -> float:
    """0 within a signal's [min|max] (either end may be missing)."""
    value = 0.0
    if low is not None and value < low:
        value = float(low)
    if high is not None and value > high:
        value = float(high)
    return value


class Codec:
    """Encode and decode the project's messages with a cantools database."""

    def __init__(self, path: Union[str, Path] = DBC_PATH, db: Any = None) -> None:
        """``db``: the DBC at ``path`` as a strict load gave it already (``dbc frames --dbc``
        checks the file first), else loaded here."""
        self.path = Path(path)
        if db is None:
            stat = os.stat(path)
            db = _load_database(str(path), stat.st_mtime_ns, stat.st_size)
        self.db = db
        self.messages = {m.name: m for m in self.db.messages}
        self.ids = {name: m.frame_id for name, m in self.messages.items()}
        self.names = {m.frame_id: m.name for m in self.db.messages}
        # By id and 11/29-bit format: a DBC may give an 11-bit and a 29-bit frame one number.
        self._by_format = {(m.frame_id, bool(m.is_extended_frame)): m.name
                           for m in self.db.messages}
        self.cycle_s = {name: (m.cycle_time or 0) / 1000.0 for name, m in self.messages.items()}
        self._limits = {
            name: {s.name: (s.minimum, s.maximum) for s in m.signals}
            for name, m in self.messages.items()
        }
        # A NaN goes out as the value 0 clamped to the signal's range, as the generated C
        # encoders send it (cantools raised on it: "cannot convert float NaN to integer"): a
        # command that is no number is none, 0 A, not the raw field's 0, which with an offset
        # is the offset (-500 A of a current offset by -500).
        self._nan_value = {name: {s.name: _clamped_zero(s.minimum, s.maximum)
                                  for s in m.signals}
                           for name, m in self.messages.items()}
        self._e2e_keys = {name: (f"{name}_CRC", f"{name}_Counter") for name in self.messages}
        # What ``encode`` reads of a signal, in one look-up per signal: (minimum, maximum,
        # the value sent for a NaN).
        self._bounds = {name: {key: (low, high, self._nan_value[name][key])
                               for key, (low, high) in self._limits[name].items()}
                        for name in self.messages}
        # What ``decode`` checks of a frame id, in one look-up: (name, payload length,
        # extended, FD, the counter signal's name).
        self._frames = {m.frame_id: (m.name, m.length, bool(m.is_extended_frame),
                                     bool(m.is_fd), self._e2e_keys[m.name][1])
                        for m in self.db.messages}
        # Each message's signals as integer fields (``packing``), None where cantools packs
        # them (a multiplexed or float signal: a user's DBC, ``--dbc``).
        self._layouts = {name: packing.layout_of(m) for name, m in self.messages.items()}
        # All ``encode`` reads of a message, in one look-up per frame (it runs for every frame
        # sent): (cantools message, signal bounds, E2E keys, layout's encode or None, id);
        # and all ``decode`` reads past ``_frames``' checks, by frame id: (layout's decode,
        # None where cantools decodes; the record builder).
        self._encoders: dict[str, tuple[Any, ...]] = {}
        self._decoders: dict[int, tuple[Any, ...]] = {}
        for name, m in self.messages.items():
            layout = self._layouts[name]
            self._encoders[name] = (m, self._bounds[name], *self._e2e_keys[name],
                                    layout.encode if layout is not None else None, m.frame_id)
            self._decoders[m.frame_id] = (layout.decode if layout is not None else None,
                                          _RECORDS.get(name, _hil_ctrl))

    def has_e2e(self, name: str) -> bool:
        """Whether message ``name`` carries E2E profile 1 as this project lays it out:
        ``<NAME>_CRC`` in byte 0, ``<NAME>_Counter`` in the low nibble of byte 1 (another DBC's
        message, read with ``dbc frames --dbc``, may not)."""
        by_name = {s.name: s for s in self.messages[name].signals}
        crc, counter = (by_name.get(key) for key in self._e2e_keys[name])
        return (crc is not None and counter is not None and (crc.start, crc.length) == (0, 8)
                and (counter.start, counter.length) == (8, 4))

    def is_projects(self, name: str) -> bool:
        """Whether message ``name`` has every signal ``decode`` reads of it (a DBC of another
        project may have a message of that name laid out otherwise)."""
        have = {s.name for s in self.messages[name].signals}
        return self.has_e2e(name) and PROJECT_SIGNALS.get(name, set()) <= have

    def signal_range(self, message: str, signal: str) -> tuple[float, float]:
        """The DBC's [minimum|maximum] of a signal (physical units), what ``encode`` clamps to."""
        low, high = self._limits[message][signal]
        if low is None or high is None:  # [0|0]: cantools reads no range
            from .dbc_check import signal_line

            line = signal_line(self.path.read_text(encoding="utf-8", errors="replace"),
                               message, signal)
            raise UserError(f"field {message}.{signal}: has no [minimum|maximum] range, which "
                            "the codec clamps to",
                            f"{self.path}:{line}" if line else str(self.path))
        return float(low), float(high)

    def raw_value(self, message: str, signal: str, value: float) -> int:
        """A physical value as the signal's raw field holds it (the DBC's scale and offset,
        rounded as ``encode`` rounds it, not clamped): two values with one raw value are equal
        to the DBC's resolution."""
        conversion = self.messages[message].get_signal_by_name(signal).conversion
        return round(conversion.numeric_scaled_to_raw(value))

    def resolution(self, message: str, signal: str) -> float:
        """A signal's DBC scale: one step of its raw value, in physical units."""
        return float(self.messages[message].get_signal_by_name(signal).scale)

    # -- generic -------------------------------------------------------------------------------
    def encode(self, name: str, signals: dict[str, Any], counter: int) -> tuple[int, bytes]:
        """(frame id, payload) for message ``name``, signals clamped to their DBC range and a
        NaN sent as 0, clamped too (as the C encoders do)."""
        message, bounds, crc_key, counter_key, layout_encode, frame_id = self._encoders[name]
        counter %= e2e.COUNTER_MODULO
        values: dict[str, Any] = {crc_key: 0, counter_key: counter}
        for key, value in signals.items():
            low, high, nan_value = bounds[key]
            if value != value:  # NaN
                values[key] = nan_value
                continue
            if low is not None and value < low:
                value = low
            if high is not None and value > high:
                value = high
            values[key] = value
        data = layout_encode(values) if layout_encode is not None else None
        if data is None:  # not laid out, or what cantools refuses: its error
            data = bytearray(message.encode(values, scaling=True, strict=False))  # clamped above
        e2e.protect(frame_id, data, counter)
        return frame_id, bytes(data)

    def decode_signals(self, frame_id: int, data: bytes) -> tuple[str, dict[str, Any], bool]:
        """(name, physical signal values, CRC ok) of a frame; KeyError for an unknown id."""
        name = self.names[frame_id]
        return name, self._values(name, data), e2e.check(frame_id, data)

    def _values(self, name: str, data: bytes) -> dict[str, Any]:
        """The physical signal values of a payload of message ``name``."""
        layout = self._layouts[name]
        if layout is not None and len(data) == layout.length:
            return layout.decode(data)
        return dict(self.messages[name].decode(data, decode_choices=False, scaling=True))

    def frame_of(self, msg: can.Message) -> Optional[tuple[int, bytes]]:
        """(frame id, payload) of a python-can message that is one of this DBC's frames: a data
        frame whose id is the DBC message's, with the 11- or 29-bit id and the classic or CAN FD
        format the DBC gives it. None for anything else: another node's 29-bit or CAN FD
        traffic that shares an id number (a BMS's extended 0x00000110 is not SENSOR_ADC), a
        remote or an error frame (``not_taken`` says which). Its length is ``decode``'s to
        check."""
        if self.not_taken(msg) not in (None, "wrong_length"):
            return None
        return msg.arbitration_id, bytes(msg.data)

    def name_of(self, msg: can.Message) -> Optional[str]:
        """The DBC message of a python-can frame's id with its 11- or 29-bit format (None for
        none; its classic or CAN FD format and its length are ``not_taken``'s to check)."""
        return self._by_format.get((msg.arbitration_id, bool(msg.is_extended_id)))

    def not_taken(self, msg: can.Message) -> Optional[str]:
        """Why ``msg`` is none of this DBC's well-formed frames (one of ``NOT_TAKEN``), or None
        where it is one."""
        if msg.is_error_frame:
            return "error_frame"
        name = self.name_of(msg)
        if name is None:
            return "other_format" if msg.arbitration_id in self.names else "unknown_id"
        message = self.messages[name]
        if bool(msg.is_fd) != bool(message.is_fd):
            return "other_format"
        if msg.is_remote_frame:
            return "remote"
        if len(msg.data) != message.length:
            return "wrong_length"
        return None

    def can_filters(self) -> list[can.typechecking.CanFilter]:
        """python-can receive filters passing only this DBC's ids, each with its 11- or 29-bit
        flag (``bus.set_filters``: in the kernel on SocketCAN, in python-can otherwise)."""
        return [{"can_id": m.frame_id, "can_mask": 0x1FFFFFFF if m.is_extended_frame else 0x7FF,
                 "extended": bool(m.is_extended_frame)} for m in self.messages.values()]

    def decode(self, frame_id: int, data: bytes, extended: bool = False,
               fd: bool = False) -> Optional[Decoded]:
        """A typed record for a known, well-formed frame; None for a foreign id, a bad length,
        or an id with the other 11/29-bit or classic/FD format than the DBC's (``extended``,
        ``fd``: the frame's flags; a transport that drops them passes only 11-bit classic
        frames here, or uses ``frame_of``)."""
        known = self._frames.get(frame_id)
        if known is None:
            return None
        name, length, is_extended, is_fd, counter_key = known
        if len(data) != length or extended != is_extended or fd != is_fd:
            return None
        layout_decode, record = self._decoders[frame_id]
        # (``_values``, inlined: the length is the layout's, checked above)
        v = layout_decode(data) if layout_decode is not None else self._values(name, data)
        return record(int(v[counter_key]), e2e.check(frame_id, data), v)

    # -- typed encoders ------------------------------------------------------------------------
    def esc_cmd(self, out: Outputs, counter: int) -> tuple[int, bytes]:
        return self.encode(ESC_CMD, {
            "MotorCurrentCmd": out.motor_current_cmd_a,
            "SupercapSwitch": int(out.supercap_switch_closed),
            "SupercapCurrentCmd": out.supercap_current_cmd_a,
            "BrakeLight": int(out.brake_light),
        }, counter)

    def fw_status(self, out: Outputs, counter: int) -> tuple[int, bytes]:
        return self.encode(FW_STATUS, {
            "State": out.state,
            "FaultBits": out.fault_bits & 0xFFF,
            "LastFaultCode": out.last_fault_code & 0xFF,
            "SpeedEstimate": max(0.0, out.speed_est_mps),
            "SocEstimate": out.soc_est_pct,
            "BankSoe": out.bank_soe_pct,
        }, counter)

    def sensor_adc(self, adc_counts: tuple[int, int, int, int], counter: int) -> tuple[int, bytes]:
        motor, battery, bank_v, bank_i = adc_counts
        return self.encode(SENSOR_ADC, {
            "BusCurrentRaw": motor, "BatteryVoltageRaw": battery,
            "SupercapVoltageRaw": bank_v, "SupercapCurrentRaw": bank_i,
        }, counter)

    def wheel_speed(self, hall_period_us: int, hall_edges: int, counter: int,
                    reverse: bool = False) -> tuple[int, bytes]:
        """WHEEL_SPEED; ``reverse``: the last Hall edge ran backwards (HallReverse 1)."""
        return self.encode(WHEEL_SPEED, {"HallPeriod": hall_period_us,
                                         "HallEdges": hall_edges & 0xFF,
                                         "HallReverse": int(reverse)}, counter)

    def rider_input(self, throttle_counts: int, brake_counts: int, cruise: bool, kers_level: int,
                    counter: int) -> tuple[int, bytes]:
        return self.encode(RIDER_INPUT, {"ThrottleRaw": throttle_counts, "BrakeRaw": brake_counts,
                                         "CruiseButton": int(cruise), "KersLevel": kers_level},
                           counter)

    def speed_target(self, target_speed_mps: float, enable: bool, counter: int) -> tuple[int, bytes]:
        return self.encode(SPEED_TARGET, {"TargetSpeed": max(0.0, target_speed_mps),
                                          "TargetEnable": int(enable)}, counter)

    def hil_ctrl(self, command: int, counter: int, *, mode: Optional[str] = None,
                 period_s: Optional[float] = None,
                 outcome: str = "completed") -> tuple[int, bytes]:
        """HIL_CTRL: START and REFUSE state ``mode`` and ``period_s`` (None: unstated), STOP
        its ``outcome`` (one of ``OUTCOMES``)."""
        return self.encode(HIL_CTRL, {
            "Command": command, "Mode": MODES[mode] if mode is not None else 0,
            "ControlPeriod": round(period_s * 1e6) if period_s is not None else 0,
            "Outcome": OUTCOMES.index(outcome) + 1 if command == CMD_STOP else 0}, counter)


# -- typed records: ``Codec.decode``'s, from a frame's counter, CRC verdict and signal values --
def _adc_frame(counter: int, ok: bool, v: dict[str, Any]) -> AdcFrame:
    return AdcFrame(counter, ok, int(v["BusCurrentRaw"]), int(v["BatteryVoltageRaw"]),
                    int(v["SupercapVoltageRaw"]), int(v["SupercapCurrentRaw"]))


def _wheel_frame(counter: int, ok: bool, v: dict[str, Any]) -> WheelFrame:
    # A DBC without HallReverse (one from before it, ``--dbc``) reads forward, as its bit 12
    # (then unused, sent 0) does.
    return WheelFrame(counter, ok, int(v["HallPeriod"]), int(v["HallEdges"]),
                      bool(v.get("HallReverse", 0)))


def _rider_frame(counter: int, ok: bool, v: dict[str, Any]) -> RiderFrame:
    return RiderFrame(counter, ok, int(v["ThrottleRaw"]), int(v["BrakeRaw"]),
                      bool(v["CruiseButton"]), int(v["KersLevel"]))


def _target_frame(counter: int, ok: bool, v: dict[str, Any]) -> TargetFrame:
    return TargetFrame(counter, ok, float(v["TargetSpeed"]), bool(v["TargetEnable"]))


def _esc_cmd(counter: int, ok: bool, v: dict[str, Any]) -> EscCmd:
    return EscCmd(counter, ok, float(v["MotorCurrentCmd"]), bool(v["SupercapSwitch"]),
                  float(v["SupercapCurrentCmd"]), bool(v["BrakeLight"]))


def _fw_status(counter: int, ok: bool, v: dict[str, Any]) -> FwStatus:
    return FwStatus(counter, ok, int(v["State"]), int(v["FaultBits"]), int(v["LastFaultCode"]),
                    float(v["SpeedEstimate"]), float(v["SocEstimate"]), float(v["BankSoe"]))


_MODE_NAMES = {code: name for name, code in MODES.items()}


def _hil_ctrl(counter: int, ok: bool, v: dict[str, Any]) -> HilCtrl:
    command, outcome = int(v["Command"]), int(v["Outcome"])  # (2 bits: 0..3, each named)
    stated = OUTCOMES[outcome - 1] if outcome else "unstated" if command == CMD_STOP else None
    return HilCtrl(counter, ok, command, _MODE_NAMES.get(int(v["Mode"])),
                   int(v["ControlPeriod"]), stated)


#: Each message's record; any other message name is read as HIL_CTRL.
_RECORDS: dict[str, Callable[[int, bool, dict[str, Any]], Decoded]] = {
    SENSOR_ADC: _adc_frame, WHEEL_SPEED: _wheel_frame, RIDER_INPUT: _rider_frame,
    SPEED_TARGET: _target_frame, ESC_CMD: _esc_cmd, FW_STATUS: _fw_status}
