"""Numbers in the text the harness reads itself (profiles, recordings, ``--set`` and
``--vary`` values), as a program or a person writes them: not Python's wider literals."""

from __future__ import annotations

import re
from fractions import Fraction

_DECIMAL_INTEGER = re.compile(r"[+-]?[0-9]+")


def written_number(text: str) -> float:
    """``text`` as a number; ValueError for what is none, including ``1_0`` (Python's float()
    reads it as 10, no program writes it)."""
    if "_" in text:
        raise ValueError(text)
    return float(text)


def written_integer(text: str) -> int:
    """``text`` as a whole number in decimal digits; ValueError for what is none, including
    ``1_0`` and ``0x10`` (Python's ``int(text, 0)`` reads them as 10 and 16; no parameter is
    documented in hex, so none is read so)."""
    if not _DECIMAL_INTEGER.fullmatch(text):
        raise ValueError(text)
    return int(text)


def misread(text: str) -> str:
    """Why ``text``, which Python would read as a number, is refused as one ("" where it is
    no such number): an underscore (``80_0``, 800 to Python) or a hex, octal or binary
    prefix (``0x10``, 16)."""
    digits = text.strip()
    if "_" in digits:
        try:
            value = float(digits)
        except ValueError:
            return ""
        return f"an underscore in a number is refused (Python would read {digits} as {value:g})"
    if re.fullmatch(r"[+-]?0[xXoObB][0-9a-fA-F_]+", digits):
        try:
            value = int(digits, 0)
        except ValueError:
            return ""
        return f"numbers are decimal (Python would read {digits} as {value}; no parameter is in hex)"
    return ""


def written_exact(text: str) -> Fraction:
    """A finite number ``written_number`` reads, exactly as its decimal digits say: no binary
    rounding, so the difference of two large ones is what the file says (a clock at 1.8e9 s,
    Unix time, has floats 2.4e-7 s apart)."""
    written_number(text)  # what it refuses, this does
    return Fraction(text)


def decimal_of(value: float) -> Fraction:
    """A float as the shortest decimal that reads back as it (``repr``): a setting such as
    0.002 s as written, not its binary neighbour."""
    return Fraction(repr(value))
