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
