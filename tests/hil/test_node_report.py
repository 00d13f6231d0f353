"""A node's --report claimed at its start: two nodes given one --report (a firmware and a
plant, or two of one role on different channels) both found no such file, both rode, and the
second to end replaced the first's report without a word."""

import json
import os
import signal
import subprocess
import sys

import pytest

from hil import cli
from hil.bus import private_channel
from hil.cli import main


def _node(role, channel, *args):
    return [sys.executable, "-m", "hil", "node", role, "--channel", channel, *args]


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


@pytest.mark.parametrize("first, second, same_channel", [
    (["firmware"], ["plant", "--duration", "2"], True),
    (["firmware"], ["firmware"], False),
    (["plant", "--wait-start"], ["plant", "--duration", "2"], False),
], ids=["firmware-then-its-plant", "two-firmwares", "two-plants"])
def test_a_second_node_given_a_report_another_node_writes_is_refused_at_its_start(
        tmp_path, first, second, same_channel):
    """The second node is refused in one line, exit 2, before it prints READY or writes
    anything (its --out not made); the first rides on and writes its own report, whole, with
    no claim left beside it."""
    report = tmp_path / "shared.json"
    channel = private_channel("udp_multicast")
    holder = subprocess.Popen(_node(first[0], channel, *first[1:], "--report", str(report)),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().startswith("READY"), holder.stderr.read()
        other = channel if same_channel else private_channel("udp_multicast")
        extra = ["--out", str(tmp_path / "ride")] if second[0] == "plant" else []
        refused = subprocess.run(_node(second[0], other, *second[1:], "--report", str(report),
                                       *extra), capture_output=True, text=True, timeout=40)
        assert (refused.returncode, refused.stdout) == (2, ""), refused
        assert refused.stderr.splitlines() == [
            f"regen-hil: error: --report {report}: another node is writing it (pid "
            f"{holder.pid}, shared.json.tmp its claim); give each node its own --report"]
        assert sorted(p.name for p in tmp_path.iterdir()) == ["shared.json.tmp"]  # the first's
        assert holder.poll() is None
        holder.send_signal(signal.SIGINT)
        holder.communicate(timeout=30)
    finally:
        if holder.poll() is None:
            holder.kill()
    assert holder.returncode == 130
    written = json.loads(report.read_text())
    assert written["pid"] == holder.pid and written["status"] == "interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shared.json"]


def _meanwhile(monkeypatch, then):
    """``then()`` run just after the node looked for its --report (``_node_refusals``): what
    another node does between that look and the claim."""
    looked = cli._node_refusals

    def other_node_meanwhile(args):
        looked(args)
        then()

    monkeypatch.setattr(cli, "_node_refusals", other_node_meanwhile)


def _refused(capsys, report, *args):
    assert main(["node", "plant", "--report", str(report), "--duration", "1", *args,
                 "--channel", private_channel("udp_multicast")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_a_node_whose_report_another_node_claims_after_its_look_is_refused(
        tmp_path, capsys, monkeypatch):
    """The look for the file alone let both nodes through; the claim lets one. Its --out is
    not made: a node refused writes nothing."""
    report = tmp_path / "plant.json"
    claim = tmp_path / "plant.json.tmp"
    _meanwhile(monkeypatch, lambda: claim.write_text(f"pid {os.getppid()}\n"))
    line = _refused(capsys, report, "--out", str(tmp_path / "ride"))
    assert line == (f"regen-hil: error: --report {report}: another node is writing it (pid "
                    f"{os.getppid()}, plant.json.tmp its claim); give each node its own --report")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.json.tmp"]
    assert claim.read_text() == f"pid {os.getppid()}\n"


def test_a_node_whose_report_another_node_wrote_after_its_look_is_refused(
        tmp_path, capsys, monkeypatch):
    """The other node ended (its report written, its claim gone) between this one's look and
    its claim: the claim alone would be taken, and the report replaced at the end."""
    report = tmp_path / "plant.json"
    _meanwhile(monkeypatch, lambda: report.write_text('{"status": "completed"}\n'))
    line = _refused(capsys, report)
    assert line == (f"regen-hil: error: --report {report}: exists (a previous ride's report?); "
                    "choose another --report or remove it")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.json"]
    assert report.read_text() == '{"status": "completed"}\n'


def test_a_claim_a_killed_node_left_is_named_so_and_left_alone(tmp_path, capsys):
    """A node killed outright (SIGKILL) leaves its claim: the next node given that --report
    says whose it was and that it no longer runs."""
    report = tmp_path / "fw.json"
    pid = _dead_pid()
    (tmp_path / "fw.json.tmp").write_text(f"pid {pid}\n")
    line = _refused(capsys, report)
    assert line == (f"regen-hil: error: --report {report}: {report}.tmp is the claim of a node "
                    f"killed before it wrote this report (its pid {pid} no longer runs); "
                    "remove it or choose another --report")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fw.json.tmp"]
