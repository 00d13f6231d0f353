"""The parameter tree: every tunable of the firmware and the plant under one dotted name.

The model is the two config records themselves (``firmware.config.FirmwareConfig`` and
``plant.config.PlantConfig``, nested NamedTuples with defaults and a ``DOCS`` table); this module
is the one layer that lists them, sets them by dotted name from TOML tables or ``--set NAME=VALUE``
strings, and type-checks what it sets.
"""

from __future__ import annotations

import functools
import math
import re
import typing
from typing import Any, Callable, Iterator, NamedTuple, Optional, Sequence

from firmware import config as fw_config
from firmware.split import DCDC_MODES
from plant import config as plant_config

from .errors import UserError, close_match
from .numbers import misread, written_integer, written_number

if typing.TYPE_CHECKING:
    from .codec import Codec


class Param(NamedTuple):
    name: str  # dotted, e.g. "plant.vehicle.mass_kg"
    value: Any
    type_name: str
    unit: str
    doc: str


class Tree(NamedTuple):
    """A vehicle's complete configuration."""

    firmware: fw_config.FirmwareConfig
    plant: plant_config.PlantConfig


_DOCS = {"firmware": fw_config.DOCS, "plant": plant_config.DOCS}


def default_tree() -> Tree:
    return Tree(firmware=fw_config.FirmwareConfig(), plant=plant_config.PlantConfig())


def _is_record(value: Any) -> bool:
    return isinstance(value, tuple) and hasattr(value, "_fields")


def _hints(record: tuple[Any, ...]) -> dict[str, Any]:  # a config record (a NamedTuple)
    return _type_hints(type(record))


@functools.lru_cache(maxsize=None)
def _type_hints(record_type: type) -> dict[str, Any]:
    """A record type's field types, resolved once (a sweep's check set 10 parameters per case,
    and resolving them was a third of its time). Read, never changed."""
    return typing.get_type_hints(record_type)


def _type_name(hint: Any) -> str:
    if hint in (int, float, bool, str):
        return hint.__name__
    origin = typing.get_origin(hint)
    if origin is tuple:
        args = typing.get_args(hint)
        return f"tuple[{args[0].__name__}, ...]" if args else "tuple"
    return str(hint)


def iter_params(tree: Tree) -> Iterator[Param]:
    """Every leaf of the tree, in declaration order, with its unit and meaning."""

    def walk(record: Any, prefix: str, root: str, rel: str) -> Iterator[Param]:
        hints = _hints(record)
        for field in record._fields:
            value = getattr(record, field)
            name = f"{prefix}.{field}"
            relname = f"{rel}.{field}" if rel else field
            if _is_record(value):
                yield from walk(value, name, root, relname)
            else:
                unit, doc = _DOCS[root].get(relname, ("", ""))
                yield Param(name, value, _type_name(hints[field]), unit, doc)

    for root in Tree._fields:
        yield from walk(getattr(tree, root), root, root, "")


class NotFinite(UserError):
    """A number that is NaN or infinite (the right type, the wrong value)."""


class Misread(UserError):
    """Text Python would read as another number (``80_0``, ``0x10``): refused, said why."""


def _convert(name: str, hint: Any, value: Any, parse_text: bool = True) -> Any:
    """Check ``value`` against ``hint``; with ``parse_text``, a string (from ``--set``) is
    parsed as the type (a string parameter's value may be quoted, as ``params`` prints it). A
    TOML file's values come typed and are only checked (``"4.4"`` is not a number there; TOML's
    own ``1_0`` and ``0x10`` are its syntax). Floats must be finite; text is read as a profile's
    numbers are (``hil.numbers``: decimal, no underscore)."""
    text = parse_text and isinstance(value, str)
    if hint is bool:
        if isinstance(value, bool):
            return value
        if text and value.lower() in ("true", "1", "yes", "on"):
            return True
        if text and value.lower() in ("false", "0", "no", "off"):
            return False
    elif hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if text:
            try:
                return written_integer(value)
            except ValueError:
                pass
    elif hint is float:
        number = None
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                number = float(value)
            except OverflowError:  # an integer too large for a float
                number = math.inf
        elif text:
            try:
                number = written_number(value)
            except ValueError:
                pass
        if number is not None:
            if not math.isfinite(number):
                raise NotFinite(f"{name} must be a finite number, got {value!r}", field=name)
            return number
    elif hint is str:
        if text and len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"":
            return value[1:-1]  # quoted as `regen-hil params` prints it ('medium')
        if isinstance(value, str):
            return value
    elif typing.get_origin(hint) is tuple:
        (elem,) = typing.get_args(hint)[:1]
        items = _table_items(value) if text else value
        if isinstance(items, (list, tuple)):
            try:
                return tuple(_convert(name, elem, item.strip() if isinstance(item, str) else item,
                                      parse_text) for item in items)
            except (NotFinite, Misread):
                raise
            except UserError:
                pass  # an element of the wrong type: the tuple's type is what to name
    form = " (values separated by commas, e.g. 1,2,3)" if typing.get_origin(hint) is tuple else ""
    why = misread(value) if text and hint in (int, float) else ""
    if why:
        raise Misread(f"{name}: {value!r}: {why}", field=name)
    raise UserError(f"wrong type for {name}: expected {_type_name(hint)}{form}, got {value!r}",
                    field=name)


def _table_items(text: str) -> list[str]:
    """A table's values from ``--set`` text: ``3200,3460`` as it is written there, or
    ``(3200, 3460)`` / ``[3200, 3460]`` as ``regen-hil params`` prints it (and TOML writes it)."""
    text = text.strip()
    for start, end in ("()", "[]"):
        if text.startswith(start) and text.endswith(end):
            text = text[1:-1]
            break
    return text.split(",")


#: Supervision times once counted in control periods, now in seconds (a count meant another
#: time at every period): the old name says what to write instead.
RENAMED = {"firmware.comm_fault_resume_steps": "firmware.comm_fault_resume_s",
           "firmware.target_timeout_steps": "firmware.target_timeout_s",
           "firmware.rider_timeout_margin_steps": "firmware.rider_timeout_margin_s"}


def _unknown(tree: Tree, name: str, where: str) -> UserError:
    """An unknown parameter's error, with the known name it most likely misspells."""
    near = close_match(name, (p.name for p in iter_params(tree)))
    hint = f"did you mean {near}? " if near else ""
    return UserError(f"unknown parameter {name!r} ({hint}{where})", field=name)


def _set_in(record: Any, path: list[str], full: str, value: Any, parse_text: bool,
            tree: Tree) -> Any:
    field = path[0]
    if full in RENAMED:
        raise UserError(f"unknown parameter {full!r}: it is {RENAMED[full]} now, in seconds "
                        f"(steps x firmware.control_period_s, 0.002 s by default)", field=full)
    if not _is_record(record) or field not in record._fields:
        raise _unknown(tree, full, "see `regen-hil params`")
    current = getattr(record, field)
    if len(path) == 1:
        if _is_record(current):
            raise UserError(f"{full!r} is a section, not a parameter", field=full)
        new = _convert(full, _hints(record)[field], value, parse_text)
    else:
        new = _set_in(current, path[1:], full, value, parse_text, tree)
    return record._replace(**{field: new})


def set_param(tree: Tree, name: str, value: Any, parse_text: bool = True) -> Tree:
    """Return ``tree`` with the dotted parameter ``name`` set to ``value`` (type-checked; a
    string is parsed as the parameter's type unless ``parse_text`` is false, as for TOML)."""
    parts = name.split(".")
    if parts[0] not in Tree._fields or len(parts) < 2:
        raise _unknown(tree, name, "names start with firmware. or plant.")
    return _set_in(tree, parts, name, value, parse_text, tree)


def leaves(table: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """The (dotted name, value) pairs of nested TOML tables (``[plant.battery]
    capacity_ah = 4.4`` gives ``("plant.battery.capacity_ah", 4.4)``)."""
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            yield from leaves(value, name)
        else:
            yield name, value


def parse_assignment(text: str) -> tuple[str, str]:
    """Split a ``--set NAME=VALUE`` argument."""
    if "=" not in text:
        raise UserError(f"--set {text!r}: expected NAME=VALUE")
    name, value = text.split("=", 1)
    return name.strip(), value.strip()


def refuse_repeated(assignments: Sequence[str]) -> None:
    """A parameter given twice in ``--set`` with two values is refused, naming both (the last
    silently won, where [set] and --vary refuse a name given twice). The same value twice
    (``1800`` and ``1.8e3`` too) is let be: nothing is lost, and a script may repeat one."""
    first: dict[str, str] = {}
    for assignment in assignments:
        name, value = parse_assignment(assignment)
        if name in first and not _same_value(name, first[name], value):
            raise UserError(f"--set {name} is given twice, as {first[name]} and as {value}: "
                            "give it once", field=name)
        first.setdefault(name, value)


def _same_value(name: str, a: str, b: str) -> bool:
    """True where texts ``a`` and ``b`` are one value of parameter ``name`` (as it parses
    them; the same text where it parses neither)."""
    if a == b:
        return True
    try:
        tree_a, tree_b = set_param(default_tree(), name, a), set_param(default_tree(), name, b)
    except UserError:
        return False
    return tree_a == tree_b


_NAMED = re.compile(r"\b(?:firmware|plant)(?:\.\w+)+")


@functools.lru_cache(maxsize=1)
def _check_command_range(fw: fw_config.FirmwareConfig, codec: "Codec") -> None:
    """A current limit beyond what ESC_CMD can carry is clamped by the codec, silently: the
    go-kart's 142 A full throttle went out as 100 A. Refused instead, naming the signal."""
    checks = [("max_drive_current_a", fw.max_drive_current_a, "MotorCurrentCmd"),
              ("max_regen_current_a", fw.max_regen_current_a, "MotorCurrentCmd")]
    if fw.split_mode in DCDC_MODES:
        checks.append(("dcdc_current_limit_a", fw.dcdc_current_limit_a, "SupercapCurrentCmd"))
    for name, value, signal in checks:
        low, high = codec.signal_range("ESC_CMD", signal)
        reach = min(abs(low), abs(high))
        if value > reach:
            raise UserError(f"firmware.{name} {value:g} A is beyond what ESC_CMD.{signal} "
                            f"carries ({low:g}..{high:g} A in the DBC): the command would be "
                            f"clamped to {reach:g} A", field=f"firmware.{name}")


def _period_settings(tree: Tree, codec: "Codec", period_s: float) -> list[str]:
    """The settings that make ``period_s`` ride with the other parameters as set: the period
    and, where it needs another, ``rider_cycle_steps``; [] if it does not ride so (another
    check refuses it, e.g. ``plant.step_s`` does not divide it)."""
    rider = max(1, round(codec.cycle_s["RIDER_INPUT"] / period_s))
    fw = tree.firmware._replace(control_period_s=period_s, rider_cycle_steps=rider)
    try:
        validate(Tree(fw, tree.plant))
    except UserError:
        return []
    return [f"firmware.control_period_s={period_s:g}"] + (
        [f"firmware.rider_cycle_steps={rider}"] if rider != tree.firmware.rider_cycle_steps
        else [])


def _check_period_divides(tree: Tree, codec: "Codec") -> None:
    """The control period must divide each cyclic frame's DBC cycle (else it goes at another
    rate). Checked before the firmware's own checks too: a period the bus cannot ride is the
    error to hear first, not what it does to a time counted in its periods."""
    from . import schedule

    fw = tree.firmware
    cycles = codec.cycle_s
    period_s = fw.control_period_s
    cyclic = [name for name in ("RIDER_INPUT", "SPEED_TARGET", "FW_STATUS")
              if not schedule.divides(period_s, cycles[name])]
    if cyclic:
        name = cyclic[0]
        every = schedule.send_every(codec, name, period_s)
        fits = [" with ".join(settings) for settings in schedule.fitting_periods_s(
            (cycles[n] for n in ("RIDER_INPUT", "SPEED_TARGET", "FW_STATUS")), period_s,
            lambda p: _period_settings(tree, codec, p))]
        raise UserError(
            f"firmware.control_period_s {period_s:g} s does not divide {name}'s "
            f"{cycles[name] * 1000:g} ms DBC cycle: it would go every "
            + ("period" if every == 1 else f"{every} periods")
            + f" ({every * period_s * 1000:g} ms) instead"
            + (f"; use a period that divides it, e.g. {' or '.join(fits)}" if fits else ""),
            field="firmware.control_period_s")


def _check_frame_timing(tree: Tree, codec: "Codec") -> None:
    """The firmware's supervision counts control periods; the plant sends each cyclic frame at
    its DBC cycle time. Where the two disagree every RIDER_INPUT (or SPEED_TARGET) timed out:
    the scooter never left INIT, and the ride still said completed. A period that does not
    divide a frame's cycle sent it at another rate (RIDER_INPUT every 8 ms at 4 ms), and one
    whose every-period frames do not fit the bus pushed bus.log's stamps past their period.
    The periods it suggests instead ride as suggested (``_period_settings``)."""
    from . import schedule

    _check_period_divides(tree, codec)
    fw = tree.firmware
    cycles = codec.cycle_s
    period_s = fw.control_period_s
    load = schedule.load_pct(codec.db.messages, period_s)
    if load > 100.0:
        every_period = [codec.messages[n] for n in schedule.EVERY_PERIOD]
        rest = schedule.load_pct([m for m in codec.db.messages if m.name not in
                                  schedule.EVERY_PERIOD], period_s)
        from .recorder import BITRATE_BPS, frame_bits

        per_period_s = sum(frame_bits(m.length) for m in every_period) / BITRATE_BPS
        shortest_s = per_period_s / max(1e-9, 1.0 - rest / 100.0)
        raise UserError(
            f"firmware.control_period_s {period_s:g} s: {', '.join(schedule.EVERY_PERIOD)} "
            f"every period and the other frames at their cycles need {load:.0f} % of the "
            f"{BITRATE_BPS // 1000} kbit/s bus; the frames fit at a period of "
            f"{shortest_s * 1000:.2f} ms or more", field="firmware.control_period_s")
    rider_every = max(1, round(cycles["RIDER_INPUT"] / period_s))
    if fw.rider_cycle_steps != rider_every:
        raise UserError(
            f"firmware.rider_cycle_steps {fw.rider_cycle_steps} does not match RIDER_INPUT's "
            f"{cycles['RIDER_INPUT'] * 1000:g} ms DBC cycle at firmware.control_period_s "
            f"{period_s:g} s ({rider_every} periods): every frame would time out; set "
            f"firmware.rider_cycle_steps={rider_every}", field="firmware.rider_cycle_steps")
    target_every = max(1, round(cycles["SPEED_TARGET"] / period_s))
    if fw_config.periods(fw.target_timeout_s, period_s) <= target_every:
        raise UserError(
            f"firmware.target_timeout_s {fw.target_timeout_s:g} s is not longer than "
            f"SPEED_TARGET's {cycles['SPEED_TARGET'] * 1000:g} ms DBC cycle (in whole "
            f"periods of {period_s:g} s): a tracked target would time out between frames; "
            f"set it above {cycles['SPEED_TARGET']:g} s",
            field="firmware.target_timeout_s")


def _dividing_step_s(plant: plant_config.PlantConfig, period_s: float) -> float:
    """A plant step to suggest for ``period_s``: the largest round one (1, 2, 2.5 or 5 times a
    power of ten) no longer than ``plant.step_s`` that divides the period and that the plant's
    checks accept (0.5 ms at 2.5 ms, not 0.833333 ms); else the longest whole share of the
    period no longer than ``plant.step_s``."""
    top = math.floor(math.log10(plant.step_s))
    for exponent in range(top, top - 8, -1):
        for mantissa in ("5", "2.5", "2", "1"):
            step_s = float(f"{mantissa}e{exponent}")
            steps = period_s / step_s
            if step_s > plant.step_s * (1.0 + 1e-9) or round(steps) < 1 or \
                    abs(steps - round(steps)) > 1e-6 * steps:
                continue
            try:
                plant_config.validate(plant._replace(step_s=step_s))
            except ValueError:
                continue
            return step_s
    return period_s / max(1, math.ceil(period_s / plant.step_s - 1e-6))


def dbc_codec() -> Callable[[], "Codec"]:
    """The codec of the project's DBC, built on the first call and the same one on every call
    after: one for all of a check's uses (a build took 6 ms, most of it compiling each
    message's packing; a sweep's check built three a case). cantools is imported only at that
    first call (a study plant's check needs none)."""

    @functools.cache
    def build() -> "Codec":
        from .codec import Codec

        return Codec()

    return build


def validate(tree: Tree, codec: Optional[Callable[[], "Codec"]] = None) -> None:
    """Cross-field checks of both records; raises UserError naming the parameter (its
    ``field``: the first dotted name in the message). ``codec``: where the scooter checks
    take the DBC's codec (:func:`dbc_codec`, a fresh one if None; a sweep's check passes
    one for all its cases)."""
    codec = codec or dbc_codec()
    period_s = tree.firmware.control_period_s
    if tree.plant.layout == "scooter" and math.isfinite(period_s) and period_s > 0.0:
        _check_period_divides(tree, codec())  # before what the period does to other times
    for module, record in ((fw_config, tree.firmware), (plant_config, tree.plant)):
        check = getattr(module, "validate", None)
        if check is not None:
            try:
                check(record)
            except ValueError as exc:
                message = str(exc).replace("FirmwareConfig.", "firmware.")
                named = _NAMED.search(message)
                raise UserError(message, field=named.group(0) if named else "") from None
    # The scooter plant (the bus nodes') runs a whole number of steps per control period; the
    # study layouts step the firmware's laws once per plant step, so the period is not theirs.
    period_s, step_s = tree.firmware.control_period_s, tree.plant.step_s
    steps = period_s / step_s  # both > 0: checked above
    if tree.plant.layout == "scooter" and (
            round(steps) < 1 or abs(steps - round(steps)) > 1e-6 * steps):
        raise UserError(f"plant.step_s {step_s:g} s does not divide firmware.control_period_s "
                        f"{period_s:g} s: each control period runs a whole number of plant steps "
                        f"(else the plant's clock runs fast or slow); use e.g. "
                        f"{_dividing_step_s(tree.plant, period_s):g} s", field="plant.step_s")
    if tree.plant.layout == "scooter":  # the bus nodes' frames (cantools: loaded only here)
        _check_frame_timing(tree, codec())
        _check_command_range(tree.firmware, codec())
    split, bank = tree.firmware.split_mode, tree.plant.bank
    if tree.plant.layout == "scooter" and not bank.enabled and split != "passive":
        raise UserError(f"firmware.split_mode {split!r} needs the ionistor bank, and "
                        "plant.bank.enabled is false (its bank faults would trip every "
                        "period): use 'passive' on a bankless scooter, or set "
                        "plant.bank.enabled=true too", field="firmware.split_mode")
    if bank.enabled and (split in DCDC_MODES) != (bank.coupling == "dcdc"):
        need = "plant.bank.coupling=dcdc" if split in DCDC_MODES else \
            "a passive bank (plant.bank.coupling=passive)"
        raise UserError(f"firmware.split_mode {split!r} needs {need}; plant.bank.coupling is "
                        f"{bank.coupling!r} (a mismatch leaves the bank idle)",
                        field="firmware.split_mode")
