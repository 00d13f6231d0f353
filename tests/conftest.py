"""Suite-wide settings: hypothesis runs without per-example deadlines (a loaded 2-core CI machine
must not turn a slow example into a failure) and, under CI, derandomized so a red run repeats."""

import os
import signal

from hypothesis import settings

settings.register_profile("dev", deadline=None)
settings.register_profile("ci", deadline=None, derandomize=True, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


import pytest  # noqa: E402

# Ctrl-C deliverable to this process and so to every command a test starts, as an interactive
# shell leaves it: where pytest was started with it ignored (a script's `pytest &` without job
# control), each command would inherit that and rightly ignore the Ctrl-C a test sends it (a
# reproduce, python-can's logger), and an in-process ride would ride on to its end.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_xdist_auto_num_workers(config):
    """`-n auto` (pyproject's addopts): one worker more than the cores this process may run
    on (at most 4, ``--maxprocesses``). A HIL test spends part of its time waiting (node
    processes starting, a real-time ride paced to the wall clock, a bus drained): with a
    worker per core a core idles then; a third worker on 2 cores took the suite from 11 min
    51 s to 11 min 24 s on this project's machine, the same CPU time. PYTEST_XDIST_AUTO_NUM_WORKERS
    still decides where set (None: xdist's own count)."""
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS"):
        return None
    affinity = getattr(os, "sched_getaffinity", None)
    cores = len(affinity(0)) if affinity is not None else (os.cpu_count() or 1)
    return cores + 1


@pytest.fixture(scope="session")
def udp_multicast_channel():
    """A private udp_multicast channel that works here; skips the test where the machine has
    no multicast at all, or fails it under ``REGEN_HIL_REQUIRE_BUS=1``, as the plugin's
    hil_run does."""
    from hil.pytest_plugin import udp_multicast_channel

    return udp_multicast_channel()


def _asc_relative(asc_text: str) -> str:
    """An ASC log's text with each event's time since the previous event, as Vector writes
    ``timestamps relative`` (the header says so)."""
    out, previous = [], 0.0
    for line in asc_text.splitlines():
        first, _, rest = line.strip().partition(" ")
        try:
            stamp = float(first)
        except ValueError:
            out.append(line.replace("timestamps absolute", "timestamps relative"))
            continue
        out.append(f" {stamp - previous:.6f} {rest}")
        previous = stamp
    return "\n".join(out) + "\n"


@pytest.fixture(scope="session")
def asc_relative():
    """``asc_relative(text) -> text``: an absolute-time ASC log rewritten with relative times."""
    return _asc_relative


def _phase_scenario(folder, name, phases, settings=None):
    """``folder/<name>.toml``, a ``[[phase]]`` ride of m365-bench with seed 1: each of
    ``phases`` (dicts) a ``[[phase]]`` table, ``settings`` its ``[set]``; returns its path."""
    import json

    lines = [f"name = {json.dumps(name)}", 'vehicle = "m365-bench"', "seed = 1"]
    for phase in phases:
        lines += ["[[phase]]", *(f"{key} = {json.dumps(value)}" for key, value in phase.items())]
    lines += ["[set]", *(f"{json.dumps(key)} = {json.dumps(value)}"
                         for key, value in (settings or {}).items())]
    path = folder / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="session")
def phase_scenario():
    """``phase_scenario(folder, name, phases, settings=None) -> Path``: a [[phase]] scenario
    TOML of m365-bench (seed 1) written into ``folder``."""
    return _phase_scenario


def _fed_firmware():
    """(codec, node, step): m365-urban's firmware node, where ``step(feed=True)`` feeds it one
    period of its inputs (standstill, throttle and lever at rest; ``feed=False`` none), steps
    it and returns its last output."""
    from hil import codec as C
    from hil.nodes import FirmwareNode
    from hil.scenario import load_scenario

    codec = C.Codec()
    node = FirmwareNode(load_scenario("m365-urban"), codec)
    counter = [0]

    def step(feed=True):
        if feed:
            c = counter[0]
            counter[0] += 1
            for frame in (codec.wheel_speed(65535, 0, c), codec.rider_input(662, 662, False, 0, c),
                          codec.sensor_adc((833, 1459, 1459, 833), c)):
                node.receive(*frame)
        node.step()
        return node.last_output

    return codec, node, step


@pytest.fixture
def fed_firmware():
    """``fed_firmware() -> (codec, node, step)``: a firmware node fed period by period
    (``step(feed=True)``)."""
    return _fed_firmware
