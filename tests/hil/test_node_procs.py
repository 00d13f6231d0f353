"""How the harness stops node processes: it asks (SIGINT), then insists, and says how each
one ended, with the stack of one it had to kill."""

import sys
import textwrap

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

POLITE = textwrap.dedent("""
    import sys, time
    try:
        print("READY", flush=True)
        time.sleep(60)
    except KeyboardInterrupt:
        sys.exit(1)
""")


def test_a_node_that_stops_on_ctrl_c_is_not_pushed_further():
    nodes = NodeProcesses(grace_s=(20.0, 1.0))
    nodes.start("plant", [sys.executable, "-c", POLITE])
    nodes.await_ready()
    nodes.stop()
    exit = nodes.exits()["plant"]
    assert exit["exit_status"] == 1 and exit["stopped_by"] == "SIGINT"
    assert "stderr_tail" not in exit


def test_a_node_that_ignores_ctrl_c_and_sigterm_is_killed_and_its_stack_kept():
    nodes = NodeProcesses(grace_s=(0.3, 0.3))
    nodes.start("plant", [sys.executable, "-c", STUBBORN])
    nodes.await_ready()
    nodes.stop()
    exit = nodes.exits()["plant"]
    assert exit["exit_status"] == -9 and exit["stopped_by"] == "SIGKILL"
    tail = "\n".join(exit["stderr_tail"])
    assert "stuck in the wrap-up" in tail and "in wrap_up" in tail  # faulthandler's stack
