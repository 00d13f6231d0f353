"""pytest fixtures for firmware unit tests and closed-loop tests, shipped with the package.

Registered through the ``pytest11`` entry point, so after ``pip install regen-hil`` every test
can ask for:

- ``fw_config``: the ``FirmwareConfig`` of a vehicle preset (``m365-bench`` unless the test is
  marked ``@pytest.mark.regen_vehicle("m365")`` or the ini option ``regen_hil_vehicle`` says);
- ``controller``: a fresh ``firmware.controller.Controller`` for that config;
- ``frames``: a :class:`Frames` helper that turns physical values into the controller's input
  frames (``frames.run(controller, 0.5, throttle=0.5, speed_mps=4, battery_v=39)``), one
  ``Frames`` for as many controllers as a test has;
- ``plant``: the preset's ``plant.scooter.Scooter`` with seed 1;
- ``sil``: ``sil(scenario, duration_s, overrides) -> RunResult``, a closed loop in one process;
- ``hil_run``: the same as a real two-process lock-step run over ``udp_multicast``;
- ``replay``: ``replay(recording, scenario=None, overrides) -> ReplayResult``, a recorded bus
  log or bench CSV into the firmware (of the run it came from, as ``regen-hil replay``), its
  commands compared with the recorded ones.

Imports of the project are inside the fixtures (and the session-start check of a vehicle the
ini names), so loading the plugin costs nothing.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import (TYPE_CHECKING, Any, Callable, Collection, Mapping, NamedTuple, Optional,
                    Sequence, Union)

import pytest

if TYPE_CHECKING:
    from firmware.config import FirmwareConfig
    from firmware.controller import Controller
    from firmware.io import AdcFrame, Inputs, Outputs, RiderFrame, TargetFrame, WheelFrame
    from hil.params import Tree
    from plant.scooter import Scooter

DEFAULT_VEHICLE = "m365-bench"
INI_VEHICLE = "regen_hil_vehicle"
#: A resting Li-ion cell's voltage, about half charged: the frames' battery voltage by default.
RESTING_CELL_V = 3.8
MARKER = "regen_vehicle"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addini(INI_VEHICLE, f"regen-hil vehicle preset (name, or TOML path from the ini's "
                               f"folder) for the fw_config, controller, frames and plant "
                               f"fixtures (default: {DEFAULT_VEHICLE})",
                  default=DEFAULT_VEHICLE)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", f"{MARKER}(name): regen-hil vehicle preset (name or TOML path) for this test's "
                   "fw_config, controller, frames and plant fixtures")


def pytest_sessionstart(session: pytest.Session) -> None:
    """A vehicle the ini names that cannot be loaded stops the run once, naming the ini."""
    if session.config.getini(INI_VEHICLE) not in ("", DEFAULT_VEHICLE):
        _ini_vehicle(session.config)


#: This package's top-level packages but ``hil`` (the plugin's own: it is imported to load it,
#: so only ``sys.modules`` tells whose it is), and the fixtures that import them.
PACKAGES = ("firmware", "plant", "dbc")
FIXTURES = ("regen_vehicle", "fw_config", "controller", "frames", "plant", "sil", "hil_run",
            "replay")


def pytest_collection_finish(session: pytest.Session) -> None:
    """A package of the user's that stands in for one of ours (their ``firmware/`` on
    ``sys.path`` ahead of site-packages) stops a run that asks for our fixtures, naming it
    and what to change; it failed each such test with an ImportError from inside
    hil/params.py (and a ``hil/`` of theirs, in an editable install, mixed their ``hil`` with
    our modules without a word)."""
    if not any(set(FIXTURES) & set(getattr(item, "fixturenames", ())) for item in session.items):
        return  # a project that only has the plugin installed beside it
    for name, folder in _shadowed():
        what = ("`import hil` gives yours while the plugin's modules are ours" if name == "hil"
                else "the fixtures cannot import it")
        fix = _first_fix(session.config, folder.parent, name != "hil")
        raise pytest.UsageError(
            f"{folder} shadows regen-hil's {name} package ({ROOT / name}): {what}; {fix} (see "
            "regen-hil's README, 'Writing tests with the plugin')")


ROOT = Path(__file__).resolve().parents[1]  # the folder that holds hil/ and its siblings


def _shadowed() -> list[tuple[str, Path]]:
    """(name, folder) of each of our packages that imports, or would, from elsewhere than
    ROOT."""
    import importlib.util
    import sys

    found = []
    for name in ("hil", *PACKAGES):
        module = sys.modules.get(name)
        origin = getattr(module, "__file__", None)
        if module is None:
            spec = importlib.util.find_spec(name)
            origin = spec.origin if spec is not None else None
        if origin is not None and Path(origin).resolve().parent != ROOT / name:
            found.append((name, Path(origin).parent))
    return found


def _first_fix(config: pytest.Config, where: Path, import_mode: bool = True) -> str:
    """What to change so that ``where`` (the folder holding a package of the user's) no longer
    comes first on ``sys.path``: whatever of the ini's ``pythonpath``, PYTHONPATH,
    ``python -m`` and (``import_mode``: for a package imported after the plugin) pytest's
    import mode puts it there."""
    import sys

    def same(paths: Any) -> bool:
        return any(str(p) and Path(p).resolve() == where.resolve() for p in paths)

    fixes = []
    if same(config.getini("pythonpath") or ()):
        fixes.append(f"take {where} out of the pythonpath in {config.inipath}")
    if same(os.environ.get("PYTHONPATH", "").split(os.pathsep)):
        fixes.append(f"take {where} out of PYTHONPATH")
    python_m = not sys.flags.safe_path and Path(sys.argv[0]).name == "__main__.py" \
        and where.resolve() == Path.cwd().resolve()
    if import_mode and config.getoption("importmode", None) != "importlib":
        fixes.append("run `pytest --import-mode=importlib`" +
                     (", not `python -m pytest`" if python_m else ""))
    elif python_m:
        fixes.append("`python -m pytest` puts the current folder first: run plain `pytest` or "
                     "`python -P -m pytest`")
    return "; ".join(fixes) or f"take {where} off sys.path"


_VEHICLES = pytest.StashKey[dict]()


def _checked_vehicle(config: pytest.Config, ref: str) -> tuple[str, "Tree"]:
    """``hil.scenario.load_checked_vehicle``, once a session per vehicle file as it stands
    (its checks load the DBC: 11 ms a test)."""
    from hil.scenario import load_checked_vehicle

    path = Path(ref)
    stat = path.stat() if path.is_file() else None
    key = (ref, stat and (stat.st_mtime_ns, stat.st_size))
    cache = config.stash.setdefault(_VEHICLES, {})
    if key not in cache:
        cache[key] = load_checked_vehicle(ref)
    return cache[key]


def _ini_vehicle(config: pytest.Config) -> tuple[str, "Tree"]:
    """The vehicle of the ini option (a relative path beside the ini file, as pytest's own
    paths); one it cannot load is a ``pytest.UsageError`` naming the ini file and option."""
    from hil.errors import UserError

    given = str(config.getini(INI_VEHICLE) or DEFAULT_VEHICLE)
    beside = None if config.inipath is None else str(config.inipath)
    try:
        return _given_vehicle(config, given, beside)
    except UserError as exc:
        raise pytest.UsageError(f"{_ini_source(config)}: {exc}") from None


def _given_vehicle(config: pytest.Config, given: str, beside: Optional[str]) -> tuple[str, "Tree"]:
    """The vehicle the ini or a marker names (``given``; a relative path read beside the file
    ``beside``), checked as the CLI checks one; a name that is no built-in and no file is
    refused as it was given, with where it was looked for and the built-in it most likely
    misspells."""
    from hil.errors import UserError
    from hil.scenario import NoSuchFile, ref_beside, unknown_ref

    try:
        return _checked_vehicle(config, given if beside is None
                                else ref_beside(given, beside, "vehicles"))
    except NoSuchFile as exc:
        raise UserError(unknown_ref("vehicles", given, exc.path)) from None


def _ini_source(config: pytest.Config) -> str:
    """Where the ini option's vehicle was given, as the user wrote it: ``-o NAME=VALUE`` or
    the ini file's line."""
    given = str(config.getini(INI_VEHICLE) or DEFAULT_VEHICLE)
    overridden = any(str(item).split("=", 1)[0].strip() == INI_VEHICLE
                     for item in config.getoption("override_ini", None) or ())
    return (f"-o {INI_VEHICLE}={given}" if overridden or config.inipath is None
            else f"{config.inipath}: {INI_VEHICLE} = {given}")


#: Raw readings a test may give instead of a physical value, under their bench CSV names:
#: name -> (frame, the physical value it stands in for, the frame's field).
RAW_COUNTS = {
    "bus_current_counts": ("adc", "bus_current_a", "bus_current_counts"),
    "battery_voltage_counts": ("adc", "battery_v", "battery_voltage_counts"),
    "supercap_voltage_counts": ("adc", "bank_v", "supercap_voltage_counts"),
    "supercap_current_counts": ("adc", "bank_current_a", "supercap_current_counts"),
    "hall_period_us": ("wheel", "speed_mps", "hall_period_us"),
    "hall_edges": ("wheel", None, "hall_edges"),
    "throttle_counts": ("rider", "throttle", "throttle_counts"),
    "brake_counts": ("rider", "brake", "brake_counts"),
}
_VALUES = ("throttle", "brake", "speed_mps", "battery_v", "bus_current_a", "bank_v",
           "bank_current_a", "cruise", "kers_level", "target_speed_mps", "target_enable", "drop",
           "corrupt")


def _unexpected(name: str) -> str:
    """A TypeError's text for a keyword the frames helper does not take, with the nearest."""
    from firmware.io import Inputs
    from hil.errors import close_match

    known = [*_VALUES, *RAW_COUNTS, *(f for f in Inputs._fields if f not in ("adc", "wheel",
                                                                            "rider"))]
    near = close_match(name, known, cutoff=0.6)
    hint = f"did you mean {near!r}? " if near else ""
    return (f"frames: unexpected keyword argument {name!r} ({hint}values: {', '.join(_VALUES)}; "
            f"raw readings: {', '.join(RAW_COUNTS)}; or a firmware.io.Inputs field)")


def _is_number(value: Any) -> bool:
    """A real number (numpy's too), not a bool: what a value or a duration of a test's is."""
    import numbers

    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _frame_names(names: "str | Collection[str]", name: str) -> set[str]:
    """The frames ``drop`` or ``corrupt`` (``name``) names: one, or a collection of them."""
    if isinstance(names, str):
        return {names}
    if not isinstance(names, Collection) or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{name}={names!r}: a frame's name or several (adc, wheel, rider, "
                         "target)")
    return set(names)


#: The frames the helper builds (``drop`` and ``corrupt`` take these names).
FRAME_NAMES = ("adc", "wheel", "rider", "target")


class _Link:
    """What a sender keeps for one receiving controller: the periods sent (they schedule
    RIDER_INPUT and SPEED_TARGET), each message's next alive counter and the Hall edges
    travelled (fractional)."""

    def __init__(self) -> None:
        self.steps = 0
        self.counters = dict.fromkeys(FRAME_NAMES, 0)
        self.edges = 0.0
        self.history: list[tuple[int, "Outputs"]] = []  # (period, outputs) of each step


class Step(NamedTuple):
    """One ``step`` of a controller, as ``Frames.history`` lists it."""

    t_s: float  # its period's time, the controller's first period at 0 (signals.csv's t_s)
    state: str  # the state it left the controller in, by name: "IDLE", "REGEN", ...
    faults: tuple[str, ...]  # the faults active after it, by name (empty: none)
    outputs: "Outputs"


def _fault_names(bits: int) -> tuple[str, ...]:
    from firmware import faults

    return tuple(name for bit, name in enumerate(faults.NAMES) if bits >> bit & 1)


# --- frames from physical values ----------------------------------------------------------------

class Frames:
    """Builds the controller's input frames from physical values, inverting its sensor chain.

    Currents in A (positive = discharging), voltages in V, speed in m/s, throttle and brake as the
    travel fraction 0..1 the controller should read *after* its deadband (a released throttle
    drives only past ``throttle_drive_hysteresis_counts`` more, about 0.01). A physical value
    goes out as the nearest whole count, so the controller reads it to within half a count
    (``battery_volts_per_count``, about 29 mV on the scooters: 34.0 V reads 33.99 V); to be on
    the right side of a threshold, give half a count more or less, or raw counts. Every frame
    gets the next alive counter of its message (0..14) and a good CRC flag; RIDER_INPUT
    arrives only every ``rider_cycle_steps`` periods (its DBC cycle), as from the plant, so
    lever values reach the controller within that many steps, not always on the first one.
    ``drop`` and ``corrupt`` name frames (``"adc"``, ``"wheel"``, ``"rider"``, ``"target"``,
    one or several) to leave out or to flag with a bad CRC. Raw readings
    (``brake_counts=3475``, ``hall_period_us=900``, ...) may stand in for the physical values,
    for tests on the counts themselves (see :meth:`inputs`).

    ``step(controller, **values)`` runs one period, ``run(controller, seconds, **values)``
    holds the values for a while, ``power_up(controller)`` steps with the throttle at rest
    until the safe-start interlock lets the controller into a driveable state;
    ``history(controller)`` lists every step so far (time, state, faults, outputs). One helper may
    drive several controllers: the periods sent, the alive counters and the Hall edges are
    kept per controller (``periods(controller)``), so each sees its own unbroken sequence.
    """

    def __init__(self, config: "FirmwareConfig", bank_fitted: bool = True) -> None:
        self.config = config
        self.bank_fitted = bank_fitted  # without a bank its divider reads 0 V
        self._target_every: Optional[int] = None  # SPEED_TARGET's DBC cycle in periods
        self._own = _Link()  # frames built for no controller in particular
        # id(controller) -> (the controller, its link), the controller kept so that its id is
        # not another's: keyed by id, a wrapper of the test's (a dataclass, which is
        # unhashable, or a class with __slots__, which takes no weak reference) is one too
        self._links: dict[int, tuple[Any, _Link]] = {}

    def _link(self, controller: "Optional[Controller]") -> _Link:
        """What is kept for ``controller``: anything with a callable ``step`` may be one."""
        # each helper that may refuse what a test gave hides its frame: pytest shows the
        # test's line and the message, not the helper's source
        __tracebackhide__ = True
        if controller is None:
            return self._own
        if not callable(getattr(controller, "step", None)):
            raise TypeError(f"frames: {controller!r} is not a controller (give the "
                            "firmware.controller.Controller the frames are for, or an object "
                            "with its step method)")
        return self._links.setdefault(id(controller), (controller, _Link()))[1]

    def periods(self, controller: "Optional[Controller]" = None) -> int:
        """Control periods of frames built for ``controller`` so far (without one: those
        ``inputs()`` and the frame methods built for no controller)."""
        __tracebackhide__ = True
        return self._link(controller).steps

    @property
    def battery_volts_per_count(self) -> float:
        """One count of the battery voltage reading, in V (the resolution of ``battery_v``)."""
        return self.battery_voltage_v(1)

    # -- physical value -> counts (the inverse of firmware.adc with this config) ---------------
    def _ads_counts(self, input_mv: float) -> int:
        c = self.config
        counts = round(input_mv * c.ads1015_full_scale_counts / c.ads1015_full_scale_mv)
        return max(0, min(c.ads1015_full_scale_counts - 1, counts))

    def bus_current_counts(self, current_a: float) -> int:
        c = self.config
        return self._ads_counts(c.bus_current_zero_mv + c.bus_current_polarity
                                * c.bus_current_sensitivity_mv_per_a * current_a)

    def bank_current_counts(self, current_a: float) -> int:
        c = self.config
        return self._ads_counts(c.bank_current_zero_mv + c.bank_current_polarity
                                * c.bank_current_sensitivity_mv_per_a * current_a)

    def battery_voltage_counts(self, voltage_v: float) -> int:
        c = self.config
        top, bottom = c.battery_divider_top_ohm, c.battery_divider_bottom_ohm
        return self._ads_counts(voltage_v * 1000.0 * bottom / (top + bottom))

    def battery_voltage_v(self, counts: int) -> float:
        """The battery voltage a divider reading stands for (the inverse of the above)."""
        c = self.config
        top, bottom = c.battery_divider_top_ohm, c.battery_divider_bottom_ohm
        input_mv = counts * c.ads1015_full_scale_mv / c.ads1015_full_scale_counts
        return input_mv / 1000.0 * (top + bottom) / bottom

    def bank_voltage_counts(self, voltage_v: float) -> int:
        c = self.config
        top, bottom = c.bank_divider_top_ohm, c.bank_divider_bottom_ohm
        return self._ads_counts(voltage_v * 1000.0 * bottom / (top + bottom))

    @staticmethod
    def _lever_counts(fraction: float, idle: int, full: int, deadband: float) -> int:
        f = min(1.0, max(0.0, fraction))
        travel = 0.0 if f == 0.0 else deadband + f * (1.0 - deadband)
        return math.ceil(idle + travel * (full - idle)) if f > 0.0 else idle

    def throttle_counts(self, fraction: float) -> int:
        c = self.config
        return self._lever_counts(fraction, c.throttle_idle_counts, c.throttle_full_counts,
                                  c.throttle_deadband)

    def brake_counts(self, fraction: float) -> int:
        c = self.config
        return self._lever_counts(fraction, c.brake_idle_counts, c.brake_full_counts,
                                  c.brake_deadband)

    def hall_period_us(self, speed_mps: float) -> int:
        """Hall edge period for a wheel speed; the standstill value at or near zero speed."""
        c = self.config
        standstill = c.hall_standstill_period_us
        if speed_mps <= 0.0:
            return standstill
        edges = c.motor_pole_pairs * c.hall_edges_per_erev
        circumference_um = 2.0 * math.pi * c.wheel_radius_m * 1e6 / c.gear_ratio  # per motor rev
        return max(1, min(standstill, round(circumference_um / (edges * speed_mps))))

    # -- frames --------------------------------------------------------------------------------
    def _counter(self, controller: "Optional[Controller]", name: str) -> int:
        __tracebackhide__ = True
        counters = self._link(controller).counters
        value = counters[name]
        from firmware.e2e import next_counter  # lazy: the plugin loads in every pytest run

        counters[name] = next_counter(value)
        return value

    # Each frame method takes the next alive counter of its message for ``controller`` (none
    # given: for no controller in particular).
    @property
    def resting_battery_v(self) -> float:
        """The battery voltage the frames give when none is: a resting pack at 3.8 V a cell
        (``cell_count`` x 3.8 V: 38 V on the 10S scooters, 49.4 V on the 13S go-kart)."""
        return RESTING_CELL_V * self.config.cell_count

    def adc(self, controller: "Optional[Controller]" = None, /, *,
            battery_v: Optional[float] = None, bus_current_a: float = 0.0,
            bank_v: Optional[float] = None, bank_current_a: float = 0.0,
            crc_ok: bool = True) -> "AdcFrame":
        """SENSOR_ADC; the battery voltage defaults to a resting pack's
        (``resting_battery_v``), the bank's to the battery's (passive parallel bank)."""
        __tracebackhide__ = True
        from firmware.io import AdcFrame

        if battery_v is None:
            battery_v = self.resting_battery_v
        if bank_v is None:
            bank_v = battery_v if self.bank_fitted else 0.0
        return AdcFrame(self._counter(controller, "adc"), crc_ok, self.bus_current_counts(bus_current_a),
                        self.battery_voltage_counts(battery_v), self.bank_voltage_counts(bank_v),
                        self.bank_current_counts(bank_current_a))

    def wheel(self, controller: "Optional[Controller]" = None, /, *, speed_mps: float = 0.0,
              crc_ok: bool = True) -> "WheelFrame":
        """WHEEL_SPEED, with the rolling edge count advanced by one control period of travel;
        a negative ``speed_mps`` rolls back: the period of its magnitude, HallReverse set."""
        __tracebackhide__ = True
        from firmware.io import WheelFrame

        c = self.config
        edges_per_m = (c.motor_pole_pairs * c.hall_edges_per_erev * c.gear_ratio
                       / (2.0 * math.pi * c.wheel_radius_m))
        link = self._link(controller)
        link.edges += abs(speed_mps) * c.control_period_s * edges_per_m
        return WheelFrame(self._counter(controller, "wheel"), crc_ok,
                          self.hall_period_us(abs(speed_mps)), int(link.edges) & 0xFF,
                          speed_mps < 0.0)

    def rider(self, controller: "Optional[Controller]" = None, /, *, throttle: float = 0.0,
              brake: float = 0.0, cruise: bool = False, kers_level: "int | str" = 0,
              crc_ok: bool = True) -> "RiderFrame":
        """RIDER_INPUT; ``kers_level`` 0 means the configured level, 1..3 weak..strong
        (a name such as ``"strong"`` is taken too, as the config spells it)."""
        __tracebackhide__ = True
        from firmware.io import RiderFrame
        from firmware.regen import kers_level_code

        if isinstance(kers_level, str):
            try:
                kers_level = kers_level_code(kers_level)
            except KeyError:
                raise ValueError(f"kers_level {kers_level!r}: expected 0..3 or weak, medium, "
                                 "strong") from None
        if isinstance(kers_level, bool) or not isinstance(kers_level, int) \
                or not 0 <= kers_level <= 3:
            raise ValueError(f"kers_level {kers_level!r}: expected 0..3 or weak, medium, strong")

        return RiderFrame(self._counter(controller, "rider"), crc_ok, self.throttle_counts(throttle),
                          self.brake_counts(brake), cruise, kers_level)

    def target(self, controller: "Optional[Controller]" = None, /, *,
               target_speed_mps: float, enable: bool = True,
               crc_ok: bool = True) -> "TargetFrame":
        """SPEED_TARGET: track ``target_speed_mps`` (``enable`` False: back to the rider)."""
        __tracebackhide__ = True
        from firmware.io import TargetFrame

        return TargetFrame(self._counter(controller, "target"), crc_ok, float(target_speed_mps), enable)

    def _target_due(self, link: _Link) -> bool:
        if self._target_every is None:
            from hil.codec import Codec  # lazy: cantools and the DBC only for a test that asks
            from hil.schedule import send_every

            self._target_every = send_every(Codec(), "SPEED_TARGET",
                                            self.config.control_period_s)
        return link.steps % self._target_every == 0

    def inputs(self, controller: "Optional[Controller]" = None, /, *,
               throttle: Optional[float] = None, brake: Optional[float] = None,
               speed_mps: Optional[float] = None, battery_v: Optional[float] = None,
               bus_current_a: Optional[float] = None, bank_v: Optional[float] = None,
               bank_current_a: Optional[float] = None, cruise: bool = False,
               kers_level: "int | str" = 0, target_speed_mps: Optional[float] = None,
               target_enable: bool = True, drop: "str | Collection[str]" = (),
               corrupt: "str | Collection[str]" = (), **fields: Any) -> "Inputs":
        """One control period's frames for ``controller`` (its own periods and alive
        counters; none given: for no controller in particular), as the CAN driver gives them.

        RIDER_INPUT is in only when due: every ``rider_cycle_steps`` periods (the first
        period's frames have it), so a lever value given to a single period may never reach the
        controller; hold it with ``run``. ``target_speed_mps`` sends SPEED_TARGET at its DBC
        cycle (20 ms), with its own alive counter, as a dashboard or test rig would
        (``target_enable=False``: the same frames handing control back to the rider); without
        it no SPEED_TARGET is sent, and ``drop``/``corrupt`` naming ``"target"`` is an error.

        Physical values default to a standing scooter at rest (``resting_battery_v``: 38 V on
        the scooters; no current, levers released); a negative ``speed_mps`` rolls back
        (WHEEL_SPEED's HallReverse set). A raw reading instead of a physical value, under its
        bench CSV name
        (``bus_current_counts``, ``battery_voltage_counts``, ``supercap_voltage_counts``,
        ``supercap_current_counts``, ``hall_period_us``, ``hall_edges``, ``throttle_counts``,
        ``brake_counts``), goes into its frame as given, alive counter and CRC flag kept; a
        value and its raw reading together are an error. Any other keyword that is an
        ``Inputs`` field is passed on as it is (e.g. ``temperature_c=60.0``, or
        ``adc_earlier=(self.adc(c), self.adc(c))``: frames a late step found queued before
        this step's own, built first so their counters come just before its), so inputs the
        core gains later are usable before this helper knows them."""
        __tracebackhide__ = True
        from firmware.io import Inputs

        given = {"throttle": throttle, "brake": brake, "speed_mps": speed_mps,
                 "battery_v": battery_v, "bus_current_a": bus_current_a, "bank_v": bank_v,
                 "bank_current_a": bank_current_a}
        raw = {name: fields.pop(name) for name in list(fields) if name in RAW_COUNTS}
        unknown = [name for name in fields
                   if name not in Inputs._fields or name in ("adc", "wheel", "rider")]
        if unknown:
            raise TypeError(_unexpected(unknown[0]))
        for name, reading in raw.items():
            value = RAW_COUNTS[name][1]
            if value is not None and given[value] is not None:
                raise ValueError(f"give {value} or {name}, not both")
            if not _is_number(reading) or not float(reading).is_integer():
                raise ValueError(f"{name}={reading!r}: a raw reading is a whole number of counts")
        for name, number in {**given, "target_speed_mps": target_speed_mps}.items():
            if number is not None and not _is_number(number):
                raise ValueError(f"{name}={number!r}: a number")
        drop, corrupt = _frame_names(drop, "drop"), _frame_names(corrupt, "corrupt")
        bad = (drop | corrupt) - set(FRAME_NAMES)
        if bad:
            raise ValueError(f"unknown frame {sorted(bad)[0]!r}: use adc, wheel, rider or "
                             "target")
        for name, names in (("drop", drop), ("corrupt", corrupt)):
            if "target" in names and target_speed_mps is None:
                raise ValueError(f"{name}='target' without target_speed_mps: no SPEED_TARGET "
                                 f"is sent to {name} (give target_speed_mps)")
        if target_speed_mps is not None and "target" in fields:
            raise ValueError("give target_speed_mps or target, not both")
        v = {name: 0.0 if value is None else value for name, value in given.items()}
        v["battery_v"] = self.resting_battery_v if battery_v is None else battery_v
        if "battery_voltage_counts" in raw and bank_v is None:
            # a passive bank sits at the battery's voltage: the one these counts stand for
            v["battery_v"] = self.battery_voltage_v(int(raw["battery_voltage_counts"]))
        link = self._link(controller)
        rider_due = link.steps % self.config.rider_cycle_steps == 0
        if target_speed_mps is not None and self._target_due(link) and "target" not in drop:
            fields["target"] = self.target(controller, target_speed_mps=target_speed_mps,
                                           enable=target_enable,
                                           crc_ok="target" not in corrupt)
        link.steps += 1
        wheel = None if "wheel" in drop else self.wheel(controller, speed_mps=v["speed_mps"],
                                                        crc_ok="wheel" not in corrupt)
        rider = None
        if rider_due and "rider" not in drop:
            rider = self.rider(controller, throttle=v["throttle"], brake=v["brake"],
                               cruise=cruise, kers_level=kers_level,
                               crc_ok="rider" not in corrupt)
        adc = None if "adc" in drop else self.adc(
            controller, battery_v=v["battery_v"], bus_current_a=v["bus_current_a"], bank_v=bank_v,
            bank_current_a=v["bank_current_a"], crc_ok="adc" not in corrupt)
        for name, value in raw.items():
            frame, _, field = RAW_COUNTS[name]
            if frame == "adc" and adc is not None:
                adc = adc._replace(**{field: int(value)})  # type: ignore[arg-type]
            elif frame == "wheel" and wheel is not None:
                wheel = wheel._replace(**{field: int(value)})  # type: ignore[arg-type]
            elif frame == "rider" and rider is not None:
                rider = rider._replace(**{field: int(value)})  # type: ignore[arg-type]
        return Inputs(adc=adc, wheel=wheel, rider=rider, **fields)

    def step(self, controller: "Controller", **values: Any) -> "Outputs":
        """One ``controller.step`` on its next period's frames for these values (see
        :meth:`inputs`: RIDER_INPUT, and so the levers, only every ``rider_cycle_steps``)."""
        __tracebackhide__ = True
        inputs = self.inputs(controller, **values)  # first: it refuses a non-controller
        link = self._link(controller)
        out = controller.step(inputs)
        link.history.append((link.steps - 1, out))
        return out

    def history(self, controller: "Controller") -> list[Step]:
        """Every ``step`` (``run`` and ``power_up`` step too) of ``controller`` so far, in
        order: each one's time, the state and faults it left, and its outputs, so that a test
        sees what a hold did between its first step and the last (``run`` gives the last)."""
        __tracebackhide__ = True
        from firmware import states

        period_s = self.config.control_period_s
        return [Step(round(period * period_s, 9), states.NAMES[out.state],
                     _fault_names(out.fault_bits), out)
                for period, out in self._link(controller).history]

    def _periods_in(self, seconds: float, name: str) -> int:
        """Control periods in a duration: the nearest whole number (a half rounded up, not to
        even as ``round`` does), at least one."""
        __tracebackhide__ = True
        if not _is_number(seconds) or not math.isfinite(seconds) or seconds <= 0:
            raise ValueError(f"{name}={seconds!r}: a duration in seconds, above zero")
        periods = seconds / self.config.control_period_s
        return max(1, math.floor(periods + 0.5 + 1e-9 * periods))  # 0.005 / 0.002: 2.5

    def run(self, controller: "Controller", seconds: float, **values: Any) -> "Outputs":
        """Hold these values for ``seconds`` (above zero) of control periods, the nearest
        whole number of them (a half rounded up) and at least one; the last step's outputs."""
        __tracebackhide__ = True
        out = None
        for _ in range(self._periods_in(seconds, "seconds")):
            out = self.step(controller, **values)
        assert out is not None
        return out

    def power_up(self, controller: "Controller", limit_s: float = 5.0, **values: Any) -> "Outputs":
        """Step with the throttle at rest (other values as given: the brake may be held) until
        the safe-start interlock lets the controller into a driveable state (IDLE, or REGEN
        with the brake held); its outputs then. AssertionError, naming the state and the
        active faults, if it is still in INIT or FAULT after ``limit_s`` or comes out with a
        fault active; ValueError for an open ``throttle``, which the interlock never clears,
        and for a ``limit_s`` shorter than the interlock's ``safe_start_zero_s``."""
        __tracebackhide__ = True
        from firmware import states

        throttle = values.get("throttle")
        if throttle is not None and throttle != 0.0:
            raise ValueError(f"power_up(throttle={throttle!r}): the safe-start interlock clears "
                             "only with the throttle at rest; open it after power_up")
        periods = self._periods_in(limit_s, "limit_s")
        zero_s = self.config.safe_start_zero_s
        if limit_s < zero_s:
            raise ValueError(f"power_up(limit_s={limit_s!r}): shorter than the firmware's "
                             f"safe_start_zero_s ({zero_s:g} s), the time the throttle must read "
                             "at rest before the controller leaves INIT")
        for _ in range(periods):
            out = self.step(controller, **values)
            if out.state not in (states.INIT, states.FAULT):
                break
        state = states.NAMES[out.state]
        active = _fault_names(out.fault_bits)
        if out.state in (states.INIT, states.FAULT):
            why = (f"active faults: {', '.join(active)}" if active else
                   "no fault active: the throttle never read at rest for the safe-start time "
                   "(raw counts given open?)")
            raise AssertionError(f"controller still in {state} after {limit_s:g} s at rest "
                                 f"({why})")
        if active:
            raise AssertionError(f"controller powered up into {state} with faults active: "
                                 f"{', '.join(active)}")
        return out


# --- closed-loop results -------------------------------------------------------------------------

class RunResult(NamedTuple):
    """A finished SIL or HIL run: ``summary`` as in summary.json, ``signals`` as columns of
    signals.csv (numpy arrays), ``out_dir`` the run folder (bus.log of a HIL run; run.png
    where the ride was asked to draw it, ``plot=True``)."""

    summary: dict[str, Any]
    signals: dict[str, Any]  # column name -> numpy float array, from signals.csv
    out_dir: Path

    @property
    def status(self) -> str:
        return str(self.summary.get("status"))


def read_signals(path: Path) -> dict[str, Any]:
    """signals.csv as {column: numpy float array}."""
    import numpy as np

    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        # An empty cell (target_speed_mps of a phase scenario) reads as NaN.
        rows = [[float(cell) if cell else math.nan for cell in row] for row in reader if row]
    table = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: table[:, i] for i, name in enumerate(header)}


def _interrupted(summary: dict[str, Any], taken_before: int) -> None:
    """A ride that a stop signal to this process ended (Ctrl-C, SIGTERM, SIGHUP: status
    "interrupted", its files closed and its nodes stopped) stops the test run as the signal
    does outside a ride (Ctrl-C: pytest's KeyboardInterrupt), not hand the test a result it
    goes on with. ``taken_before``: ``len(hil.interrupts.taken)`` before the ride (a signal
    Python's own handler raised for is not noted there: Ctrl-C)."""
    __tracebackhide__ = True
    import signal

    from hil.interrupts import take_as_before, taken

    if summary.get("status") != "interrupted":
        return
    came = taken[taken_before:]
    take_as_before(came[0] if came else signal.SIGINT)
    raise KeyboardInterrupt  # a signal this process ignores, which the ride took all the same


def _read_table(path: Path, summary: dict[str, Any]) -> dict[str, Any]:
    """A run's or replay's table as columns; a run that failed before writing it says how."""
    if not path.is_file():
        raise AssertionError(f"{path.parent.name}: the run wrote no {path.name}: "
                             f"{summary.get('status')}")
    return read_signals(path)


RunFn = Callable[..., RunResult]


class ReplayResult(NamedTuple):
    """A finished replay: ``summary`` as in its summary.json, ``rows`` as replay.csv columns
    (replayed and recorded commands, state, fault bits, match per step)."""

    summary: dict[str, Any]
    rows: dict[str, Any]
    out_dir: Path

    @property
    def status(self) -> str:
        return str(self.summary.get("status"))


Overrides = Union[Sequence[str], Mapping[str, Any]]


def _set_text(value: Any) -> str:
    """A Python value as ``--set`` spells it: true/false, and a tuple or list as a,b,c."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (tuple, list)):
        return ",".join(_set_text(item) for item in value)
    return str(value)


def _override_list(overrides: Any) -> tuple[str, ...]:
    """``--set`` items from a list of NAME=VALUE, one such string, or a {name: value} mapping;
    anything else is refused naming ``overrides`` (it was a TypeError from inside)."""
    from hil.errors import UserError

    if isinstance(overrides, str):
        return (overrides,)
    if isinstance(overrides, Mapping):
        return tuple(f"{name}={_set_text(value)}" for name, value in overrides.items())
    if not isinstance(overrides, Sequence):
        raise UserError(f"overrides={overrides!r}: a list of 'NAME=VALUE' texts or a "
                        "{name: value} dict")
    for i, item in enumerate(overrides):
        if not isinstance(item, str):
            raise UserError(f"overrides[{i}]={item!r}: expected a 'NAME=VALUE' text")
    return tuple(overrides)


#: A scenario or vehicle as a fixture takes it: a built-in's name, or a path as text or PathLike.
Ref = Union[str, "os.PathLike[str]"]


def _ref_text(ref: Any, name: str, what: str = "a built-in's name or a path") -> Any:
    """A path given as a ``pathlib.Path`` (any ``os.PathLike``) as the text the loaders take,
    text as it is; anything else is refused, naming the argument ``name`` (it was a TypeError
    from inside the loaders)."""
    from hil.errors import UserError

    if isinstance(ref, os.PathLike):
        return os.fsdecode(ref)
    if not isinstance(ref, str):
        raise UserError(f"{name}={ref!r}: {what} (text or a pathlib.Path)")
    return ref


def _as_written(overrides: Any, duration_s: Any = None, seed: Any = None,
                vehicle: Any = None) -> list[tuple[str, str]]:
    """(command line's spelling, the test's) of each argument a fixture passes on as an
    option: ``--set NAME=VALUE`` as ``overrides['NAME']=VALUE`` (a mapping's item) or
    ``overrides[0]='NAME=VALUE'`` (a list's), ``--duration`` as ``duration_s=``, ``--seed``
    as ``seed=``, ``--vehicle`` as ``vehicle=``; the longest first, so that one is never
    taken for the start of another (``--set a=1`` of ``--set a=10``)."""
    words = []
    if isinstance(overrides, Mapping):
        for (name, value), item in zip(overrides.items(), _override_list(overrides)):
            words.append((item, f"overrides[{name!r}]={value!r}"))
    elif isinstance(overrides, str):
        words.append((overrides, f"overrides={overrides!r}"))
    else:
        words += [(item, f"overrides[{i}]={item!r}") for i, item in enumerate(overrides)]
    words = [(f"--set {spelt}", said) for item, said in words
             for spelt in (repr(item), item)]  # parse_assignment's NAME=VALUE is quoted
    if duration_s is not None:
        words.append((f"--duration {duration_s!r}", f"duration_s={duration_s!r}"))
        if isinstance(duration_s, (int, float)):
            words.append((f"--duration {duration_s:g}", f"duration_s={duration_s!r}"))
    if seed is not None:
        words.append((f"--seed {seed}", f"seed={seed!r}"))
    if vehicle is not None:
        words.append((f"--vehicle {vehicle}", f"vehicle={vehicle!r}"))
    words.append(("--duration", "duration_s"))  # "give a shorter --duration"
    return sorted(words, key=lambda word: -len(word[0]))


def _spelt(words: list[tuple[str, str]]) -> Any:
    """A context in which a ``UserError`` names the fixture's arguments as the test wrote them
    (``words``: :func:`_as_written`), where the loaders' messages give the command line's."""
    import contextlib

    from hil.errors import UserError

    @contextlib.contextmanager
    def spelt() -> Any:
        try:
            yield
        except UserError as exc:
            message = exc.message
            for cli, said in words:
                message = message.replace(cli, said)
            if message == exc.message:
                raise
            raise UserError(message, exc.where, exc.field) from None

    return spelt()


def _scenario(scenario: Ref, duration_s: Optional[float], overrides: Any,
              seed: Optional[int]) -> tuple[Any, str]:
    from hil.scenario import load_scenario

    scenario, items = _ref_text(scenario, "scenario"), _override_list(overrides)
    with _spelt(_as_written(overrides, duration_s, seed)):
        loaded = load_scenario(scenario, items, duration_s, seed)
    ref = str(Path(scenario).resolve()) if Path(scenario).is_file() else scenario
    return loaded, ref


#: How the fixtures name the signals.csv rate in an error.
RECORD_HZ = "record_hz="


def _named(fn: Callable[..., Any], name: str) -> Callable[..., Any]:
    """The fixture's function under the fixture's name (a wrong keyword says ``sil()``)."""
    fn.__name__ = fn.__qualname__ = name
    return fn


# --- fixtures ------------------------------------------------------------------------------------

@pytest.fixture
def regen_vehicle(request: pytest.FixtureRequest) -> tuple[str, "Tree"]:
    """(name, parameter tree) of the vehicle preset for fw_config, controller, frames and
    plant: ``@pytest.mark.regen_vehicle("m365")``, else the ini option ``regen_hil_vehicle``,
    else m365-bench (sil, hil_run and replay ride their scenario's vehicle instead)."""
    marker = request.node.get_closest_marker(MARKER)
    if marker is None:
        return _ini_vehicle(request.config)
    return _marker_vehicle(marker, request.node)


def _marker_vehicle(marker: pytest.Mark, item: pytest.Item) -> tuple[str, "Tree"]:
    """The vehicle of a test's marker (a relative path beside the test's file, as the ini's
    is beside the ini); one it cannot load fails the test's setup in one line naming the
    marker and the test."""
    from hil.errors import UserError

    source = _marker_source(marker, item)
    if len(marker.args) != 1 or marker.kwargs:
        pytest.fail(f"{source}: takes one vehicle, a preset's name or a TOML path",
                    pytrace=False)
    try:
        return _given_vehicle(item.config, str(marker.args[0]), str(item.path))
    except UserError as exc:
        why = str(exc)
    pytest.fail(f"{source}: {why}", pytrace=False)  # out of the except: no chained report


def _marker_source(marker: pytest.Mark, item: pytest.Item) -> str:
    """The marker as the test wrote it, and the test."""
    said = ", ".join([*map(repr, marker.args), *(f"{k}={v!r}" for k, v in marker.kwargs.items())])
    return f"@pytest.mark.{MARKER}({said}) on {item.nodeid}"


def _firmware_vehicle(request: pytest.FixtureRequest, vehicle: tuple[str, "Tree"]) -> "Tree":
    """The tree of a vehicle that has the scooter firmware; a study preset (a plant layout of
    its own, with no firmware node) fails the test's setup in one line naming where it was
    chosen and what rides it."""
    import tomllib

    from hil.scenario import DATA, builtin_names

    name, tree = vehicle
    layout = tree.plant.layout
    if layout == "scooter":
        return tree
    marker = request.node.get_closest_marker(MARKER)
    source = (_marker_source(marker, request.node) if marker is not None
              else _ini_source(request.config))
    rides = [scenario for scenario in builtin_names("scenarios")
             if tomllib.loads((DATA / "scenarios" / f"{scenario}.toml").read_text(
                 encoding="utf-8")).get("vehicle") == name]
    example = ", ".join(f"sil({scenario!r})" for scenario in rides) or \
        "sil(a [[phase]] or profile scenario naming it)"
    pytest.fail(f"{source}: vehicle {name!r} rides its own {layout} study plant with no "
                f"firmware node, so it has no fw_config, controller, frames or plant (those "
                f"take a scooter-layout preset such as {DEFAULT_VEHICLE}); ride it with the "
                f"sil fixture, {example}, or its study with `regen-hil reproduce`",
                pytrace=False)


@pytest.fixture
def fw_config(request: pytest.FixtureRequest,
              regen_vehicle: tuple[str, "Tree"]) -> "FirmwareConfig":
    """The preset's ``firmware.config.FirmwareConfig`` (limits, sensor scaling, timing)."""
    return _firmware_vehicle(request, regen_vehicle).firmware


@pytest.fixture
def controller(fw_config: "FirmwareConfig") -> "Controller":
    """A fresh controller at power-up (state INIT) for ``fw_config``."""
    from firmware.controller import Controller

    return Controller(fw_config)


@pytest.fixture
def frames(fw_config: "FirmwareConfig", regen_vehicle: tuple[str, "Tree"]) -> Frames:
    """Input frames from physical values or raw readings for ``fw_config``, alive counters
    and CRC flags included (kept per controller): ``frames.power_up(controller)``, then
    ``frames.run(controller, seconds, throttle=0.5, speed_mps=4.0, ...)`` or
    ``frames.step(controller, brake_counts=3475, ...)`` (one period: the levers' RIDER_INPUT
    goes only every ``rider_cycle_steps``) give the controller's ``Outputs`` (see
    :class:`hil.pytest_plugin.Frames`)."""
    return Frames(fw_config, bank_fitted=regen_vehicle[1].plant.bank.enabled)


@pytest.fixture
def plant(request: pytest.FixtureRequest, regen_vehicle: tuple[str, "Tree"]) -> "Scooter":
    """The preset's scooter, battery, bank and sensors, seed 1, at rest."""
    from plant.scooter import Scooter

    return Scooter(_firmware_vehicle(request, regen_vehicle).plant, 1)


@pytest.fixture(scope="session")  # stateless: a module fixture may ride once
def sil(tmp_path_factory: pytest.TempPathFactory) -> RunFn:
    """``sil(scenario="m365-urban", duration_s=10, overrides=(), seed=None, record_hz=None,
    plot=False) -> RunResult``: plant and firmware in one process (frames still through the DBC
    codec), as `regen-hil sil`; a study preset's ``[[phase]]`` scenario rides its study plant.
    ``plot=True`` draws run.png into ``out_dir`` (a test reads figures: the plot, half a second to
    two a ride, is drawn only when asked for).
    ``overrides``: ``["firmware.kers_level=strong"]`` or ``{"firmware.kers_level": "strong"}``;
    ``duration_s=None`` rides the whole scenario; ``record_hz=None``: 100 Hz. The result has
    ``.summary`` (summary.json), ``.signals`` (signals.csv columns), ``.status``, ``.out_dir``.
    The vehicle is the scenario's (not ``regen_vehicle``'s)."""
    from hil import harness
    from hil.interrupts import taken

    def run(scenario: Ref = "m365-urban", duration_s: Optional[float] = 10.0,
            overrides: Overrides = (), seed: Optional[int] = None,
            record_hz: Optional[float] = None, plot: bool = False) -> RunResult:
        loaded, _ = _scenario(scenario, duration_s, overrides, seed)
        plan = harness.plan_sil(loaded, record_hz, option=RECORD_HZ, plot=plot)
        out = tmp_path_factory.mktemp("sil")
        before = len(taken)
        summary = harness.ride_sil(loaded, plan, out)
        _interrupted(summary, before)
        return RunResult(summary, _read_table(out / "signals.csv", summary), out)

    return _named(run, "sil")


MODES = ("lockstep", "realtime")

#: Set to 1, a machine without working multicast fails the tests that need the bus, with the
#: reason they would have been skipped for (CI sets it: a suite that skipped every HIL test
#: must not pass).
REQUIRE_BUS = "REGEN_HIL_REQUIRE_BUS"


def udp_multicast_channel() -> str:
    """A private udp_multicast channel that works here; where the machine has no multicast at
    all (a container without it), skips the test, or with ``REGEN_HIL_REQUIRE_BUS=1`` fails it."""
    from hil import bus
    from hil.errors import UserError

    try:
        channel = bus.private_channel("udp_multicast")
        bus.open_bus("udp_multicast", channel).shutdown()
    except UserError as exc:
        reason = f"no udp_multicast bus here: {exc}"
        if os.environ.get(REQUIRE_BUS) == "1":
            pytest.fail(f"{reason} ({REQUIRE_BUS}=1)", pytrace=False)
        pytest.skip(reason)
    return channel


@pytest.fixture(scope="session")  # stateless: a module fixture may ride once
def hil_run(tmp_path_factory: pytest.TempPathFactory) -> RunFn:
    """``hil_run(scenario="m365-urban", duration_s=10, overrides=(), seed=None, record_hz=None,
    mode="lockstep", plot=False) -> RunResult``: as ``sil`` (scooter presets only), but plant
    and firmware as two OS processes over python-can's ``udp_multicast`` (`regen-hil run`), on
    a private multicast group (IPv6, else IPv4); ``.out_dir`` holds its bus.log. Skips the test where
    this machine has no working multicast (fails it with ``REGEN_HIL_REQUIRE_BUS=1``)."""
    from hil import harness
    from hil.errors import UserError
    from hil.interrupts import taken
    from hil.recorder import record_rate_hz
    from hil.scenario import require_can_path

    def run(scenario: Ref = "m365-urban", duration_s: Optional[float] = 10.0,
            overrides: Overrides = (), seed: Optional[int] = None,
            record_hz: Optional[float] = None, mode: str = "lockstep",
            plot: bool = False) -> RunResult:
        if mode not in MODES:
            raise UserError(f"mode={mode!r}: choose {' or '.join(MODES)}")
        loaded, ref = _scenario(scenario, duration_s, overrides, seed)
        require_can_path(loaded)
        hz = record_rate_hz(record_hz, loaded.tree.firmware.control_period_s, RECORD_HZ)
        channel = udp_multicast_channel()
        out = tmp_path_factory.mktemp("hil")
        before = len(taken)
        summary = harness.run_hil(loaded, ref, "udp_multicast", channel, mode, out, hz,
                                  plot=plot)
        _interrupted(summary, before)
        return RunResult(summary, _read_table(out / "signals.csv", summary), out)

    return _named(run, "hil_run")


@pytest.fixture(scope="session")  # stateless: a module fixture may ride once
def replay(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., ReplayResult]:
    """``replay(recording, scenario=None, overrides=(), duration_s=None, vehicle=None,
    plot=False) -> ReplayResult``: a bus log (candump, ASC, BLF) or bench CSV fed to the
    firmware in this process, each ESC_CMD compared with the recorded one, as `regen-hil replay`: without
    ``scenario``, a run folder's summary.json beside the recording names the scenario, its
    vehicle (a ``--vehicle`` the run rode) and overrides (``overrides`` apply on top), else
    m365-urban; ``vehicle`` (a built-in's name or a vehicle TOML path) rides another. The result has ``.summary`` (``commands_compared``,
    ``commands_differing``, ...), ``.rows`` (replay.csv columns), ``.status``, ``.out_dir``
    (replay.png in it with ``plot=True``)."""
    from hil.interrupts import taken
    from hil.replay import check_duration, recorded_scenario, recorded_vehicle, target_column
    from hil.replay import replay as run_replay
    from hil.scenario import load_scenario, require_can_path

    def run(recording: Ref, scenario: Optional[Ref] = None, overrides: Overrides = (),
            duration_s: Optional[float] = None, vehicle: Optional[Ref] = None,
            plot: bool = False) -> ReplayResult:
        recording = Path(_ref_text(recording, "recording", "a bus log's or bench CSV's path"))
        scenario = None if scenario is None else _ref_text(scenario, "scenario")
        vehicle = None if vehicle is None else _ref_text(vehicle, "vehicle")
        items = _override_list(overrides)
        with _spelt(_as_written(overrides, vehicle=vehicle)):
            ref, items, beside = recorded_scenario(recording, scenario, items, flag="scenario=")
            if vehicle is None and beside is not None:
                vehicle = recorded_vehicle(beside)
            loaded = load_scenario(ref, items, vehicle=vehicle)
        require_can_path(loaded)
        with _spelt(_as_written((), duration_s)):  # as `regen-hil replay --duration` checks it
            check_duration(duration_s, loaded)
        target = target_column(recording, loaded)
        out = tmp_path_factory.mktemp("replay")
        before = len(taken)
        summary = run_replay(recording, loaded, out, duration_s=duration_s, target_column=target,
                             plot=plot)
        _interrupted(summary, before)
        return ReplayResult(summary, _read_table(out / "replay.csv", summary), out)

    return _named(run, "replay")
