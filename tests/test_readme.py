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
