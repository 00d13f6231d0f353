"""One PNG per study: the series its run recorded (``common.add_trace``), one subplot per panel.

Simulated lines are solid, the same case simulated another way dotted, what the simulation
follows (a reference, a target) thin dashed, and the published figures black-edged: a dashed
horizontal line at a published value, or markers at published points. Matplotlib with the Agg
backend, as ``hil.report.write_plot``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..recorder import write_png

_PUBLISHED_NOTE = "published figures: dashed lines and black-edged markers / hatched bars"


def write_study_figure(traces: dict[str, Any], png: Path, title: str = "",
                       ncols: int = 2) -> bool:
    """Draw ``traces`` (panel title -> panel) into ``png``; False (nothing written) when empty."""
    panels = [(name, p) for name, p in traces.items() if p["lines"]]
    if not panels:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncols = max(1, min(ncols, len(panels)))
    nrows = math.ceil(len(panels) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(7.0 * ncols, 4.0 * nrows + 0.6),
                             constrained_layout=True, squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (name, panel) in zip(axes.flat, panels):
        _draw_panel(ax, name, panel, colours)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(f"{title}\n{_PUBLISHED_NOTE}", fontsize=12)
    write_png(fig, png, dpi=80)
    return True


def _draw_panel(ax: Any, name: str, panel: dict[str, Any], colours: list[str]) -> None:
    lines = panel["lines"]
    # Simulated lines (and bars) take the colours in turn, by group (their label without one);
    # reference and published lines take their group's colour, grey or black without a group.
    keys = [_key(line) for line in lines if line["kind"] in ("line", "alt", "bar")]
    keys += [line["group"] for line in lines if line["group"] is not None]
    colour = {k: colours[i % len(colours)] for i, k in enumerate(dict.fromkeys(keys))}
    if any(line["kind"] in ("bar", "published_bar") for line in lines):
        _draw_bars(ax, lines, colour)
    else:
        for line in lines:
            kind = line["kind"]
            plain = "black" if kind == "published" else "grey"
            grouped = kind in ("line", "alt") or line["group"] is not None
            c = colour.get(_key(line), plain) if grouped else plain
            if kind == "published" and line["x"] is None:
                ax.axhline(line["y"], color=c, ls="--", lw=1.2, label=line["label"])
            elif kind == "published":
                ax.plot(line["x"], line["y"], ls="none", marker="o", ms=8, mfc=c, mec="black",
                        mew=1.2, label=line["label"], zorder=5)
            elif kind == "reference" and line["x"] is None:
                ax.axhline(line["y"], color=c, ls="--", lw=1.0, label=line["label"])
            elif kind == "reference":
                ax.plot(line["x"], line["y"], ls="--", lw=1.0, color=c, label=line["label"])
            elif kind == "alt":
                ax.plot(line["x"], line["y"], ls=":", lw=1.8, color=c, label=line["label"])
            else:  # a short series is a few computed points: mark them
                ax.plot(line["x"], line["y"], lw=1.4, color=c, label=line["label"],
                        marker="." if len(line["x"]) <= 12 else None)
        ax.grid(True, lw=0.4, alpha=0.6)
    if panel.get("xlim"):
        ax.set_xlim(*panel["xlim"])
    if panel.get("ylim"):
        ax.set_ylim(*panel["ylim"])
    if panel.get("note"):  # on the title's second line, clear of the data
        ax.set_title(name + "\n", fontsize=10)
        ax.text(0.5, 1.012, panel["note"], transform=ax.transAxes, fontsize=8.5,
                color="dimgrey", ha="center", va="bottom")
    else:
        ax.set_title(name, fontsize=10)
    ax.set_xlabel(panel["xlabel"])
    ax.set_ylabel(panel["ylabel"])
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(fontsize=7.5, loc="best", framealpha=0.85)


def _key(line: dict[str, Any]) -> str:
    return line["label"] if line["group"] is None else line["group"]


def _draw_bars(ax: Any, lines: list[dict[str, Any]], colour: dict[str, str]) -> None:
    """Grouped bars: categories along x, one bar per series in each."""
    series = [line for line in lines if line["kind"] in ("bar", "published_bar")]
    cats = list(dict.fromkeys(c for line in series for c in line["x"]))
    width = 0.8 / len(series)
    for k, line in enumerate(series):
        pos = [cats.index(c) - 0.4 + width * (k + 0.5) for c in line["x"]]
        published = line["kind"] == "published_bar"
        bars = ax.bar(pos, line["y"], width * 0.95, label=line["label"],
                      color="white" if published else colour.get(_key(line), "grey"),
                      edgecolor="black" if published else "none", hatch="//" if published else None)
        ax.bar_label(bars, fmt="%.3g", fontsize=7, padding=1)
    ax.set_xticks(range(len(cats)), cats)
    ax.margins(y=0.12)
    ax.grid(True, axis="y", lw=0.4, alpha=0.6)
