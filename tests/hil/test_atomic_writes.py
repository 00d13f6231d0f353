"""Summaries and figures are replaced whole or not at all: a failure mid-write keeps the old file."""

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from hil.recorder import write_json, write_png  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _figure():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    return fig


def test_a_figure_is_written_as_png_and_closed(tmp_path):
    fig = _figure()
    write_png(fig, tmp_path / "run.png", dpi=40)
    assert (tmp_path / "run.png").read_bytes().startswith(PNG_MAGIC)
    assert not plt.fignum_exists(fig.number)
    assert [p.name for p in tmp_path.iterdir()] == ["run.png"]


def test_a_draw_that_fails_midway_keeps_the_old_figure_and_leaves_no_temporary(tmp_path):
    png = tmp_path / "run.png"
    write_png(_figure(), png, dpi=40)
    old = png.read_bytes()
    fig = _figure()

    def half_then_fail(fname, **kwargs):
        with open(fname, "wb") as f:
            f.write(PNG_MAGIC + b"half an image")
        raise KeyboardInterrupt

    fig.savefig = half_then_fail
    with pytest.raises(KeyboardInterrupt):
        write_png(fig, png, dpi=40)
    assert png.read_bytes() == old
    assert [p.name for p in tmp_path.iterdir()] == ["run.png"]
    assert not plt.fignum_exists(fig.number)


def test_json_is_replaced_whole(tmp_path):
    path = tmp_path / "summary.json"
    write_json(path, {"status": "running"})
    write_json(path, {"status": "completed", "steps": 3})
    assert json.loads(path.read_text()) == {"status": "completed", "steps": 3}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_json_that_cannot_be_written_keeps_the_old_file_leaves_no_temporary_and_names_it(
        tmp_path, monkeypatch):
    """A full disk mid-write: the old summary stays whole, no 0-byte ``.tmp`` is left behind
    (there used to be one per report), and the error names the file."""
    import errno
    import pathlib

    path = tmp_path / "summary.json"
    write_json(path, {"status": "completed"})

    def half_then_full(self, text, *args, **kwargs):
        with open(self, "w") as f:
            f.write(text[: len(text) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pathlib.Path, "write_text", half_then_full)
    with pytest.raises(OSError) as caught:
        write_json(path, {"status": "failed", "steps": 3})
    assert caught.value.errno == errno.ENOSPC and caught.value.filename == str(path)
    assert json.loads(path.read_text()) == {"status": "completed"}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]
