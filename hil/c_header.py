"""C pack/unpack code for the DBC, from cantools' own C generator.

What a real controller links against: one struct per message, ``<db>_<message>_pack`` /
``_unpack`` and per-signal ``_encode`` / ``_decode`` / ``_is_in_range`` functions, and the frame
ids, lengths and cycle times as defines. This module only chooses the names and writes the files;
the code generation is cantools' (``cantools generate_c_source --use-round`` does the same from
the shell), except that the encoders round with C's ``rint()`` instead of ``round()`` (link with
``-lm``): to the nearest raw value and an exact half to even, as cantools' Python encoder does
(Python's ``round()``), where ``round()`` takes a half away from zero; and that each integer
signal's encoder first clamps its value to the DBC's range, as the Python codec does (NaN encodes
as 0, clamped too).
"""

from __future__ import annotations

import math
import os
import re
import secrets
from pathlib import Path
from typing import NamedTuple, Optional, Union

import cantools
from cantools.database.can.c_source import camel_to_snake_case, generate

from .codec import DBC_PATH
from .errors import UserError


#: The E2E profile 1 helpers every frame of this bus needs (CRC in byte 0, alive counter in
#: byte 1), hand-written C beside the generated code; a test checks them against firmware/e2e.py.
E2E_FILES = ("e2e_p01.h", "e2e_p01.c")
E2E_DIR = Path(__file__).resolve().parent / "data" / "c"


class CSource(NamedTuple):
    """The files written: the header, the source that includes it, and the E2E helpers."""

    database_name: str  # prefix of every define, struct and function, e.g. "scooter"
    header: Path
    source: Path
    e2e_header: Path
    e2e_source: Path

    @property
    def paths(self) -> tuple[Path, ...]:
        return (self.header, self.source, self.e2e_header, self.e2e_source)


#: cantools' comment on each ``_is_in_phys_range``, which the clamping encoders make untrue.
_PHYS_RANGE_ADVICE = """\
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
"""
_PHYS_RANGE_CLAMPED = """\
 * An integer signal's _encode() clamps a value outside this range to it (NaN to 0,
 * clamped too): use this to tell such a value before encoding it.
"""


def _clamp_encoders(source: str, db: cantools.database.can.Database, name: str) -> str:
    """Make each integer signal's ``_encode`` clamp its value to the DBC's [min|max] (and to
    what the raw field holds) before scaling, as ``hil.codec.Codec.encode`` does; NaN becomes 0,
    then clamped. cantools' encoder converts whatever it gets: 451 A went out as -204.36 A (a
    drive command as regen), 41 m/s as 0.04 m/s, and a value beyond the C type or NaN is
    undefined behaviour (the conversion of a double to an integer that cannot hold it)."""
    for message in db.messages:
        for signal in message.signals:
            if signal.conversion.is_float:
                continue
            low, high = signal.minimum, signal.maximum
            raw_low, raw_high = _field_ends(signal)
            low = raw_low if low is None else max(low, raw_low)
            high = raw_high if high is None else min(high, raw_high)
            clamp = "    if (isnan(value)) {\n        value = 0.0;\n    }\n"
            for op, end in (("<", low), (">", high)):
                if end is not None:
                    clamp += (f"    if (value {op} {float(end)!r}) {{\n"
                              f"        value = {float(end)!r};\n    }}\n")
            head = (f"{name}_{camel_to_snake_case(message.name)}_"
                    f"{camel_to_snake_case(signal.name)}_encode(double value)\n{{\n")
            assert source.count(head) == 1, head
            source = source.replace(head, head + clamp)
    return source


def _field_ends(signal: cantools.database.can.Signal) -> tuple[float, float]:
    """The lowest and highest physical values an integer signal's encoder takes into its raw
    field: the field's ends, each moved in by as few doubles as it takes for the encoder's
    ``rint((value - offset) / scale)`` to give a raw value the field holds. A field's top is no
    double past 53 bits (2**64 - 1 rounds to 2**64, beyond uint64_t: undefined behaviour), and
    with a scale such as 0.7 the end of a wide field came back one raw step past it (2**52 in
    52 bits, packed as 0)."""
    from .dbc_check import raw_ends

    ends = raw_ends(signal)
    scale, offset = float(signal.scale), float(signal.offset)

    def held(value: float) -> bool:
        raw = (value - offset) / scale
        return math.isfinite(raw) and ends[0] <= round(raw) <= ends[1]

    found = []
    for raw, other in (ends, ends[::-1]):
        value, inward = float(raw) * scale + offset, float(other) * scale + offset
        while not held(value) and value != inward:  # (an end past the doubles: the largest)
            value = math.nextafter(value, inward)
        found.append(value)
    return min(found), max(found)


def database_name(dbc_path: Union[str, Path]) -> str:
    """C prefix for a DBC file, as ``cantools generate_c_source`` derives it (file stem)."""
    return camel_to_snake_case(Path(dbc_path).stem)


def write_c_source(out_dir: Union[str, Path], dbc_path: Optional[Union[str, Path]] = None,
                   force: bool = False) -> CSource:
    """Write ``<name>.h`` and ``<name>.c`` for the DBC into ``out_dir`` (created if missing),
    and the E2E profile 1 helpers ``e2e_p01.h`` / ``e2e_p01.c`` (CRC and alive counter).

    The DBC must pass ``regen-hil dbc check`` first (:func:`hil.dbc_check.check`): C code for a
    frame of 99 bytes, two frames with one id or no frames at all would compile and be wrong.
    An existing file of those names is replaced only with ``force``. The files are written to
    temporary names first and renamed into place, so a failure leaves no half file and no new
    file next to an old one.

    Raises UserError (one line, nothing written) when ``out_dir`` cannot be a folder, a file
    would be replaced without ``force``, or the DBC has a problem (the first one, ``FILE:LINE:
    text``, and how many more ``regen-hil dbc check`` lists).
    """
    from .dbc_check import usable_database

    path = Path(dbc_path) if dbc_path is not None else DBC_PATH
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UserError("not a folder; give a folder to write the C files into", str(out))
    name = database_name(path)
    if not re.fullmatch(r"[A-Za-z_]\w*", name, re.ASCII):
        raise UserError(f"a DBC named {path.name} gives the C prefix {name}, which is no C "
                        f"identifier (its #include guard and functions would not compile); "
                        f"rename it", str(path))
    header_name, source_name = f"{name}.h", f"{name}.c"
    if header_name in E2E_FILES or source_name in E2E_FILES:
        raise UserError(f"a DBC named {path.name} would write over the E2E helpers "
                        f"{' and '.join(E2E_FILES)}; rename it", str(path))
    names = (header_name, source_name) + E2E_FILES
    if not force:
        existing = [out / n for n in names if (out / n).exists() or (out / n).is_symlink()]
        if existing:
            one = len(existing) == 1
            raise UserError(f"{'already exists' if one else 'already exist'}; give --force to "
                            f"replace {'it' if one else 'them'}",
                            ", ".join(str(p) for p in existing))
    db = usable_database(path, "; no C files written")
    # Floating point on (signals are scaled), bit fields off, double, packers and unpackers for
    # every message (no node filter), as `cantools generate_c_source` defaults to; but encoders
    # that round (`--use-round`): its default truncates, so 4.18 A became 417 counts of 0.01 A
    # where cantools and this project's codec send 418.
    header, source, _fuzzer, _makefile = generate(
        db, name, header_name, source_name, f"{name}_fuzzer.c", use_round=True)
    # C's round() takes an exact half away from zero, Python's (cantools' encoder) to even: 77.25 %
    # (154.5 steps of 0.5 %) went out as 155 from C and 154 from Python, an ADC average of
    # 1082.5 counts as 1083 and 1082. rint() in the default rounding mode rounds a half to even.
    source = source.replace("(round(", "(rint(")
    source = _clamp_encoders(source, db, name)
    header = header.replace(_PHYS_RANGE_ADVICE, _PHYS_RANGE_CLAMPED)
    created = not out.exists()
    temps: list[Path] = []
    try:
        out.mkdir(parents=True, exist_ok=True)
        texts = [header, source] + [(E2E_DIR / n).read_text(encoding="utf-8") for n in E2E_FILES]
        for file_name, text in zip(names, texts):
            temp = out / f".{file_name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
            # os.open, not mkstemp: the file gets the usual mode (0666 less the umask), not 0600.
            fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            temps.append(temp)
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
        for temp, file_name in zip(temps, names):
            os.replace(temp, out / file_name)
    except OSError as exc:
        for temp in temps:
            temp.unlink(missing_ok=True)
        if created:
            try:
                out.rmdir()
            except OSError:
                pass
        raise UserError(f"cannot write the C files: {exc.strerror or exc}", str(out)) from None
    return CSource(name, *(out / n for n in names))
