"""How the harness stops node processes: it asks (SIGINT), then insists, and says how each
one ended, with the stack of one it had to kill."""

import json
import os
import signal
import sys
import textwrap
import threading
import time

import pytest

from hil.node_procs import NodeProcesses

STUBBORN = textwrap.dedent("""
    import faulthandler, signal, sys, time
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    print("stuck in the wrap-up", file=sys.stderr, flush=True)
    print("READY", flush=True)
    def wrap_up():
        while True:
            time.sleep(0.05)
    wrap_up()
""")


def fake_node(before_ready="pass", wrap_up="pass"):
    """A stand-in node: runs ``before_ready``, prints READY and waits; on Ctrl-C it runs
    ``wrap_up`` (one line) and exits 1, as a node that has written its report does. Like a
    real node it takes Ctrl-C back where it started with it ignored (pytest run as a shell's
    background job, whose children inherit that)."""
    return textwrap.dedent(f"""
        import signal, sys, time
        signal.signal(signal.SIGINT, signal.default_int_handler)  # as a node takes Ctrl-C back
        {before_ready}
        try:
            print("READY", flush=True)
            time.sleep(60)
        except KeyboardInterrupt:
            {wrap_up}
            sys.exit(1)
    """)


def started(script, grace_s):
    nodes = NodeProcesses(grace_s=grace_s)
    nodes.start("plant", [sys.executable, "-c", script])
    nodes.await_ready(limit_s=30.0)
    return nodes


def test_a_node_that_stops_on_ctrl_c_is_not_pushed_further():
    nodes = started(fake_node(), grace_s=(20.0, 1.0))
    nodes.stop()
    exit = nodes.exits()["plant"]
    assert exit["exit_status"] == 1 and exit["stopped_by"] == "SIGINT"
    assert "stderr_tail" not in exit


def test_a_node_that_ignores_ctrl_c_and_sigterm_is_killed_and_its_stack_kept():
    nodes = started(STUBBORN, grace_s=(0.3, 0.3))
    nodes.stop()
    exit = nodes.exits()["plant"]
    assert exit["exit_status"] == -9 and exit["stopped_by"] == "SIGKILL"
    tail = "\n".join(exit["stderr_tail"])
    assert "stuck in the wrap-up" in tail and "in wrap_up" in tail  # faulthandler's stack


def test_a_second_ctrl_c_while_stopping_does_not_leave_a_node_running():
    nodes = started(fake_node(wrap_up="time.sleep(2.0)  # closing its files"),
                    grace_s=(20.0, 1.0))
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)

    def second_ctrl_c():  # once the stop is under way: the node has had its first
        deadline = time.monotonic() + 10.0
        while nodes.exits()["plant"]["stopped_by"] is None and time.monotonic() < deadline:
            time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)

    second = threading.Thread(target=second_ctrl_c)
    second.start()
    try:
        nodes.stop()
        second.join()
    except KeyboardInterrupt:
        pytest.fail("a second Ctrl-C cut the stop short")
    finally:
        second.join()
        signal.signal(signal.SIGINT, previous)
    exit = nodes.exits()["plant"]
    assert exit["exit_status"] == 1 and exit["stopped_by"] == "SIGINT"


def test_a_node_writing_bytes_that_are_not_utf8_is_still_read():
    # More than a pipe holds, first: only a live reader lets the write return and READY come.
    chatty = fake_node(before_ready='sys.stderr.buffer.write(b"\\xff\\xfe not UTF-8\\n" '
                                    '+ b"x" * 200_000 + b"\\n"); sys.stderr.flush()')
    nodes = started(chatty, grace_s=(20.0, 1.0))
    nodes.stop()
    assert nodes.exits()["plant"]["exit_status"] == 1
    assert any("not UTF-8" in line for line in nodes.stderr_lines("plant"))


def test_a_node_killed_by_a_signal_is_said_to_be_so():
    nodes = started(fake_node(before_ready='print("a warning of no interest", file=sys.stderr)'),
                    grace_s=(20.0, 1.0))
    nodes.procs["plant"].kill()
    nodes.procs["plant"].wait(timeout=10)
    assert nodes.last_error("plant") == "killed by SIGKILL"  # was "exit status -9" (or the warning)


@pytest.mark.parametrize("after_s", [0.0, 0.3, 1.0])
def test_a_node_stopped_while_it_starts_up_stops_quietly_with_its_report(tmp_path, after_s):
    """A Ctrl-C of `regen-hil run` in its first second reached its nodes while they were still
    importing: each ended with a KeyboardInterrupt traceback and no report. Sent at once after
    the start (before the node's first line of Python), or while it imports, the SIGINT is a
    stop request: no traceback, the report says interrupted."""
    from hil.bus import private_channel

    report = tmp_path / "firmware.json"
    nodes = NodeProcesses()
    proc = nodes.spawn("firmware", ["--interface", "udp_multicast", "--channel",
                                    private_channel("udp_multicast"), "--wait-start",
                                    "--duration", "1", "--report", str(report)])
    time.sleep(after_s)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 130  # 128 + SIGINT
    stderr = "\n".join(nodes.stderr_lines("firmware"))
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert json.loads(report.read_text())["status"] == "interrupted"
