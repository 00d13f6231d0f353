"""The bus layer: which python-can interface, which channel, and opening it.

python-can does the transport; this module only chooses. ``udp_multicast`` is the default
between processes (no root, no kernel module; python-can sends with a hop limit of 1, so frames
stay on this machine and its link), ``socketcan`` where the machine has ``vcan``/``can``
devices, ``virtual`` inside one process.
"""

from __future__ import annotations

import copy
import errno
import gc
import inspect
import ipaddress
import logging
import os
import secrets
import socket
import time
from pathlib import Path
from typing import Any, Optional

import can
from can.interfaces.udp_multicast import UdpMulticastBus

from .errors import UserError

INTERFACES = ("udp_multicast", "socketcan", "virtual")
DEFAULT_INTERFACE = "udp_multicast"
#: python-can's udp_multicast port, where a channel names none.
NODE_PORT = inspect.signature(UdpMulticastBus.__init__).parameters["port"].default
#: Where separately started nodes and tools meet by default (python-can's own default group).
DEFAULT_NODE_CHANNEL = {
    "udp_multicast": UdpMulticastBus.DEFAULT_GROUP_IPv6,
    "socketcan": "vcan0",
    "virtual": "regen-hil",
}


class SentMessage(can.Message):
    """A frame this project puts on a bus: a ``can.Message`` in every field. python-can's
    ``virtual`` bus hands each other bus on the channel a ``copy.deepcopy`` of what is sent,
    and ``can.Message.__deepcopy__`` copies the payload's bytearray through copy's generic
    reduce protocol: a lock-step step over ``virtual`` took a quarter more CPU with those
    copies (tests/benchmarks/bench_loop.py). This one makes the same copy, ``bytearray(data)``,
    and hands on a plain ``can.Message``; every other bus reads the fields as they are."""

    __slots__ = ()

    def __deepcopy__(self, memo: Optional[dict[int, Any]]) -> can.Message:
        channel = self.channel
        return can.Message(
            timestamp=self.timestamp, arbitration_id=self.arbitration_id,
            is_extended_id=self.is_extended_id, is_remote_frame=self.is_remote_frame,
            is_error_frame=self.is_error_frame,
            channel=channel if channel is None or isinstance(channel, (str, int))
            else copy.deepcopy(channel, memo),
            dlc=self.dlc, data=bytearray(self.data), is_fd=self.is_fd, is_rx=self.is_rx,
            bitrate_switch=self.bitrate_switch,
            error_state_indicator=self.error_state_indicator)


#: What ``regen-hil node`` takes: a node alone on python-can's in-process bus has nobody to
#: talk to.
NODE_INTERFACES = ("udp_multicast", "socketcan")


def check_interface(interface: str, accepted: tuple[str, ...] = INTERFACES) -> None:
    """Refuse an interface this project does not know, naming those the command ``accepted``
    (one it knows but the command does not take is the command's to refuse, with why)."""
    if interface not in INTERFACES:
        raise UserError(f"unknown interface {interface!r}: choose one of {', '.join(accepted)}")


def check_socketcan_name(channel: str) -> None:
    """Refuse a channel that cannot be a Linux network device's name (up to 15 characters, no
    '/', ':' or white space: a udp_multicast GROUP@PORT given with --interface socketcan),
    before a device of that name is looked for or suggested."""
    if (not 0 < len(channel) <= 15 or channel in (".", "..")
            or any(c in "/:" or c.isspace() for c in channel)):
        raise UserError(f"socketcan channel {channel!r}: not a SocketCAN device name (such as "
                        "vcan0 or can0: up to 15 characters, no '/', ':' or space)")


def _free_udp_port() -> int:
    """A UDP port nobody on this machine is bound to right now (IPv6 where it exists)."""
    for _ in range(50):
        port = 20000 + secrets.randbelow(40000)
        for family, address in ((socket.AF_INET6, "::"), (socket.AF_INET, "0.0.0.0")):
            try:
                with socket.socket(family, socket.SOCK_DGRAM) as probe:
                    probe.bind((address, port))
                    return port
            except OSError:
                continue  # taken, or no such address family here
    raise UserError("no free UDP port found for a private udp_multicast channel")


def _random_groups() -> dict[str, str]:
    """A random multicast group per IP version: IPv6 site-local scope (ff15::/16), IPv4
    organisation-local scope (239.255.0.0/16)."""
    tail = secrets.token_bytes(8)
    words = [f"{tail[i] << 8 | tail[i + 1]:x}" for i in range(0, 6, 2)]
    return {"IPv6": "ff15:7265:6765:6e2d:6869:" + ":".join(words),
            "IPv4": f"239.255.{tail[6]}.{tail[7]}"}


def multicast_problem(group: str, port: int, timeout_s: float = 0.5) -> Optional[str]:
    """None if a frame sent to ``group`` on ``port`` comes back on this machine, else why not
    (no such address family, no route, nothing heard)."""
    buses: list[can.BusABC] = []
    can_log = logging.getLogger("can")
    level = can_log.level
    can_log.setLevel(logging.ERROR)  # not python-can's warning about a bus that failed to open
    try:
        for _ in range(2):
            buses.append(can.Bus(interface="udp_multicast", channel=group, port=port))
        buses[0].send(can.Message(arbitration_id=0x7FF, data=b"probe", is_extended_id=False))
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            msg = buses[1].recv(timeout=left)
            if msg is not None and msg.arbitration_id == 0x7FF:
                return None
        return f"nothing came back within {timeout_s:g} s"
    except (OSError, ValueError, can.CanError) as exc:
        return str(exc) or type(exc).__name__
    finally:
        for bus in buses:
            bus.shutdown()
        can_log.setLevel(level)


def working_family(port: int) -> str:
    """The IP version ("IPv6", else "IPv4") whose multicast works on this machine, checked by
    sending a frame round a random group of each on ``port``; a UserError where neither does."""
    problems = []
    for family, group in _random_groups().items():
        problem = multicast_problem(group, port)
        if problem is None:
            return family
        problems.append(f"{family}: {problem}")
    raise UserError(f"udp_multicast does not work on this machine ({'; '.join(problems)}); "
                    "use --interface virtual (both nodes in one process) or socketcan")


def private_channel(interface: str) -> str:
    """A channel no other run uses.

    For udp_multicast: a random multicast group on a random free port, written ``GROUP@PORT``;
    IPv6 (site-local scope) where multicast over it works on this machine, else IPv4
    (organisation-local scope), each checked by sending a frame round. The port matters as much
    as the group: python-can binds its sockets to the wildcard address, and Linux then delivers
    every group's datagrams for that port to every such socket, so runs on the same port would
    hear each other. For virtual: a random name. SocketCAN needs a device, so it has none.
    """
    check_interface(interface)
    if interface == "udp_multicast":
        port = _free_udp_port()
        return f"{_random_groups()[working_family(port)]}@{port}"
    if interface == "virtual":
        return f"regen-hil-{secrets.token_hex(4)}"
    raise UserError("socketcan needs --channel (a device such as vcan0 or can0)")


def own_channel(interface: str, channel: Optional[str]) -> str:
    """The channel of a ``run`` (or of a replay that starts its own firmware node): ``channel``
    as given, with a free port of its own where a udp_multicast ``GROUP`` names none (python-
    can's port 43113 is where separately started nodes meet: the port, not the group, isolates
    a bus), else a private one (:func:`private_channel`)."""
    if not channel:
        return private_channel(interface)
    if interface == "udp_multicast" and "@" not in channel:
        _check_group(channel, channel)
        return f"{channel}@{_free_udp_port()}"
    return channel


def _check_group(group: str, given: str) -> None:
    """Refuse a udp_multicast group that is no multicast address, before a socket says only
    that it could not be configured."""
    try:
        address = ipaddress.ip_address(group)
    except ValueError:
        raise UserError(f"udp_multicast channel {given}: {group!r} is not an IP address of a "
                        f"multicast group ({MULTICAST_RANGES})") from None
    if not address.is_multicast:
        raise UserError(f"udp_multicast channel {given}: {group} is not a multicast group "
                        f"({MULTICAST_RANGES})")


MULTICAST_RANGES = "IPv4 224.0.0.0/4, IPv6 ff00::/8; e.g. ff15::1@46001"


def open_bus(interface: str, channel: str, receive_own_messages: bool = False,
             receive_buffer_bytes: Optional[int] = None) -> can.BusABC:
    """Open a python-can bus, with errors a user can act on.

    A udp_multicast channel is ``GROUP`` or ``GROUP@PORT`` (python-can's port 43113 by default);
    its socket gets ``receive_buffer_bytes`` of receive buffer (``RECEIVE_BUFFER_BYTES`` by
    default), as far as the kernel allows (``_enlarge_receive_buffer``).
    """
    check_interface(interface)
    if interface == "socketcan":
        check_socketcan_name(channel)
    if interface == "socketcan" and not os.path.exists(f"/sys/class/net/{channel}"):
        raise UserError(f"socketcan device {channel!r} does not exist "
                        f"(create one: ip link add dev {channel} type vcan && ip link set up {channel})")
    if interface == "socketcan" and _link_type(channel) not in (None, ARPHRD_CAN):
        raise UserError(f"socketcan device {channel!r} is no CAN device (a network interface "
                        "of another kind): give a CAN or vcan device (create one: ip link add "
                        "dev vcan0 type vcan && ip link set up vcan0)")
    kwargs: dict[str, Any] = {}
    if interface == "virtual":
        kwargs["receive_own_messages"] = receive_own_messages
    given = channel
    if interface == "udp_multicast" and "@" in channel:
        channel, port = channel.rsplit("@", 1)
        try:
            kwargs["port"] = int(port)
        except ValueError:
            raise UserError(f"udp_multicast channel {given}: port must be a number") from None
        if not 1 <= kwargs["port"] <= 65535:
            raise UserError(f"udp_multicast channel {given}: port must be 1 to 65535")
    if interface == "udp_multicast":
        _check_group(channel, given)
    failure = ""
    bus_log = logging.getLogger("can.bus")
    level = bus_log.level
    bus_log.setLevel(logging.ERROR)  # a bus that failed half-way is collected here, with a
    try:  # "was not properly shut down" warning: the error below says it all, on one line
        try:
            bus = can.Bus(interface=interface, channel=channel, **kwargs)
        except (OSError, ValueError, can.CanError, ImportError) as exc:
            failure = f"cannot open {interface} bus on {given!r}: {exc}{_why(exc, kwargs)}"
        if failure:
            gc.collect()
    finally:
        bus_log.setLevel(level)
    if failure:
        raise UserError(failure)
    if interface == "udp_multicast":
        _enlarge_receive_buffer(bus.fileno(), receive_buffer_bytes or RECEIVE_BUFFER_BYTES)
    return bus


def _why(exc: BaseException, kwargs: dict[str, Any]) -> str:
    """What python-can's "could not create or configure socket" leaves out: the OS error
    under it, and for a port in use what to do (a function, so that no reference to the
    failed bus outlives the gc.collect() that quiets its warning)."""
    cause = exc.__cause__
    if not isinstance(cause, OSError) or not cause.strerror or cause.strerror in str(exc):
        return ""
    if cause.errno == errno.EADDRINUSE:
        return (f" (port {kwargs.get('port', NODE_PORT)} is held by another program's socket: "
                "give a free one, --channel GROUP@PORT)")
    return f" ({cause.strerror})"


#: /sys/class/net/DEVICE/type of a CAN device (linux/if_arp.h), a vcan's too.
ARPHRD_CAN = 280


def _link_type(device: str) -> Optional[int]:
    """The kernel's link type of network device ``device`` (None where it cannot be read)."""
    try:
        return int(Path(f"/sys/class/net/{device}/type").read_text().strip())
    except (OSError, ValueError):
        return None


RECEIVE_BUFFER_BYTES = 8 << 20
#: The harness's recorder's: the one connection that must hear every frame, and the one a busy
#: machine leaves behind (some 40 s of lock-step traffic, where the kernel grants it: root or
#: CAP_NET_ADMIN; anyone else gets net.core.rmem_max, as every other socket).
RECORDER_RECEIVE_BUFFER_BYTES = 32 << 20


def _enlarge_receive_buffer(fd: int, size: int = RECEIVE_BUFFER_BYTES) -> None:
    """Give a UDP socket room for a few seconds of frames.

    The kernel's default (about 200 kB, some 200 datagrams) overflows when a busy machine leaves
    a receiver unscheduled for a tenth of a second, and UDP then drops frames silently. Root may
    exceed net.core.rmem_max (SO_RCVBUFFORCE); anyone else gets what rmem_max allows.
    """
    with socket.socket(fileno=os.dup(fd)) as sock:  # the same socket, IPv6 or IPv4
        for option in (getattr(socket, "SO_RCVBUFFORCE", None), socket.SO_RCVBUF):
            if option is None:
                continue
            try:
                sock.setsockopt(socket.SOL_SOCKET, option, size)
                return
            except OSError:
                continue


def default_channel(interface: str, channel: Optional[str]) -> str:
    """``channel``, or where separately started nodes meet: for udp_multicast python-can's
    IPv6 default group, or its IPv4 one (239.74.163.2) on a machine where IPv6 multicast does
    not work (a container with IPv6 off), so that every node there makes the same choice. The
    check rides a random group on a free port, never the meeting place itself. A udp_multicast
    channel is written with its port, python-can's 43113 where none was given
    (``GROUP@43113``), so a READY line or a report says the whole address."""
    if not channel:
        if interface == "udp_multicast" and working_family(_free_udp_port()) == "IPv4":
            channel = UdpMulticastBus.DEFAULT_GROUP_IPv4
        else:
            channel = DEFAULT_NODE_CHANNEL[interface]
    if interface == "udp_multicast" and "@" not in channel:
        _check_group(channel, channel)
        return f"{channel}@{NODE_PORT}"
    return channel


#: Where Linux lists each UDP socket, with the datagrams it dropped (its ``drops`` column).
PROC_NET_UDP = ("/proc/net/udp", "/proc/net/udp6")


def socket_drops(bus: can.BusABC) -> Optional[int]:
    """The datagrams a udp_multicast bus's socket lost because its receive buffer was full (the
    kernel's count, since the socket opened); None where unknown: another interface, not
    Linux, or the socket not listed (closed). Read it before ``bus.shutdown()``."""
    if not isinstance(bus, UdpMulticastBus):
        return None
    try:
        inode = str(os.fstat(bus.fileno()).st_ino)
    except (OSError, ValueError):
        return None
    for table in PROC_NET_UDP:
        try:
            with open(table, encoding="ascii") as file:
                header = file.readline().split()
                lines = file.readlines()
        except OSError:
            continue  # not Linux, or no IPv6 there
        # Counted from the end: the header's "tx_queue rx_queue" and "tr tm->when" are one
        # field each in the rows ("00000000:00000000"), and the columns after them are alike.
        if not header or header[-1] != "drops" or "inode" not in header:
            continue
        at = header.index("inode") - len(header)
        for line in lines:
            fields = line.split()
            if len(fields) >= -at and fields[at] == inode and fields[-1].isdigit():
                return int(fields[-1])
    return None
