"""The README's contents line links every section, in order, by GitHub's anchors."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_contents_line_links_every_section_in_order():
    text = README.read_text(encoding="utf-8")
    contents = " ".join(text.split("Contents: ", 1)[1].split("\n\n", 1)[0].split("\n"))
    heads = re.findall(r"^## (.+)$", text, re.M)
    links = re.findall(r"\[([^\]]+)\]\(#([^)]+)\)", contents)
    assert [" ".join(t.split()) for t, _ in links] == heads
    assert [a for _, a in links] == [re.sub(r"[^a-z0-9 -]", "", h.lower()).replace(" ", "-")
                                     for h in heads]


def test_a_length_shorter_than_one_step_is_refused_as_the_readme_says(tmp_path):
    """README said such a length "rides the nearest, one at least"; --duration 0.0019 was
    refused (shorter than one step)."""
    import pytest

    from hil.errors import UserError
    from hil.scenario import load_scenario

    text = " ".join(README.read_text(encoding="utf-8").split())
    assert "one shorter than a single step, e.g. `--duration 0.0019` at 2 ms, is refused" in text
    with pytest.raises(UserError, match="shorter than one step"):
        load_scenario("m365-urban", duration_s=0.0019)


def _section(text, heading):
    return text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]


def test_tests_and_benchmarks_names_every_top_level_test_file_and_folder():
    """The section did not name tests/test_readme.py."""
    text = _section(README.read_text(encoding="utf-8"), "Tests and benchmarks")
    tests = README.parent / "tests"
    named = [f"tests/{p.name}" + ("/" if p.is_dir() else "") for p in sorted(tests.iterdir())
             if (p.is_dir() and any(p.glob("test_*.py"))) or p.name.startswith("test_")]
    named += [f"tests/benchmarks/{p.name}" for p in sorted(tests.glob("benchmarks/bench_*.py"))]
    assert [n for n in named if f"`{n}`" not in text and f"`python {n}" not in text] == []


def test_the_signals_row_points_to_where_a_study_rides_columns_are():
    """What a run writes gave only the scooter's columns for signals.csv, with no word that a
    study ride writes others."""
    text = README.read_text(encoding="utf-8")
    row = [line for line in _section(text, "What a run writes").splitlines()
           if line.startswith("| `signals.csv` |")][0]
    assert ("listed under \"Reproducing the published studies\" (\"A study layout's "
            "`signals.csv` has these columns\")") in row
    assert "A study layout's `signals.csv` has these columns" in _section(
        text, "Reproducing the published studies")


def test_the_commands_table_names_every_option_of_every_command():
    """The Commands table's replay row had no --bus-log, which `regen-hil replay --help` lists."""
    import argparse

    from hil.cli import build_parser

    def commands(parser):
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        return subs[0].choices if subs else {}

    rows = [line.split(" | ")[0] for line in _section(README.read_text(encoding="utf-8"),
                                                      "Commands").splitlines()
            if line.startswith("| `regen-hil ")]
    missing = {}
    for name, parser in commands(build_parser()).items():
        subs = {f"{name} {k}": v for k, v in commands(parser).items()} or {name: parser}
        for full, sub in subs.items():
            usage = f"`regen-hil {name if name == 'node' else full}"  # one row for both nodes
            row = [r for r in rows if usage in r]
            assert row, f"no row for regen-hil {full}"
            options = [o for a in sub._actions if a.help != argparse.SUPPRESS
                       for o in a.option_strings if o.startswith("--") and o != "--help"]
            if [o for o in options if o not in row[0]]:
                missing[full] = [o for o in options if o not in row[0]]
    assert missing == {}


def test_every_key_a_summary_json_holds_is_named_in_the_readme(tmp_path):
    """summary.json had keys the README never named (frames_received, frames_logged, bus_log,
    command_timeout_s, figures_note, the energies and maxima; a study ride's layout; a replay's
    kind, log_channel, commands_matching, ...), so a script could not tell what they hold."""
    import json

    from hil.cli import main

    text = README.read_text(encoding="utf-8")
    rides = {"What a run writes": [
        ["sil", "--vehicle", "m365", "--bus-log"],
        ["run", "--interface", "virtual"]],
        "Reproducing the published studies": [["sil", "--scenario", "ev-throttle-brake"]]}
    unnamed = {}
    for heading, commands in rides.items():
        for n, args in enumerate(commands):
            out = tmp_path / f"{heading[:4]}{n}"
            assert main([*args, "--duration", "0.2", "--out", str(out), "--no-progress",
                         "--no-plot"]) == 0
            summary = json.loads((out / "summary.json").read_text())
            named = _section(text, heading) + _section(text, "What a run writes")
            unnamed[" ".join(args)] = [k for k in summary if f"`{k}`" not in named]
    out = tmp_path / "replay"
    assert main(["replay", str(tmp_path / "What1" / "bus.log"), "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    named = _section(text, "Replaying a recording") + _section(text, "What a run writes")
    unnamed["replay"] = [k for k in summary if f"`{k}`" not in named]
    assert unnamed == {c: [] for c in unnamed}, unnamed
