"""Numbers in the text files the harness reads (profiles, recordings), as a program writes them."""

from __future__ import annotations

from fractions import Fraction


def written_number(text: str) -> float:
    """``text`` as a number; ValueError for what is none, including ``1_0`` (Python's float()
    reads it as 10, no program writes it)."""
    if "_" in text:
        raise ValueError(text)
    return float(text)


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
