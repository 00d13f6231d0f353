"""The one error type users see: a one-line message, exit status 2."""

import difflib
import re
from typing import Iterable, Optional


class UserError(Exception):
    """Bad input from the user (file, parameter, option). The CLI prints it on one line, exits 2."""

    def __init__(self, message: str, where: str = "", field: str = "") -> None:
        self.where = where
        self.message = message
        self.field = field  # the parameter or field the message is about, when there is one
        super().__init__(f"{where}: {message}" if where else message)


def utf8_text(data: bytes, path: object) -> str:
    """``data``, a file's bytes, as text (a UTF-8 byte-order mark dropped); bytes that are not
    UTF-8 are a UserError at ``path``'s line, naming the byte and its column."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line_start = data.rfind(b"\n", 0, exc.start) + 1
        line = data.count(b"\n", 0, exc.start) + 1
        raise UserError(f"not UTF-8 text: byte 0x{data[exc.start]:02x} at column "
                        f"{exc.start - line_start + 1}", f"{path}:{line}") from None


def line_of(text: str, needle: str) -> int:
    """1-based number of the line of ``text`` where ``needle`` is defined (0 if nowhere): the
    first line assigning it as a TOML key (``needle =``, ``"needle" =``) or opening it as a table
    (``[needle]``, ``[[needle]]``), else the first line outside a comment that mentions it, else
    any line that does."""
    lines = text.split("\n")
    key = re.compile(r'^\s*(?:"%s"|%s)\s*=|^\s*\[\[?\s*%s\s*\]\]?' % (
        re.escape(needle), re.escape(needle), re.escape(needle)))
    for number, line in enumerate(lines, start=1):
        if key.match(line):
            return number
    for number, line in enumerate(lines, start=1):
        if needle in line.split("#", 1)[0]:
            return number
    for number, line in enumerate(lines, start=1):
        if needle in line:
            return number
    return 0


def close_match(word: str, known: Iterable[str], cutoff: float = 0.8,
                fold_case: bool = False) -> Optional[str]:
    """The one of ``known`` that ``word`` most likely misspells (difflib's similarity at least
    ``cutoff``; with ``fold_case`` letters' case is ignored), None if none is that close: for
    an error's or a note's "did you mean ...?"."""
    by_key = {(k.lower() if fold_case else k): k for k in known}
    said = word.lower() if fold_case else word
    # a name with its unit left out (plant.rider.kp for kp_per_mps: names carry their units)
    # is that name, however unlike the rest of it looks to difflib (it offered ki_per_m)
    stems = [k for k in by_key if k.startswith(said + "_")]
    if stems:
        return by_key[min(stems, key=lambda k: (len(k), k))]
    near = difflib.get_close_matches(said, list(by_key), n=1, cutoff=cutoff)
    return by_key[near[0]] if near else None
