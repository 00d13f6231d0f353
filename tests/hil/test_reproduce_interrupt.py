"""`regen-hil reproduce` stopped by a closing terminal or Ctrl-C: a SIGHUP or SIGINT to the whole
process group.

The studies are replaced (their ``run``, as a study module offers it to reproduce) by a quick
first one and a second that waits, so the figure writer's worker process is running when the
hangup comes, without a real study's minute.
"""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

# The CLI in its own process, every study replaced: the first returns a row at once, the
# second says it started (the figure worker spawned by then) and waits to be stopped.
SCRIPT = """
import importlib, sys, time
from pathlib import Path
from hil.cli import main
from hil.studies import STUDIES
from hil.studies.common import check

marker = Path(sys.argv[1])

def quick(tree=None, progress=None, traces=None):
    return [check(STUDIES[0], "case", "holds", True)]

def waits(tree=None, progress=None, traces=None):
    marker.write_text("started")
    time.sleep(120)
    return []

for i, name in enumerate(STUDIES):
    importlib.import_module(f"hil.studies.{name}").run = quick if i == 0 else waits
sys.exit(main(["reproduce", "all", "--out", sys.argv[2], "--no-progress"]))
"""


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGINT], ids=["SIGHUP", "SIGINT"])
def test_a_signal_to_the_process_group_mid_reproduce_prints_no_traceback(tmp_path, sig):
    """The figure writer's pool started multiprocessing's resource tracker with SIGHUP
    deliverable: the tracker (which ignores Ctrl-C and SIGTERM, not SIGHUP) died of a
    hangup, and the pool's shutdown relaunched it ("resource_tracker: process died
    unexpectedly") to a KeyError traceback per lock. Its worker took Ctrl-C too: a
    KeyboardInterrupt traceback ("Process SpawnProcess-1:")."""
    marker = tmp_path / "started"
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, str(marker), str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while not marker.exists():
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    time.sleep(1.0)  # the figure worker's interpreter up and waiting for work
    os.killpg(proc.pid, sig)
    stdout, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err  # interrupted (README "Commands")
    assert "Traceback" not in err and "resource_tracker" not in err, err
    assert "interrupted after 1 of 5 studies" in stdout
    kept = json.loads((out / "reproduce.json").read_text())
    assert len(kept["rows"]) == 1 and not kept["complete"]  # the study done, kept


def test_a_stop_while_the_plots_are_drawn_says_so_and_names_the_plots_not_drawn(
        tmp_path, monkeypatch, capsys):
    """Every study done, then Ctrl-C while the plots were drawn: it said "interrupted after 5 of
    5 studies" beside a reproduce.json that is complete, and named no plot missing."""
    import importlib

    from hil import reproduce
    from hil.studies import STUDIES
    from hil.studies.common import check

    def quick(tree=None, progress=None, traces=None):
        return [check(STUDIES[0], "case", "holds", True)]

    for name in STUDIES[:2]:
        monkeypatch.setattr(importlib.import_module(f"hil.studies.{name}"), "run", quick)

    def stopped(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(reproduce.FigureWriter, "finish", stopped)
    monkeypatch.setattr(reproduce.FigureWriter, "submit", lambda self, study, traces: None)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        reproduce.reproduce(list(STUDIES[:2]), out, progress=False)
    printed = capsys.readouterr().out
    assert "interrupted while drawing the plots, all 2 studies done" in printed
    assert f"(not drawn: {STUDIES[0]}.png, {STUDIES[1]}.png)" in printed
    assert json.loads((out / "reproduce.json").read_text())["complete"]
