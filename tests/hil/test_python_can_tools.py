"""python-can's own tools on a node pair's own port, as README's "Bus options" gives them: the
group as their channel, the port as a bus keyword (``--bus-kwargs=port=PORT``)."""

import os
import signal
import subprocess
import sys
import threading

from pathlib import Path

import can

from hil.bus import open_bus

FRAMES = [can.Message(timestamp=k * 0.002, arbitration_id=0x110, is_extended_id=False,
                      data=bytes([k, 0x5A, 0, 0, 0, 0, 0, 0])) for k in range(20)]


def heard(tool, send):
    """The payloads ``python -m can.logger`` (printing each frame) hears while ``send()`` runs."""
    logger = subprocess.Popen([sys.executable, "-m", "can.logger", *tool], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONUNBUFFERED": "1"})
    got = []
    # Not a time limit on the test: a logger on another port hears nothing, and would wait.
    watchdog = threading.Timer(60, logger.kill)
    watchdog.start()
    try:
        while not logger.stdout.readline().startswith("Can Logger"):  # its bus listens
            assert logger.poll() is None, logger.stderr.read()
        send()
        while len(got) < len(FRAMES):
            line = logger.stdout.readline()
            assert line, logger.stderr.read()
            if "ID:" in line:  # can.Message's str: ... DL:  8    00 5a 00 ...  Channel: ...
                got.append(bytes.fromhex("".join(line.split("DL:")[1].split()[1:9])))
    finally:
        watchdog.cancel()
        logger.send_signal(signal.SIGINT)
        logger.communicate(timeout=30)
    return got


def test_can_logger_and_can_player_reach_a_pair_on_its_own_port(tmp_path, udp_multicast_channel):
    """``-c GROUP@PORT`` is no channel these tools know; the README's lines are what works
    (skipped where the machine has no multicast, as every bus test is)."""
    group, port = udp_multicast_channel.rsplit("@", 1)
    tool = ["-i", "udp_multicast", "-c", group, f"--bus-kwargs=port={port}"]

    def node_sends():
        with open_bus("udp_multicast", f"{group}@{port}") as bus:
            for msg in FRAMES:
                bus.send(msg)

    capture = tmp_path / "capture.log"
    with can.Logger(str(capture)) as writer:
        for msg in FRAMES:
            writer(msg)

    def player_sends():
        subprocess.run([sys.executable, "-m", "can.player", *tool, str(capture)], check=True,
                       capture_output=True, timeout=60)

    readme = (Path(__file__).parents[2] / "README.md").read_text()
    assert "python -m can.logger -i udp_multicast -c ff15::1 --bus-kwargs=port=46001" in readme
    assert "python -m can.player -i udp_multicast -c ff15::1 --bus-kwargs=port=46001" in readme
    assert heard(tool, node_sends) == [bytes(m.data) for m in FRAMES]
    assert heard(tool, player_sends) == [bytes(m.data) for m in FRAMES]
