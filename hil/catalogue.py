"""`regen-hil list`: the built-in scenarios, vehicles, speed profiles and studies, one line
each, with what each is (from the file's own leading comment or ``description``)."""

from __future__ import annotations

import importlib
import re
from pathlib import Path
from typing import Iterator

from .errors import UserError
from .scenario import (DATA, DEFAULT_SCENARIO, SUFFIX, builtin_names, load_profile,
                       load_scenario, load_vehicle)
from .studies import PRESETS, STUDIES

KINDS = ("scenarios", "vehicles", "profiles", "studies")
DEFAULT_VEHICLE = "m365-bench"


def first_sentence(text: str) -> str:
    """The first sentence of ``text`` (up to a full stop followed by a space or the end)."""
    text = " ".join(text.split())
    match = re.search(r"\.(\s|$)", text)
    return text[:match.start() + 1] if match else text


def leading_comment(text: str) -> str:
    """The comment lines a file starts with (``#`` stripped), joined."""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    return " ".join(lines)


def _about(kind: str, name: str, suffix: str) -> str:
    text = (DATA / kind / f"{name}{suffix}").read_text(encoding="utf-8")
    found = re.search(r'^description\s*=\s*"([^"]*)"', text, re.M)
    return first_sentence(found.group(1) if found else leading_comment(text))


def _rows(kind: str) -> Iterator[tuple[str, str, str]]:
    """(name, figures, what it is) per built-in of ``kind``."""
    if kind == "scenarios":
        for name in builtin_names(kind):
            s = load_scenario(name)
            ride = "profile" if s.profile else f"{len(s.phases)} phases"
            mark = " (default)" if name == DEFAULT_SCENARIO else ""
            yield (name + mark, f"{s.vehicle}, {s.duration_s:g} s, {ride}",
                   _about(kind, name, ".toml"))
    elif kind == "vehicles":
        for name in builtin_names(kind):
            _, tree = load_vehicle(name)
            mark = " (default)" if name == DEFAULT_VEHICLE else ""
            body = tree.plant.vehicle
            mass = (f"{body.mass_kg:g} kg + {body.rider_mass_kg:g} kg rider"
                    if body.rider_mass_kg
                    else f"{body.mass_kg:g} kg")  # the go-kart's 150 kg: with its driver
            about = _about(kind, name, ".toml")
            yield name + mark, f"{tree.plant.layout}, {mass}", about[:1].upper() + about[1:]
    elif kind == "profiles":
        for name in builtin_names(kind):
            p = load_profile(name)
            t, v = p.t_s, p.speed_mps
            km = sum(0.5 * (v[i] + v[i + 1]) * (t[i + 1] - t[i]) for i in range(len(t) - 1)) / 1e3
            about = _about(kind, name, ".csv").removeprefix(f"{name}: ")  # "udds: fastsim ..."
            yield name, f"{p.duration_s:g} s, {km:.2f} km, top {3.6 * max(v):.1f} km/h", about
    else:
        for study in STUDIES:
            doc = importlib.import_module(f"hil.studies.{study}").__doc__ or ""
            about = first_sentence(doc.split("\n\n")[0]).removeprefix(f"`{PRESETS[study]}`: ")
            about = re.sub(r" \(REFERENCE section \d+\)", "", about)  # the study's, not shipped
            yield study, f"vehicle {PRESETS[study]}", about[0].upper() + about[1:]


def format_paths(kinds: tuple[str, ...]) -> str:
    """The installed file of each built-in of ``kinds``, one absolute path a line (to copy
    one and edit it); studies are code, with no file to list."""
    if kinds == ("studies",):
        raise UserError("list studies --path: a study is code, not a file (its vehicle preset "
                        "is: `regen-hil list vehicles --path`)")
    return "\n".join(str(Path(str(DATA / kind / f"{name}{SUFFIX[kind]}")).resolve())
                     for kind in kinds if kind in SUFFIX for name in builtin_names(kind))


def format_list(kinds: tuple[str, ...]) -> str:
    blocks = []
    for kind in kinds:
        rows = list(_rows(kind))
        name_w = max(len(r[0]) for r in rows)
        fig_w = max(len(r[1]) for r in rows)
        use = {"scenarios": "--scenario NAME, or a scenario TOML's path",
               "vehicles": "vehicle = \"NAME\" in a scenario; regen-hil params NAME",
               "profiles": "profile = \"NAME\" in a scenario, or a CSV's path",
               "studies": "regen-hil reproduce NAME"}[kind]
        lines = [f"{kind} ({use}):"]
        lines += [f"  {n:<{name_w}}  {f:<{fig_w}}  {about}" for n, f, about in rows]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)
