"""Numbers in the text files the harness reads (profiles, recordings), as a program writes them."""

from __future__ import annotations


def written_number(text: str) -> float:
    """``text`` as a number; ValueError for what is none, including ``1_0`` (Python's float()
    reads it as 10, no program writes it)."""
    if "_" in text:
        raise ValueError(text)
    return float(text)
