"""The one error type users see: a one-line message, exit status 2."""

import re


class UserError(Exception):
    """Bad input from the user (file, parameter, option). The CLI prints it on one line, exits 2."""

    def __init__(self, message: str, where: str = "", field: str = "") -> None:
        self.where = where
        self.message = message
        self.field = field  # the parameter or field the message is about, when there is one
        super().__init__(f"{where}: {message}" if where else message)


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
