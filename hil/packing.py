"""DBC signals packed into and out of a payload with integer operations, laid out once per
message from its cantools ``Message`` (cantools stays the model: no second DBC parser).

``Codec.encode`` and ``Codec.decode_signals`` spent a third of a SIL step in cantools'
``Message.encode`` / ``decode`` (bitstruct formats, a dict per call, a conversion call per
signal). A ``Layout`` holds each signal's field (shift and mask in the payload read as one
integer, signedness) and its conversion as cantools applies it, and gives the same bytes and
the same values, types included:

- scaled -> raw as cantools' conversions round it: ``round(value)`` (scale 1, offset 0),
  ``round((value - offset) / scale)`` (a non-integer scale or offset), and for an integer
  scale and offset the quotient where it divides exactly, else ``round((value - offset) /
  scale)`` (``LinearIntegerConversion``);
- raw -> scaled as ``raw * scale + offset`` (the raw int itself at scale 1, offset 0), choices
  not decoded;
- little endian (Intel) fields at ``start``, big endian (Motorola) ones from their most
  significant bit ``start`` in DBC sawtooth numbering.

``layout_of`` gives None for a message it does not lay out (multiplexed, a container, a float
signal, a conversion it does not know): the codec uses cantools for it. ``encode`` gives None
where cantools would raise (a signal missing, a raw value outside its field, a value it cannot
round), so that the caller asks cantools and gets its very error.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, NamedTuple, Optional

from cantools.database.conversion import (BaseConversion, IdentityConversion,
                                          LinearConversion, LinearIntegerConversion)

#: How a field's raw value is scaled: the cantools conversion each stands for.
IDENTITY, LINEAR, LINEAR_INTEGER = 0, 1, 2
_KINDS = {IdentityConversion: IDENTITY, LinearConversion: LINEAR,
          LinearIntegerConversion: LINEAR_INTEGER}


class Field(NamedTuple):
    """One signal's place in the payload read as an integer (``big``: big-endian bytes, for a
    Motorola signal; else little-endian bytes) and its conversion."""

    name: str
    big: bool
    shift: int  # the field's least significant bit in that integer
    mask: int  # (1 << length) - 1
    low: int  # the raw values the field holds: 0..mask, or two's complement if signed
    high: int
    kind: int  # IDENTITY, LINEAR or LINEAR_INTEGER
    scale: Any  # as cantools holds them: int or float
    offset: Any


class Layout(NamedTuple):
    """A message's fields, in the order cantools decodes them, and its packing functions."""

    length: int  # payload bytes
    fields: tuple[Field, ...]
    #: ``encode(values)``: the payload (a bytearray) of physical ``values`` (every field's;
    #: others are ignored) as cantools' ``Message.encode(values, scaling=True, strict=False)``
    #: gives it; None where cantools raises.
    encode: Callable[[Mapping[str, Any]], Optional[bytearray]]
    #: ``decode(data)``: the physical values of a payload of ``length`` bytes as cantools'
    #: ``Message.decode(data, decode_choices=False, scaling=True)`` gives them, in its order.
    decode: Callable[[bytes], dict[str, Any]]


def _field(signal: Any, length_bytes: int) -> Optional[Field]:
    conversion = signal.conversion
    if conversion.is_float or signal.length < 1:
        return None
    # A signal with a value table scales as the conversion without it (what cantools'
    # NamedSignalConversion delegates to when choices are not decoded).
    plain = BaseConversion.factory(scale=conversion.scale, offset=conversion.offset,
                                   choices=None, is_float=False)
    kind = _KINDS.get(type(plain))
    if kind is None:
        return None
    if signal.byte_order == "big_endian":
        msb = 8 * (signal.start // 8) + (7 - signal.start % 8)  # network bit number
        shift = 8 * length_bytes - msb - signal.length
        big = True
    else:
        shift = signal.start
        big = False
    if shift < 0 or shift + signal.length > 8 * length_bytes:
        return None
    mask = (1 << signal.length) - 1
    low, high = (-(1 << (signal.length - 1)), mask >> 1) if signal.is_signed else (0, mask)
    return Field(signal.name, big, shift, mask, low, high, kind, plain.scale, plain.offset)


def layout_of(message: Any) -> Optional[Layout]:
    """The layout of a cantools message, or None where cantools is to encode and decode it."""
    if message.is_container or message.is_multiplexed():
        return None
    fields = []
    for signal in message.signals:
        if signal.multiplexer_ids or signal.is_multiplexer:
            return None
        field = _field(signal, message.length)
        if field is None:
            return None
        fields.append(field)
    return Layout(message.length, tuple(fields), *_compile(message.length, tuple(fields)))


def _raw_source(field: Field, i: int) -> list[str]:
    """Lines setting ``r<i>`` to a field's raw value from ``values``, rounded as cantools
    rounds it (the conversions' ``numeric_scaled_to_raw``)."""
    value = f"values[{field.name!r}]"
    if field.kind == IDENTITY:
        # round() of an int is the int; int() makes a numpy integer one that shifts unwrapped
        return [f"v = {value}", f"r{i} = v if type(v) is int else int(round(v))"]
    if field.kind == LINEAR:
        return [f"r{i} = int(round(({value} - o{i}) / s{i}))"]
    return [f"d = {value} - o{i}", f"q, m = divmod(d, s{i})",  # exact where it divides
            f"r{i} = int(round(q if m == 0 else d / s{i}))"]


def _compile(length: int, fields: tuple[Field, ...]) -> tuple[Callable[..., Any], ...]:
    """The layout's ``encode(values)`` and ``decode(data)``, generated with each field's shift,
    mask and range as constants: a loop over the fields took as long as cantools."""
    names: dict[str, Any] = {"from_bytes": int.from_bytes}
    for i, field in enumerate(fields):
        names[f"s{i}"], names[f"o{i}"] = field.scale, field.offset
    has_big, has_little = any(f.big for f in fields), any(not f.big for f in fields)

    enc = ["def encode(values):"]
    if fields:  # (a message without signals, a sync frame say, has nothing to convert)
        enc += ["    try:"]
        enc += [f"        {line}" for i, f in enumerate(fields) for line in _raw_source(f, i)]
        enc += ["    except (KeyError, TypeError, ValueError, OverflowError, ZeroDivisionError):",
                "        return None"]
        checks = " and ".join(f"{f.low} <= r{i} <= {f.high}" for i, f in enumerate(fields))
        enc += [f"    if not ({checks}):", "        return None"]
    for word, big in (("big", True), ("little", False)):
        parts = [f"((r{i} & {f.mask}) << {f.shift})" for i, f in enumerate(fields)
                 if f.big == big]
        enc.append(f"    {word} = {' | '.join(parts) or '0'}")
    if has_big and has_little:
        enc.append(f"    big |= from_bytes(little.to_bytes({length}, 'little'), 'big')")
    enc.append(f"    return bytearray(big.to_bytes({length}, 'big'))" if has_big else
               f"    return bytearray(little.to_bytes({length}, 'little'))")

    dec = ["def decode(data):"]
    if has_little:
        dec.append("    little = from_bytes(data, 'little')")
    if has_big:
        dec.append("    big = from_bytes(data, 'big')")
    items = []
    for i, f in enumerate(fields):
        dec.append(f"    r{i} = ({'big' if f.big else 'little'} >> {f.shift}) & {f.mask}")
        if f.low < 0:
            dec.append(f"    if r{i} > {f.high}:")
            dec.append(f"        r{i} -= {f.mask + 1}")
        items.append(f"{f.name!r}: r{i}" if f.kind == IDENTITY else
                     f"{f.name!r}: r{i} * s{i} + o{i}")
    dec.append(f"    return {{{', '.join(items)}}}")

    exec("\n".join(enc + dec), names)  # noqa: S102 - source built above from ints and reprs
    return names["encode"], names["decode"]
