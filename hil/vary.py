"""``--vary``: a sweep's parameters and their values, and the cases they make.

``NAME=V1,V2,...`` names a parameter and its values (a number's also as ``START:STOP:STEP``
ranges, a table's each in parentheses); the cases are the cartesian product of every
``--vary``'s values, each its ``--set`` list (the sweep's own ``--set`` first).
"""

from __future__ import annotations

import functools
import itertools
from typing import Any, NamedTuple, Optional, Sequence

from .errors import UserError
from .params import default_tree, iter_params, set_param


class Vary(NamedTuple):
    name: str
    values: tuple[str, ...]  # as given
    parsed: tuple[Any, ...] = ()  # as the parameter takes them (numbers as numbers)


class Case(NamedTuple):
    number: int  # its place in the sweep, from 0 (a field named index would hide tuple.index)
    values: tuple[str, ...]  # one per Vary, in order
    overrides: tuple[str, ...]  # the base --set, then NAME=VALUE per Vary


def parse_vary(items: Sequence[str], base: Sequence[str] = ()) -> list[Vary]:
    """``NAME=V1,V2,...`` arguments; UserError naming the bad one. ``base`` is the ``--set``
    list: a name both set and varied is an error (the varied value would silently win)."""
    set_names = {item.partition("=")[0].strip() for item in base}
    out: list[Vary] = []
    for item in items:
        name, eq, rest = item.partition("=")
        name = name.strip()
        if not eq or not name or not rest.strip():
            raise UserError(f"--vary {item!r}: expected NAME=V1,V2,... (comma-separated values)")
        values = _expand_ranges(item, name, _split_values(item, rest))
        if _is_table(name):
            bare = [v for v in values if v and not v.startswith(("(", "["))]
            if bare:
                raise UserError(f"--vary {item!r}: {name} is a table: give each value in "
                                f"parentheses, as `regen-hil params` prints it, e.g. "
                                f"{name}=\"(3200, 3460, 4200),(3300, 3500, 4200)\"")
        empty = [i for i, v in enumerate(values, 1) if not v]
        if empty:
            raise UserError(f"--vary {item!r}: value {empty[0]} of {len(values)} is empty "
                            "(a comma too many?)")
        if name in {v.name for v in out}:
            raise UserError(f"--vary {item!r}: {name} is varied twice")
        parsed = tuple(parsed_value(name, v) for v in values)
        for i, value in enumerate(parsed):  # 1800 and 1.8e3 are one value given twice
            if value in parsed[:i]:
                first = values[parsed.index(value)]
                same = "" if first == values[i] else f" ({values[i]} is {first})"
                raise UserError(f"--vary {item!r}: the value {first} is given twice{same}")
        if name in set_names:
            raise UserError(f"--vary {item!r}: {name} is also given with --set; vary it or set it")
        out.append(Vary(name, values, parsed))
    if not out:
        raise UserError("sweep: give at least one --vary NAME=V1,V2,...")
    return out


def _split_values(item: str, text: str) -> tuple[str, ...]:
    """``--vary``'s values: ``text`` split at the commas outside parentheses and brackets, so
    a table's value is one value (``(3200, 3460),(3300, 3500)`` is two)."""
    values, depth, start = [], 0, 0
    for i, char in enumerate(text):
        if char in "([":
            depth += 1
        elif char in ")]":
            depth -= 1
        elif char == "," and depth == 0:
            values.append(text[start:i].strip())
            start = i + 1
        if depth < 0:
            break
    if depth != 0:
        raise UserError(f"--vary {item!r}: unbalanced parentheses or brackets")
    return tuple(values + [text[start:].strip()])


#: Values a START:STOP:STEP range of --vary may give, at most (a typo's step of 1e-9 made a
#: billion of them before the case count could be refused).
RANGE_VALUES_UP_TO = 100_000


def _expand_ranges(item: str, name: str, values: Sequence[str]) -> tuple[str, ...]:
    """``values`` with each ``START:STOP:STEP`` given as the values it ranges over: START,
    START + STEP, ... up to STOP, STOP included where it lands on a step, in exact decimal
    arithmetic (``0:0.3:0.1`` is 0, 0.1, 0.2, 0.3, as written). A number parameter's only;
    UserError for a range of none (a zero step, or one leading away from STOP)."""
    import decimal

    from .numbers import written_number

    out: list[str] = []
    for value in values:
        parts = value.split(":")
        if len(parts) not in (2, 3) or value.startswith(("(", "[")):
            out.append(value)
            continue
        kind = _param_type(name)
        if len(parts) == 2:
            if kind in ("int", "float"):
                raise UserError(f"--vary {item!r}: {value} is no range: a range is "
                                f"START:STOP:STEP, with its step (e.g. {value}:1)")
            out.append(value)
            continue
        if kind not in ("int", "float"):
            if kind is None:  # no parameter: the cases' check names it
                out.append(value)
                continue
            raise UserError(f"--vary {item!r}: START:STOP:STEP ranges are for number "
                            f"parameters; {name} is a {kind} parameter")
        try:
            for part in parts:
                written_number(part.strip())
            with decimal.localcontext() as ctx:
                ctx.prec = 60
                start, stop, step = (decimal.Decimal(p.strip()) for p in parts)
                if not all(x.is_finite() for x in (start, stop, step)):
                    raise ValueError(value)
                count = 0 if step == 0 else int(((stop - start) / step).to_integral_value(
                    rounding=decimal.ROUND_FLOOR)) + 1
                if count > RANGE_VALUES_UP_TO:
                    many = f"{count:,}" if count < 10**12 else f"about {float(count):.1e}"
                    raise UserError(f"--vary {item!r}: {value} is {many} values, more than "
                                    f"{RANGE_VALUES_UP_TO:,} (a step too small?)")
                ranged = [start + i * step for i in range(count)]
        except (ValueError, decimal.InvalidOperation):
            raise UserError(f"--vary {item!r}: {value!r} is no START:STOP:STEP range of "
                            "numbers") from None
        if count < 1:
            raise UserError(f"--vary {item!r}: {value} ranges over no value (the step "
                            + ("is 0" if step == 0 else f"{step} leads from {start} away from {stop}") + ")")
        if kind == "int":
            fraction = next((x for x in ranged if x != x.to_integral_value()), None)
            if fraction is not None:
                raise UserError(f"--vary {item!r}: {value} gives {_plain_decimal(fraction)}, "
                                f"but {name} takes whole numbers (give a whole START and STEP)")
        out.extend(_plain_decimal(x) for x in ranged)
    return tuple(out)


def _plain_decimal(x: Any) -> str:
    """A Decimal as a --vary value is written: ``10``, ``0.3``, ``-2.5`` (no exponent)."""
    if x == x.to_integral_value():
        return str(int(x))
    return format(x.normalize(), "f")


def _param_type(name: str) -> Optional[str]:
    """Parameter ``name``'s type name (``iter_params``: int, float, str, bool, a tuple's), or
    None where ``name`` is no parameter."""
    return next((p.type_name for p in iter_params(default_tree()) if p.name == name), None)


def _is_table(name: str) -> bool:
    """True where ``name`` is a table parameter (a tuple, such as firmware.cell_ocv_mv)."""
    return any(p.name == name and isinstance(p.value, tuple) for p in iter_params(default_tree()))


def parsed_value(name: str, text: str) -> Any:
    """``text`` as parameter ``name`` takes it (``set_param``: 1.8e3 and 1800.0 the same
    number, a tuple as a list), or the text itself where ``name`` is no parameter or refuses it
    (the cases' check names that)."""
    try:
        value: Any = functools.reduce(getattr, name.split("."), set_param(default_tree(), name,
                                                                          text))
    except (UserError, AttributeError, ValueError, OverflowError):
        return text
    return list(value) if isinstance(value, tuple) else value


def make_cases(varies: Sequence[Vary], base: tuple[str, ...] = ()) -> list[Case]:
    combos = itertools.product(*(v.values for v in varies))
    return [Case(i, values, base + tuple(f"{v.name}={x}" for v, x in zip(varies, values)))
            for i, values in enumerate(combos)]


def _parsed(varies: Sequence[Vary], case: Case) -> list[Any]:
    """``case``'s varied values as the parameters take them (:func:`parsed_value`)."""
    return [v.parsed[v.values.index(x)] if v.parsed else x for v, x in zip(varies, case.values)]


def describe(varies: Sequence[Vary], case: Case) -> str:
    """The case by its varied values (NAME=VALUE, ...), or by its label where nothing is
    varied (split-report's strategies)."""
    if not varies:
        return ", ".join(case.values)
    return ", ".join(f"{v.name}={x}" for v, x in zip(varies, case.values))
