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

from typing import Any, Mapping, NamedTuple, Optional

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
    """A message's fields, in the order cantools decodes them."""

    length: int  # payload bytes
    fields: tuple[Field, ...]
    has_big: bool
    has_little: bool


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
    return Layout(message.length, tuple(fields), any(f.big for f in fields),
                  any(not f.big for f in fields))


def encode(layout: Layout, values: Mapping[str, Any]) -> Optional[bytearray]:
    """The payload of physical ``values`` (every field's; others are ignored), as cantools'
    ``Message.encode(values, scaling=True, strict=False)`` gives it; None where cantools
    raises."""
    little = big = 0
    try:
        for name, is_big, shift, mask, low, high, kind, scale, offset in layout.fields:
            value = values[name]
            if kind == IDENTITY:
                raw = round(value)
            elif kind == LINEAR:
                raw = round((value - offset) / scale)
            else:
                shifted = value - offset
                quotient, remainder = divmod(shifted, scale)
                raw = round(quotient if remainder == 0 else shifted / scale)
            raw = int(raw)  # a numpy integer as a Python one: no wrap when shifted
            if not low <= raw <= high:
                return None
            if is_big:
                big |= (raw & mask) << shift
            else:
                little |= (raw & mask) << shift
    except (KeyError, TypeError, ValueError, OverflowError, ZeroDivisionError):
        return None
    if not layout.has_big:
        return bytearray(little.to_bytes(layout.length, "little"))
    if layout.has_little:
        big |= int.from_bytes(little.to_bytes(layout.length, "little"), "big")
    return bytearray(big.to_bytes(layout.length, "big"))


def decode(layout: Layout, data: bytes) -> dict[str, Any]:
    """Physical values of a payload of the layout's length, as cantools'
    ``Message.decode(data, decode_choices=False, scaling=True)`` gives them."""
    little = int.from_bytes(data, "little") if layout.has_little else 0
    big = int.from_bytes(data, "big") if layout.has_big else 0
    out: dict[str, Any] = {}
    for name, is_big, shift, mask, low, high, kind, scale, offset in layout.fields:
        raw = ((big if is_big else little) >> shift) & mask
        if raw > high:  # a signed field's negative value
            raw -= mask + 1
        out[name] = raw if kind == IDENTITY else raw * scale + offset
    return out
