"""The bus layer: private channels really are private, work without IPv6, and bad channels
fail clearly."""

import json
import os
import socket
import subprocess
import sys

import pytest

import can

from hil import bus as busmod
from hil.bus import open_bus, private_channel
from hil.errors import UserError


def test_two_private_udp_channels_never_hear_each_other():
    a, b = private_channel("udp_multicast"), private_channel("udp_multicast")
    assert a != b and "@" in a
    bus_a1, bus_a2, bus_b = open_bus("udp_multicast", a), open_bus("udp_multicast", a), \
        open_bus("udp_multicast", b)
    try:
        bus_a1.send(can.Message(arbitration_id=0x100, data=b"\x01", is_extended_id=False))
        got = bus_a2.recv(timeout=1.0)
        assert got is not None and got.arbitration_id == 0x100
        assert bus_b.recv(timeout=0.3) is None
    finally:
        for bus in (bus_a1, bus_a2, bus_b):
            bus.shutdown()


def test_missing_socketcan_device_is_a_user_error():
    with pytest.raises(UserError, match="does not exist"):
        open_bus("socketcan", "vcan-not-here")


def test_a_network_device_of_another_kind_is_refused_as_no_can_device():
    """socketcan on lo or eth0 said only '[Errno 97] Address family not supported by
    protocol'."""
    with pytest.raises(UserError, match=r"^socketcan device 'lo' is no CAN device .* ip link "
                                        r"add dev vcan0 type vcan"):
        open_bus("socketcan", "lo")


def test_a_udp_port_held_by_another_program_is_said_so():
    """It said only 'could not create or configure socket'."""
    with socket.socket(socket.AF_INET6, socket.SOCK_DGRAM) as held:
        held.bind(("::", 0))  # no SO_REUSEADDR: a multicast bus cannot share it
        port = held.getsockname()[1]
        with pytest.raises(UserError, match=rf"ff15::1@{port}'.*\(port {port} is held by "
                                            r"another program's socket: give a free one"):
            open_bus("udp_multicast", f"ff15::1@{port}")


def test_bad_udp_port_is_a_user_error_naming_the_channel_as_given():
    with pytest.raises(UserError, match=r"ff15::1@http: port must be a number"):
        open_bus("udp_multicast", "ff15::1@http")
    for port in ("0", "65536"):
        with pytest.raises(UserError, match=rf"ff15::1@{port}: port must be 1 to 65535"):
            open_bus("udp_multicast", f"ff15::1@{port}")


def test_udp_buses_get_a_receive_buffer_of_megabytes():
    bus = open_bus("udp_multicast", private_channel("udp_multicast"))
    try:
        with socket.socket(fileno=os.dup(bus.fileno())) as sock:
            assert sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF) >= 1 << 20
    finally:
        bus.shutdown()


def test_the_frames_a_full_receive_buffer_dropped_are_counted_as_the_kernel_counts_them():
    """A receiver not read while more frames come than its buffer holds (shrunk to take some
    hundreds, not the thousands a bus gets): what it then reads and what it dropped add up to
    what was sent."""
    channel = private_channel("udp_multicast")
    rx, tx = open_bus("udp_multicast", channel), open_bus("udp_multicast", channel)
    try:
        with socket.socket(fileno=os.dup(rx.fileno())) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 400_000)
        assert busmod.socket_drops(rx) == 0 and busmod.socket_drops(tx) == 0
        sent = 3000
        for counter in range(sent):
            tx.send(can.Message(arbitration_id=0x100, data=bytes([0, counter % 15]),
                                is_extended_id=False))
        dropped = busmod.socket_drops(rx)
        got = 0
        while rx.recv(timeout=0.2) is not None:
            got += 1
        assert 0 < got < sent and dropped == sent - got
        assert busmod.socket_drops(tx) == 0  # (another socket's count)
    finally:
        rx.shutdown()
        tx.shutdown()
    assert busmod.socket_drops(rx) is None  # closed: unknown
    virtual = open_bus("virtual", private_channel("virtual"))
    try:
        assert busmod.socket_drops(virtual) is None
    finally:
        virtual.shutdown()


def test_a_run_whose_recorder_socket_dropped_frames_blames_its_log_not_another_sender(
        tmp_path, monkeypatch):
    """A recorder socket whose buffer holds a few frames, read every 20 ms: its bus.log misses
    frames, the nodes' links none. The run fails (its log is incomplete) saying so."""
    from hil import harness
    from hil.cli import main

    monkeypatch.setattr(harness, "RECORDER_RECEIVE_BUFFER_BYTES", 4096)
    out = tmp_path / "run"
    assert main(["run", "--duration", "1", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["bus_log_dropped"] > 0 and s["frames_lost"] == s["bus_log_dropped"]
    assert s["frames_logged"] == s["frames_sent"] - s["bus_log_dropped"]
    assert s["e2e_errors"] == 0 and s["frames_received"] == s["frames_sent"] - 2  # the HIL_CTRLs
    assert s["status"] == (
        f"failed: the harness's bus.log missed {s['bus_log_dropped']} frames that its socket "
        "dropped (bus.log is incomplete; the nodes heard every frame): this machine was too "
        "busy for the recorder to keep up; fewer parallel jobs, or --interface virtual, avoid it")


def assert_carries_a_frame(channel):
    """A frame sent on one bus of ``channel`` comes out of another."""
    a, b = open_bus("udp_multicast", channel), open_bus("udp_multicast", channel)
    try:
        a.send(can.Message(arbitration_id=0x101, data=b"\x02", is_extended_id=False))
        got = b.recv(timeout=1.0)
        assert got is not None and got.arbitration_id == 0x101
    finally:
        a.shutdown()
        b.shutdown()


def without_ipv6(monkeypatch):
    """This machine as one with no IPv6 multicast (a container with IPv6 switched off)."""
    real = busmod.multicast_problem
    monkeypatch.setattr(busmod, "multicast_problem", lambda group, port: (
        "[Errno 97] Address family not supported by protocol" if ":" in group
        else real(group, port)))


def test_without_ipv6_a_private_udp_channel_is_an_ipv4_group_that_carries_frames(monkeypatch):
    without_ipv6(monkeypatch)
    channel = private_channel("udp_multicast")
    group, port = channel.split("@")
    assert group.startswith("239.255.") and int(port) > 0
    assert_carries_a_frame(channel)


def test_a_machine_with_no_working_multicast_gets_one_line_saying_what_to_use(monkeypatch):
    monkeypatch.setattr(busmod, "multicast_problem", lambda group, port: "no route")
    with pytest.raises(UserError) as caught:
        private_channel("udp_multicast")
    message = str(caught.value)
    assert "IPv6: no route; IPv4: no route" in message and "--interface virtual" in message
    assert "\n" not in message


def test_a_two_process_run_over_an_ipv4_group_is_clean(tmp_path, monkeypatch):
    without_ipv6(monkeypatch)
    channel = private_channel("udp_multicast")
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "hil", "run", "--channel", channel, "--duration",
                           "5", "--out", str(out), "--no-progress",
                           "--no-plot"], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["channel"] == channel
    assert summary["frames_lost"] == 0 and summary["frames_logged"] > 2000


def test_a_node_without_ipv6_meets_the_others_on_python_cans_ipv4_group(monkeypatch):
    """Separately started nodes meet on python-can's IPv6 default group, which cannot be
    opened where IPv6 is off: each node there now takes python-can's IPv4 group instead, the
    same choice on every node of the machine, and a frame crosses it."""
    without_ipv6(monkeypatch)
    group, port = busmod.default_channel("udp_multicast", None).rsplit("@", 1)
    assert group == can.interfaces.udp_multicast.UdpMulticastBus.DEFAULT_GROUP_IPv4
    assert port == "43113"
    assert busmod.default_channel("udp_multicast", "ff15::1@46001") == "ff15::1@46001"
    channel = f"{group}@{busmod._free_udp_port()}"  # its group, a port no other test is on
    assert_carries_a_frame(channel)
    monkeypatch.setattr(busmod, "multicast_problem", lambda group, port: "no route")
    with pytest.raises(UserError, match=r"IPv6: no route; IPv4: no route\); use --interface"):
        busmod.default_channel("udp_multicast", None)


def test_a_run_given_a_group_without_a_port_rides_a_port_of_its_own(tmp_path):
    """`run --channel ff15::1` rode python-can's port 43113, the node default, so a node pair
    started by hand on the default channel shared its bus."""
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "hil", "run", "--channel", "ff15::1",
                             "--duration", "0.5", "--no-progress", "--no-plot", "--out", str(out)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    channel = json.loads((out / "summary.json").read_text())["channel"]
    group, port = channel.rsplit("@", 1)
    assert group == "ff15::1" and int(port) != 43113
    assert f"channel {channel}," in result.stderr  # said on the run's first line


@pytest.mark.parametrize("channel,group", [("127.0.0.1@46013", "127.0.0.1"),
                                           ("::1@46013", "::1"), ("127.0.0.1", "127.0.0.1")])
def test_a_unicast_address_is_refused_as_no_multicast_group_before_a_socket_opens(
        tmp_path, monkeypatch, channel, group):
    def no_socket(*args, **kwargs):
        raise AssertionError("a bus was opened")

    with pytest.raises(UserError, match=rf"channel {channel}: {group} is not a multicast group "
                                        r"\(IPv4 224.0.0.0/4, IPv6 ff00::/8"):
        monkeypatch.setattr(can, "Bus", no_socket)
        busmod.open_bus("udp_multicast", busmod.own_channel("udp_multicast", channel))
    monkeypatch.undo()
    result = subprocess.run([sys.executable, "-m", "hil", "run", "--channel", channel,
                             "--out", str(tmp_path / "o")], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2 and "is not a multicast group" in result.stderr
    assert not (tmp_path / "o").exists()


def failing_bus(monkeypatch, which, method, error):
    """The harness's buses opened as virtual ones, the ``which``-th (0: the recorder's, 1: the
    harness's sender) raising ``error`` from its ``method`` (send or recv)."""
    from hil import harness

    opened = []

    def open_bus(interface, channel, **kwargs):  # (the recorder's: receive_buffer_bytes)
        bus = can.Bus(interface="virtual", channel=channel)
        if len(opened) == which:
            def fail(*args, **kwargs):
                raise error
            setattr(bus, method, fail)
        opened.append(bus)
        return bus

    monkeypatch.setattr(harness, "open_bus", open_bus)


@pytest.mark.parametrize("error, said", [
    (OSError(101, os.strerror(101)), f"[Errno 101] {os.strerror(101)}"),
    (can.CanOperationError("failed to send via socket", error_code=101),
     "the virtual bus: failed to send via socket [Error Code 101]"),
], ids=["socket-error", "python-can-error"])
def test_a_bus_that_cannot_send_is_said_to_be_the_bus_not_the_output_folder(
        tmp_path, monkeypatch, capsys, error, said):
    """A socket's error (no file name) read "writing into OUT/: Network is unreachable", and
    python-can's own (it wraps its sockets' errors) ended in a traceback."""
    from hil.cli import main

    failing_bus(monkeypatch, 1, "send", error)
    out = tmp_path / "run"
    assert main(["run", "--interface", "virtual", "--duration", "1", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 1
    assert capsys.readouterr().err.splitlines()[-1] == f"regen-hil: error: {said}; no row recorded"


def test_a_bus_the_recorder_cannot_read_fails_the_run_saying_so(tmp_path, monkeypatch, capsys):
    """The recorder's thread died alone (a traceback on stderr), and the ride went on with no
    bus.log, its status completed."""
    from hil.cli import main

    failing_bus(monkeypatch, 0, "recv", can.CanOperationError("failed to receive"))
    out = tmp_path / "run"
    assert main(["run", "--interface", "virtual", "--duration", "1", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed: the bus: failed to receive"
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("given,shown", [("ff15::1", "ff15::1@43113"),
                                         ("ff15::1@46771", "ff15::1@46771"),
                                         ("239.74.163.2", "239.74.163.2@43113")])
def test_a_nodes_udp_multicast_channel_always_names_its_port(given, shown):
    """A node's READY line gave the default channel as GROUP only, an explicit GROUP@PORT with
    its port: the port (python-can's 43113 unless given) is now always said."""
    assert busmod.default_channel("udp_multicast", given) == shown
    assert busmod.default_channel("udp_multicast", None).endswith("@43113")
    assert busmod.default_channel("virtual", None) == "regen-hil"


def test_what_a_node_sends_on_a_virtual_bus_each_other_bus_gets_as_its_own_plain_message():
    """loops' frames are SentMessage, whose copy (python-can's virtual bus deep-copies a frame
    for each other bus) skips copy's generic path: each receiver still gets a can.Message of
    its own, every field as sent, its payload not shared with the sender's or the other's."""
    import copy

    from hil import loops

    channel = private_channel("virtual")
    sender, *receivers = (open_bus("virtual", channel) for _ in range(3))
    try:
        loops._send(sender, [(0x110, b"\x12\x34\x56"), (0x7F0, bytes(8))])
        for bus in receivers:
            got = [bus.recv(timeout=1.0) for _ in range(2)]
            assert [type(m) for m in got] == [can.Message, can.Message]
            assert [(m.arbitration_id, bytes(m.data), m.dlc, m.is_extended_id, m.is_rx)
                    for m in got] == [(0x110, b"\x12\x34\x56", 3, False, True),
                                      (0x7F0, bytes(8), 8, False, True)]
            got[0].data[0] = 0xFF  # a receiver's payload is its own
        assert receivers[0].recv(timeout=0.1) is None  # each frame came once
    finally:
        for bus in (sender, *receivers):
            bus.shutdown()
    sent = busmod.SentMessage(timestamp=1.5, arbitration_id=0x18FF0001, is_extended_id=True,
                              data=b"\x01\x02", is_fd=True, bitrate_switch=True,
                              error_state_indicator=True, channel=("can", 1))
    twin = copy.deepcopy(sent)
    assert type(twin) is can.Message and twin.equals(sent, timestamp_delta=None)
    assert (twin.channel, twin.bitrate_switch, twin.error_state_indicator) == (("can", 1), True,
                                                                                True)
    assert twin.data == sent.data and twin.data is not sent.data
