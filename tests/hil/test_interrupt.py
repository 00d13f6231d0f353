"""Ctrl-C (SIGINT), SIGTERM and SIGHUP stop a run, a node or a replay cleanly: what was recorded is kept and
readable, the summary says "interrupted", the exit status is 128 + the signal's number (130 for
Ctrl-C) and no node is left running."""

import json
import os
import signal
import subprocess
import sys
import time

import can
import pytest

from hil import codec as C
from hil.bus import private_channel


def start(*args, ctrl_c=signal.SIG_DFL):
    """The CLI as its own process, with Ctrl-C deliverable (a parent may have ignored it), or
    with Ctrl-C ignored (``ctrl_c=signal.SIG_IGN``), as under nohup or as a shell's background
    job: its node processes then start with it ignored too."""
    return subprocess.Popen([sys.executable, "-m", "hil", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, ctrl_c))


def run_script(code, *args):
    """(exit status, stdout, stderr) of ``python -c CODE ARGS``, run to its end."""
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=60)
    return done.returncode, done.stdout, done.stderr


def wait_for(path, min_bytes, proc, limit_s=90.0):
    deadline = time.monotonic() + limit_s
    while not (path.is_file() and path.stat().st_size >= min_bytes):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"{path} did not grow within {limit_s:g} s"
        time.sleep(0.2)


def gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.mark.parametrize("sig, ctrl_c", [(signal.SIGINT, signal.SIG_DFL),
                                         (signal.SIGTERM, signal.SIG_DFL),
                                         (signal.SIGTERM, signal.SIG_IGN),
                                         (signal.SIGHUP, signal.SIG_DFL)],
                         ids=["ctrl-c", "sigterm", "sigterm-with-ctrl-c-ignored",
                              "sighup-terminal-closed"])
def test_an_interrupted_two_process_run_keeps_what_it_recorded(tmp_path, sig, ctrl_c):
    out = tmp_path / "run"
    proc = start("run", "--duration", "120", "--out", str(out), "--no-progress", "--no-plot",
                 ctrl_c=ctrl_c)
    wait_for(out / "bus.log", 200_000, proc)  # riding: the bus log is being written
    proc.send_signal(sig)
    printed, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err  # as a shell says a process the signal ended
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert_says_how_far(summary, printed, 120)
    frames = list(can.LogReader(str(out / "bus.log")))
    assert len(frames) > 2000 and frames[-1].timestamp - summary["bus_log_start_s"] < 120.0
    # the harness's STOP states the outcome in bus.log, as after a whole ride (there was none)
    codec = C.Codec()
    ctrl = [codec.decode(f.arbitration_id, bytes(f.data)) for f in frames
            if f.arbitration_id == codec.ids[C.HIL_CTRL]]
    stops = [c for c in ctrl if c.command == C.CMD_STOP]
    assert [s.outcome for s in stops] == ["interrupted"], ctrl
    rows = (out / "signals.csv").read_text().splitlines()
    assert len(rows) > 50 and len(rows[-1].split(",")) == len(rows[0].split(","))
    for role in ("plant", "firmware"):
        exit = summary["node_exits"][role]  # asked to stop with Ctrl-C, and it did
        assert exit["stopped_by"] == "SIGINT" and exit["exit_status"] == 130, exit
        report = json.loads((out / f"{role}.json").read_text())
        assert report["status"] == "interrupted" and gone(report["pid"])


def assert_says_how_far(summary, printed, asked_s, asked="ride"):
    """An interrupted ride's summary printed its `ride 13.78 s` alone, and its summary.json
    kept no trace of the length asked: now `duration_requested_s` and a note, first (printed
    too, where ``printed`` is not None)."""
    from hil.report import format_seconds

    assert summary["duration_requested_s"] == asked_s
    note = (f"interrupted at {format_seconds(summary['duration_s'])} s of the {asked_s:g} s "
            f"{asked}")
    assert summary["notes"][0] == note
    assert printed is None or f"  note      {note}\n" in printed


@pytest.mark.parametrize("command, sig", [(("run", "--interface", "virtual"), signal.SIGINT),
                                          (("run", "--interface", "virtual"), signal.SIGTERM),
                                          (("sil",), signal.SIGTERM)],
                         ids=["virtual-ctrl-c", "virtual-sigterm", "sil-sigterm"])
def test_an_interrupted_in_process_run_sums_up_the_part_ridden(tmp_path, command, sig):
    """Both nodes in the harness's process: the signal stops their loops between two steps,
    and their reports and the summary carry what the plant rode until then."""
    out = tmp_path / "run"
    proc = start(*command, "--duration", "120", "--out", str(out), "--no-progress", "--no-plot")
    wait_for(out / "signals.csv", 60_000, proc)  # a few seconds into the ride
    proc.send_signal(sig)
    printed, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert 0 < summary["duration_s"] < 120 and summary["distance_m"] > 0
    assert_says_how_far(summary, printed, 120)
    assert summary["energy_battery_out_wh"] > 0 and summary["frames_sent"] > 1000
    last = (out / "signals.csv").read_text().splitlines()[-1].split(",")
    assert float(last[0]) == summary["duration_s"]  # its last row: where the ride stopped
    if command[0] == "run":
        assert summary["frames_logged"] > 1000
        for role in ("plant", "firmware"):
            report = json.loads((out / f"{role}.json").read_text())
            assert report["status"] == "interrupted" and report["steps"] > 0


def test_an_interrupted_replay_keeps_its_rows_and_says_so(tmp_path):
    """A 4 s ride (2000 steps) replayed, stopped about 540 steps in (20 kB of replay.csv)."""
    from hil.cli import main

    ride = tmp_path / "ride"
    assert main(["run", "--interface", "virtual", "--duration", "4", "--out", str(ride),
                 "--no-progress", "--no-plot"]) == 0
    out = tmp_path / "replay"
    proc = start("replay", str(ride / "bus.log"), "--interface", "udp_multicast", "--out",
                 str(out), "--no-progress", "--no-plot")
    wait_for(out / "replay.csv", 20_000, proc)
    proc.send_signal(signal.SIGINT)
    printed, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["steps"] < 2000
    assert_says_how_far(summary, printed, 4, "to replay")
    assert summary["commands_differing"] == 0  # what was replayed before the stop still agrees
    assert len((out / "replay.csv").read_text().splitlines()) == summary["steps"] + 1  # header
    assert "pid" in summary["firmware_report"], summary.get("node_exits")
    assert gone(summary["firmware_report"]["pid"])


def start_node(role, channel, *args):
    proc = subprocess.Popen([sys.executable, "-m", "hil", "node", role, "--channel", channel,
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().startswith("READY"), proc.stderr.read()
    return proc


def rows_of(path):
    lines = path.read_text().splitlines()
    assert all(len(line.split(",")) == len(lines[0].split(",")) for line in lines), lines[-1]
    return len(lines) - 1


@pytest.mark.parametrize("how", ["sighup", "harness-gone"])
def test_a_hand_started_plant_hung_up_finishes_its_files_and_stops_its_firmware(tmp_path, how):
    """A leading plant node whose terminal closed (SIGHUP), or whose stdout pipe lost its
    reader (the harness that started it died): it ends the ride as on Ctrl-C, with its whole
    signals.csv, its report and HIL_CTRL STOP, so its firmware ends too. It used to die on the
    spot (SIGHUP: no report, no STOP, the csv's tail lost) or fail on the broken pipe."""
    channel = private_channel("udp_multicast")
    firmware = start_node("firmware", channel, "--report", str(tmp_path / "fw.json"))
    try:
        plant = start_node("plant", channel, "--duration", "120", "--out", str(tmp_path / "ride"),
                           "--report", str(tmp_path / "plant.json"), "--progress")
        wait_for(tmp_path / "ride" / "signals.csv", 20_000, plant)
        if how == "sighup":
            plant.send_signal(signal.SIGHUP)
            out, err = plant.communicate(timeout=60)
            assert out.splitlines()[-1].startswith("regen-hil node plant: interrupted (SIGHUP)")
        else:
            plant.stdout.close()  # the next PROGRESS line finds the pipe broken
            err = plant.stderr.read()
            plant.wait(timeout=60)
        assert plant.returncode == 128 + signal.SIGHUP, err  # a hangup either way
        assert "Traceback" not in err and "Broken pipe" not in err, err
        _, fw_err = firmware.communicate(timeout=30)  # ended by the plant's HIL_CTRL STOP,
        assert firmware.returncode == 1, fw_err  # which says the plant's ride was interrupted
    finally:
        for proc in (firmware, plant):
            if proc.poll() is None:
                proc.kill()
    report = json.loads((tmp_path / "plant.json").read_text())
    assert report["status"] == "interrupted", report
    assert 0 < report["steps"] < 60_000
    rows = rows_of(tmp_path / "ride" / "signals.csv")  # every row up to the last step: 100 Hz,
    # t = 0 the first (steps 0, 5, ... below the last), and the end row at the last step
    assert rows == -(-report["steps"] // 5) + 1, (rows, report["steps"])
    fw = json.loads((tmp_path / "fw.json").read_text())
    assert fw["status"].startswith("interrupted") and abs(fw["steps"] - report["steps"]) <= 1


def node_pid(run_pid, role):
    """The pid of the run's ``role`` node process (a child of the run)."""
    for task in os.listdir(f"/proc/{run_pid}/task"):
        with open(f"/proc/{run_pid}/task/{task}/children") as f:
            for pid in f.read().split():
                with open(f"/proc/{pid}/cmdline", "rb") as c:
                    if f"\0node\0{role}\0".encode() in c.read():
                        return int(pid)
    raise AssertionError(f"no {role} node under {run_pid}")


@pytest.mark.parametrize("role", ["firmware", "plant"])
def test_a_node_killed_mid_run_is_named_at_once_and_the_summary_invents_no_counts(tmp_path,
                                                                                  role):
    """A run whose node is SIGKILLed mid-ride: the harness names the node that died and how,
    at once (it used to wait for the plant's 10 s ESC_CMD timeout and blame the plant), and the
    summary leaves the counts of the node without a report unknown (it said "5558 lost" for
    frames all in bus.log, or a 0.0 s ride for 3 s recorded)."""
    out = tmp_path / "run"
    proc = start("run", "--duration", "120", "--out", str(out), "--no-progress", "--no-plot")
    wait_for(out / "signals.csv", 30_000, proc)
    os.kill(node_pid(proc.pid, role), signal.SIGKILL)
    killed_at = time.time()
    printed, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == f"failed: {role} node failed" + (
        " before the plant's end" if role == "firmware" else "") + ": killed by SIGKILL"
    # Summed up at once, not after the plant's 10 s ESC_CMD timeout (run.png comes after).
    assert (out / "summary.json").stat().st_mtime - killed_at < 6.0
    assert summary["frames_lost"] is None and summary["frames_sent"] is None
    assert summary["frames_logged"] > 1000
    rows = (out / "signals.csv").read_text().splitlines()
    recorded_s = float(rows[-1].split(",")[0])
    assert recorded_s > 0.5
    if role == "plant":  # its report is missing: the ride is what signals.csv holds
        assert summary["duration_s"] == recorded_s and summary["steps"] is None
        # the figures its rows hold are filled from them (they were all `-`), and said so
        header, last = rows[0].split(","), rows[-1].split(",")
        for key, column in (("distance_m", "distance_m"), ("final_speed_mps", "speed_mps"),
                            ("final_soc_pct", "soc_pct")):
            assert summary[key] == float(last[header.index(column)]), key
        assert summary["max_speed_mps"] >= summary["final_speed_mps"] > 0
        assert summary["energy_battery_out_wh"] is None  # an integral over every step: unknown
        assert f"from signals.csv's rows up to {recorded_s:g} s" in printed, printed
    else:  # the plant stopped as on Ctrl-C and reported the part ridden
        plant = json.loads((out / "plant.json").read_text())
        assert plant["status"] == "interrupted" and summary["faults"] is None
        assert abs(summary["duration_s"] - recorded_s) < 0.05
    other = "plant" if role == "firmware" else "firmware"
    assert summary["node_exits"][role]["exit_status"] == -9
    assert summary["node_exits"][other]["stopped_by"] == "SIGINT"
    assert gone(summary["node_exits"][other]["pid"])
    assert "killed by SIGKILL" in printed and "- frames sent, - lost" in printed, printed
    assert not (out / f"{role}.json.tmp").exists()  # the killed node's claim on its report


def test_the_nodes_of_a_harness_killed_outright_do_not_outlive_it(tmp_path):
    """SIGKILL to `run` itself (no handler runs): its plant stops on the broken pipe, and its
    firmware, idle in its own session and writing to no pipe, waited out its 60 s timeout."""
    out = tmp_path / "run"
    proc = start("run", "--duration", "120", "--out", str(out), "--no-progress", "--no-plot")
    wait_for(out / "signals.csv", 30_000, proc)
    nodes = [node_pid(proc.pid, role) for role in ("firmware", "plant")]
    proc.kill()
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and not all(gone(pid) for pid in nodes):
        time.sleep(0.2)
    assert all(gone(pid) for pid in nodes), nodes


def test_a_ctrl_c_while_the_command_loads_ends_it_in_one_line():
    """A Ctrl-C in regen-hil's first second, while hil.cli imports python-can, cantools and
    numpy, printed a KeyboardInterrupt traceback out of an import. Here the import of hil.cli
    itself is interrupted (a meta-path finder raises it), which no timing can miss."""
    code = (
        "import sys\n"
        "class Interrupt:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'hil.cli':\n"
        "            raise KeyboardInterrupt\n"
        "sys.meta_path.insert(0, Interrupt())\n"
        "from hil.entry import main\n"
        "sys.exit(main())\n")
    assert run_script(code) == (130, "", "regen-hil: interrupted\n")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_sigterm_while_the_command_loads_ends_it_as_a_ctrl_c_does(sig):
    """SIGTERM (or SIGHUP) in regen-hil's first second killed it on the spot: exit 143, no word.
    Here it comes while hil.cli is imported (a meta-path finder sends it), which no timing can
    miss: one line and the exit status of any command that signal interrupted, 128 + it."""
    code = (
        "import os, signal, sys\n"
        "class Signal:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'hil.cli':\n"
        f"            os.kill(os.getpid(), {int(sig)})\n"
        "sys.meta_path.insert(0, Signal())\n"
        "from hil.entry import main\n"
        "sys.exit(main())\n")
    assert run_script(code, "sil") == (128 + sig, "", "regen-hil: interrupted\n")


def test_an_interrupt_before_the_ride_starts_exits_as_an_interrupted_ride(tmp_path,
                                                                         monkeypatch, capsys):
    """Ctrl-C while `sil` loads its scenario (before any ride, nothing written): the one line,
    no output folder, and exit status 130 as for a ride interrupted later."""
    from hil import cli

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("hil.scenario.load_scenario", interrupted)
    out = tmp_path / "sil"
    assert cli.main(["sil", "--out", str(out), "--no-progress", "--no-plot"]) == 130
    assert capsys.readouterr().err == "regen-hil: interrupted\n"
    assert not out.exists()


# The console script (as pip writes it: hil.entry's main) for a node started by hand as a
# script's background job (`regen-hil node firmware ... &`: SIGINT ignored, as POSIX has it),
# with Ctrl-C sent to it while it still loads its scenario, before READY.
HAND_STARTED_NODE = """
import os, signal, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)
import hil.scenario
load = hil.scenario.load_scenario
def interrupted_while_loading(*args, **kwargs):
    os.kill(os.getpid(), signal.SIGINT)
    return load(*args, **kwargs)
hil.scenario.load_scenario = interrupted_while_loading
sys.argv = ["regen-hil", "node", "firmware", "--interface", "udp_multicast", "--channel",
            sys.argv[1]]
from hil.entry import main
sys.exit(main())
"""


def test_a_hand_started_node_takes_a_ctrl_c_that_comes_before_it_is_ready():
    """SIGINT to `regen-hil node firmware ... &` within 0.3 s was lost (the job's SIGINT is
    ignored until the node's loop took it back): it ran on and failed 60 s later with `no
    frame from the plant for 60 s`. A node takes Ctrl-C from its first line, as SIGTERM."""
    proc = subprocess.Popen([sys.executable, "-c", HAND_STARTED_NODE,
                             private_channel("udp_multicast")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=40)
    finally:
        proc.kill()
    assert proc.returncode == 128 + signal.SIGINT, err
    assert "regen-hil node firmware: interrupted (SIGINT), 0 steps" in out, out


def test_a_signal_after_the_command_has_ended_does_not_change_its_exit():
    """SIGTERM as `compare` exited, after it had printed `wrote X/`, ended it with -15 (Python
    puts the default action back as it shuts down) or a KeyboardInterrupt traceback. Once a
    command's status is known, the stop signals are ignored to the exit."""
    script = ("import os, signal, sys\n"
              "sys.argv = ['regen-hil', 'list', 'vehicles']\n"
              "from hil.entry import main\n"
              "status = main()\n"
              "for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):\n"
              "    os.kill(os.getpid(), sig)\n"
              "sys.exit(status)\n")
    status, out, err = run_script(script)
    assert (status, err) == (0, "")
    assert "m365-bench" in out


def test_a_signal_as_the_command_returns_its_status_does_not_change_it():
    """A SIGTERM after the command had printed its result and returned, before the stop
    signals were ignored, printed `regen-hil: interrupted` and exited 143. Here it comes as
    they are about to be ignored (sent from done_with_signals), which no timing can miss."""
    script = ("import os, signal, sys\n"
              "from hil import interrupts\n"
              "real, sent = interrupts.done_with_signals, []\n"
              "def signalled_first():\n"
              "    if not sent:\n"
              "        sent.append(signal.SIGTERM)\n"
              "        os.kill(os.getpid(), signal.SIGTERM)\n"
              "    real()\n"
              "interrupts.done_with_signals = signalled_first\n"
              "sys.argv = ['regen-hil', 'list', 'vehicles']\n"
              "from hil.entry import main\n"
              "sys.exit(main())\n")
    status, out, err = run_script(script)
    assert (status, err) == (0, "")
    assert "m365-bench" in out


def test_a_process_with_workers_killed_outright_leaves_no_resource_tracker_warning():
    """A sweep or split-report SIGKILLed printed `resource_tracker: There appear to be N leaked
    semaphore objects to clean up at shutdown` after its death (the tracker outlives it, cleans
    up and said so); the tracker it starts keeps that to itself, and still cleans up."""
    script = ("import multiprocessing, os, signal\n"
              "from hil import interrupts\n"
              "interrupts.start_resource_tracker()\n"
              "lock = multiprocessing.get_context('spawn').Lock()  # a semaphore it tracks\n"
              "os.kill(os.getpid(), signal.SIGKILL)\n")
    status, _, err = run_script(script)  # (until the tracker, which shares stderr, has ended)
    assert (status, err) == (-signal.SIGKILL, "")


def interrupt_at(monkeypatch, share):
    """Ctrl-C (SIGINT to this process) once, as a `sil` ride passes ``share`` of its steps."""
    from hil import harness

    ride_sil = harness.ride_sil

    def interrupted_ride(scenario, plan, out_dir, progress=None):
        sent = []

        def update(done, total):
            if done >= share * total and not sent:
                sent.append(done)
                os.kill(os.getpid(), signal.SIGINT)
        return ride_sil(scenario, plan, out_dir, update)

    monkeypatch.setattr(harness, "ride_sil", interrupted_ride)


@pytest.mark.parametrize("scenario, asked_s", [("m365-urban", 4), ("ev-throttle-brake", 50)],
                         ids=["scooter", "study-plant"])
def test_an_interrupted_sil_ride_says_how_far_it_got_of_the_length_asked(
        tmp_path, monkeypatch, capsys, scenario, asked_s):
    """A study plant's interrupted ride also said it had ridden the whole length asked
    (``duration_s`` 50 for a ride stopped at a quarter of it)."""
    from hil.cli import main

    interrupt_at(monkeypatch, 0.25)
    out = tmp_path / "sil"
    duration = ["--duration", "4"] if asked_s == 4 else []
    assert main(["sil", "--scenario", scenario, *duration, "--out", str(out)]) == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert 0.2 * asked_s < summary["duration_s"] < 0.35 * asked_s
    assert_says_how_far(summary, capsys.readouterr().out, asked_s)  # (a study ride's: none)


def test_a_completed_ride_has_no_interruption_note(tmp_path, capsys):
    from hil.cli import main

    assert main(["sil", "--duration", "1", "--out", str(tmp_path / "sil"), "--no-progress",
                 "--no-plot"]) == 0
    summary = json.loads((tmp_path / "sil" / "summary.json").read_text())
    assert summary["duration_requested_s"] == 1 and summary["notes"] == []


def test_a_replay_interrupted_while_its_recording_is_checked_has_every_replay_key(
        tmp_path, monkeypatch, capsys):
    """Its summary.json had a ``note`` string of its own and none of ``notes``,
    ``duration_note``, ``recording_truncated``, ``recording_holes`` or ``recording_hole_*``,
    so a script reading every replay's summary the same way failed on it."""
    from hil.cli import main

    checking = "interrupted while checking the recording, before the first step"
    ride = tmp_path / "ride"
    assert main(["sil", "--duration", "1", "--bus-log", "--out", str(ride), "--no-progress",
                 "--no-plot"]) == 0
    assert main(["replay", str(ride / "bus.log"), "--out", str(tmp_path / "whole"),
                 "--no-progress", "--no-plot"]) == 0
    whole = json.loads((tmp_path / "whole" / "summary.json").read_text())

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("hil.replay.count_steps", interrupted)
    out = tmp_path / "replay"
    assert main(["replay", str(ride / "bus.log"), "--duration", "0.5", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and sorted(summary) == sorted(whole)
    assert summary["notes"] == [checking] and summary["duration_requested_s"] == 0.5
    assert summary["recording_hole_count"] == 0 and summary["recording_holes"] is None
    assert f"  note      {checking}" in capsys.readouterr().out


def test_a_stop_signal_in_a_deferred_block_stops_the_command_after_it():
    from hil.interrupts import deferred

    went_on = []
    with pytest.raises(KeyboardInterrupt):
        with deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)  # (where Python would run the handler)
            went_on.append(True)
    assert went_on == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back
    with deferred():  # none came: nothing after it either
        pass


def test_a_ctrl_c_while_a_sweep_note_creates_tqdms_lock_ends_as_a_ctrl_c(monkeypatch, capsys):
    """The suite's `sweep --jobs 1` stopped by Ctrl-C as its first case finished ended in a
    traceback, exit 1: the Ctrl-C came while tqdm.write, writing the sweep's first note with no
    bar drawn, created its lock; the KeyboardInterrupt left tqdm without one and its clean-up
    raised AttributeError in its place. The note is written whole, then the Ctrl-C stops it."""
    from tqdm import std, tqdm

    from hil.cli import say_above_bars

    monkeypatch.delattr(tqdm, "_lock", raising=False)  # as in a process that drew no bar yet
    creates = std.TqdmDefaultWriteLock.create_mp_lock.__func__

    def ctrl_c_meanwhile(cls):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)
        creates(cls)

    monkeypatch.setattr(std.TqdmDefaultWriteLock, "create_mp_lock", classmethod(ctrl_c_meanwhile))
    with pytest.raises(KeyboardInterrupt):
        say_above_bars("the first case took 2 s")
    assert capsys.readouterr().err == "regen-hil: the first case took 2 s\n"


def signalled_while_drawing(monkeypatch, target, sig):
    """``target``'s plot function, replaced by one that a stop signal reaches mid-draw."""
    def drawing(*args, **kwargs):
        os.kill(os.getpid(), sig)
        time.sleep(5)  # the handler runs before this returns
        raise AssertionError("the stop signal did not stop the drawing")

    monkeypatch.setattr(target, drawing)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_while_the_plot_is_drawn_ends_the_plot_and_exits_as_interrupted(
        tmp_path, monkeypatch, capsys, sig):
    """`sil` and `run` went on drawing run.png through a Ctrl-C (their wrap-up ignores stop
    signals) and exited 0; `replay` exited 130 on a traceback-free line without printing its
    summary, its summary.json saying completed with no word of the plot. Each now stops the
    drawing, keeps the summary (completed, the plot named not written), prints it, and exits
    128 + the signal."""
    from hil.cli import main

    signalled_while_drawing(monkeypatch, "hil.report.write_plot", sig)
    out = tmp_path / "sil"
    assert main(["sil", "--duration", "1", "--out", str(out), "--no-progress",
                 "--bus-log"]) == 128 + sig
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    why = f"{out / 'run.png'}: interrupted by {signal.Signals(sig).name}"
    assert summary["plot_error"] == why and f"run.png not written: {why}" in summary["notes"]
    assert f"run.png not written: {why}" in capsys.readouterr().out
    assert not (out / "run.png").exists() and len((out / "signals.csv").read_text().split()) > 100

    signalled_while_drawing(monkeypatch, "hil.replay.write_plot", sig)
    again = tmp_path / "replay"
    assert main(["replay", str(out / "bus.log"), "--out", str(again), "--no-progress",
                 "--check"]) == 128 + sig
    replayed = json.loads((again / "summary.json").read_text())
    assert replayed["status"] == "completed" and replayed["commands_differing"] == 0
    assert replayed["plot_error"] == f"{again / 'replay.png'}: interrupted by " \
                                     f"{signal.Signals(sig).name}"
    printed = capsys.readouterr().out
    assert "replay.png" in printed and "interrupted by" in printed


def test_a_stop_signal_while_sweep_png_is_drawn_keeps_the_sweep_and_says_so(
        tmp_path, monkeypatch, capsys):
    """A sweep drew sweep.png through a SIGTERM and exited 0; the plot not drawn, --resume
    draws it."""
    from hil.cli import main

    signalled_while_drawing(monkeypatch, "hil.sweep.write_plot", signal.SIGTERM)
    out = tmp_path / "sweep"
    assert main(["sweep", "--vary", "firmware.max_regen_current_a=10,12", "--duration", "0.5",
                 "--jobs", "1", "--out", str(out), "--no-progress"]) == 143
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and len(summary["rows"]) == 2
    assert summary["plot_error"] == f"{out / 'sweep.png'}: interrupted by SIGTERM"
    printed = capsys.readouterr().out
    assert "note: sweep.png not written" in printed and "sweep.png)" not in printed
    assert not (out / "sweep.png").exists()
    # --resume draws it, riding nothing again (it said "nothing to resume": no command drew it)
    rows = (out / "sweep.csv").read_bytes()
    monkeypatch.undo()
    assert main(["sweep", "--resume", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "none ridden" in printed and "sweep.png)" in printed and "0 worker" not in printed
    assert (out / "sweep.png").is_file() and (out / "sweep.csv").read_bytes() == rows
    again = json.loads((out / "summary.json").read_text())
    assert again["status"] == "completed" and "plot_error" not in again
    assert main(["sweep", "--resume", str(out), "--no-progress"]) == 2  # nothing left to do
