"""``regen-hil``: the command line, a thin layer over ``hil.harness`` and friends."""

from __future__ import annotations

import argparse
import contextlib
import errno
import faulthandler
import json
import math
import os
import re
import signal
import sys
import textwrap
from pathlib import Path
from typing import Any, NoReturn, Optional, Sequence

import can

from . import bus as busmod
from . import catalogue, outdir, reproduce
from .errors import UserError, close_match
from .outdir import check_can_create, choose_out_dir
from . import interrupts
from .interrupts import (deferred, exit_status, hang_up_on_broken_pipe, interrupted_status,
                         signals_request_stop, terminate_as_interrupt)
from .node_report import ReportClaim, report_exists
from .recorder import LOG_FILES, record_rate_hz
from .params import refuse_repeated

EPILOG_NODE_BUS = """bus options:
  udp_multicast  python-can over UDP multicast on this machine: no root, no kernel module (default)
  socketcan      a Linux CAN device such as vcan0 or can0 (--channel names it)"""
EPILOG_BUS = EPILOG_NODE_BUS + """
  virtual        python-can's in-process bus; `run` then runs both nodes as threads"""

#: The exit statuses every command gives (README, "Commands").
EPILOG_EXIT = """exit status:
  0            completed (replay --check: every command agrees; dbc check: no problem;
               reproduce: every figure within tolerance)
  1            failed: a ride or replay that failed, a replay --check that differs, a dbc
               check problem, a reproduce figure out of tolerance, output into a pipe that
               closed early (| head)
  2            bad input or usage: one line naming the file, line and field, no output folder
  130 143 129  interrupted by Ctrl-C, SIGTERM or SIGHUP (128 + the signal's number)"""

EXAMPLES_RUN = """examples:
  regen-hil run --duration 60 --out runs/urban
  regen-hil run --scenario m365-coast --set firmware.kers_level=weak --bus-log asc
  regen-hil run --interface socketcan --channel vcan0 --mode realtime"""

EXAMPLES_SIL = """examples:
  regen-hil sil --scenario m365-coast --bus-log --out runs/coast
  regen-hil sil --vehicle m365 --set firmware.max_regen_current_a=25 --duration 60
  regen-hil sil --scenario ev-throttle-brake      # a study preset: its study plant"""

EXAMPLES_NODE = """examples (two shells, or a real controller in place of one side):
  regen-hil node firmware --channel ff15::1@46001
  regen-hil node plant --channel ff15::1@46001 --duration 30 --out runs/pair
  regen-hil node firmware --interface socketcan --channel can0 --wait-start --report fw.json"""

EXAMPLES_REPLAY = """examples:
  regen-hil replay runs/RUN/bus.log --check          # exit 1 where the firmware now differs
  regen-hil replay runs/RUN/bus.log --set firmware.kers_level=strong --out runs/strong
  regen-hil replay bench.csv --scenario m365-urban --duration 30
  regen-hil replay capture.blf --log-channel 1 --interface udp_multicast"""


VEHICLE_HELP = ("ride this vehicle in place of the scenario's own: a built-in's name "
                "(`regen-hil list vehicles`) or a vehicle TOML path, from the working folder")


def _scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default=catalogue.DEFAULT_SCENARIO, metavar="S",
                   help="built-in scenario name (`regen-hil list` shows them) or path to a "
                        f"scenario TOML (default: {catalogue.DEFAULT_SCENARIO})")
    p.add_argument("--vehicle", default=None, metavar="NAME|PATH", help=VEHICLE_HELP)
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated seconds to run (default: the scenario's length)")
    p.add_argument("--seed", type=int, default=None, help="sensor-noise seed (default: the scenario's)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="overrides",
                   help="override a parameter, e.g. --set firmware.kers_level=strong "
                        "(repeatable; `regen-hil params` lists them)")


def _output_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=outdir.folder_arg, default=None, metavar="DIR",
                   help="output folder (default: runs/<scenario>-<timestamp>/)")
    p.add_argument("--record-hz", type=float, default=None, metavar="N",
                   help="signals.csv sample rate in Hz: the control rate divided by a whole "
                        "number, any other is refused (default: 100 Hz, or where the control "
                        "rate is no multiple of 100, the highest such rate below 100)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _no_plot_option(p, "run.png")


def _no_plot_option(p: argparse.ArgumentParser, png: str, each: str = "ride") -> None:
    p.add_argument("--no-plot", action="store_true",
                   help=f"draw no {png}: everything else is written as with it (half a second "
                        f"to two less a {each}, for scripted batches)")


def _bus_options(p: argparse.ArgumentParser, node: bool) -> None:
    p.add_argument("--interface", default=busmod.DEFAULT_INTERFACE, metavar="I",
                   help="python-can interface: udp_multicast (default) or socketcan"
                   if node else
                   "python-can interface: udp_multicast (default), socketcan or virtual")
    p.add_argument("--channel", default=None, metavar="C",
                   help=("bus channel; for udp_multicast GROUP or GROUP@PORT (default: "
                         f"python-can's group {busmod.DEFAULT_NODE_CHANNEL['udp_multicast']} "
                         "on its port 43113, or its IPv4 group 239.74.163.2 where IPv6 "
                         "multicast does not work; vcan0 for socketcan). The PORT is what isolates a "
                         "pair: python-can binds the wildcard address, so nodes on the same "
                         "port hear each other whatever their groups; give each firmware/plant "
                         "pair its own, e.g. --channel ff15::1@46001 on both sides")
                   if node else
                   "bus channel; for udp_multicast GROUP or GROUP@PORT (default: a private group and "
                   "port per run, printed at start; a GROUP without @PORT gets a free port of "
                   "the run's own, not the node default 43113)")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="lockstep: one control period at a time as fast as the bus allows, no "
                        "frame lost (default); realtime: paced to the wall clock")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("regen-hil")
    except PackageNotFoundError:  # run from a source tree that is not installed
        return "(not installed)"


#: The command line being parsed (``Parser.parse_args``), for an error to name what it gave.
_ARGV: tuple[str, ...] = ()


def _option_value(argv: Sequence[str], option: str) -> Optional[str]:
    """The value given to ``option`` in ``argv`` (``--opt V`` or ``--opt=V``, also with the
    abbreviation argparse takes for it, ``--op V``), else None."""
    for i, item in enumerate(argv):
        name, equals, value = item.partition("=")
        if len(name) > 2 and name.startswith("--") and option.startswith(name):
            if equals:
                return value
            if i + 1 < len(argv):
                return argv[i + 1]
    return None


class Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (the usage is one `--help` away), exit status 2."""

    def error(self, message: str) -> NoReturn:
        chose = re.match(r"argument \S+: invalid choice: '([^']*)' \(choose from (.*)\)$",
                         message)
        if chose is not None:  # a misspelt command or choice: the one meant, where clear
            near = close_match(chose.group(1), re.findall(r"'([^']*)'", chose.group(2)),
                               cutoff=0.6)
            if near is not None:
                message += f"; did you mean {near}?"
        if re.fullmatch(r"argument (--resume|--vary)( \S+)?: not allowed with argument "
                        r"(--resume|--vary)( \S+)?", message):  # in this parser's own words
            folder = _option_value(_ARGV, "--resume") or "DIR"
            message = f"--resume takes the sweep from {folder}/summary.json; drop --vary"
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def parse_args(self, args: Optional[Sequence[str]] = None,  # type: ignore[override]
                   namespace: Optional[argparse.Namespace] = None) -> argparse.Namespace:
        global _ARGV
        _ARGV = tuple(sys.argv[1:] if args is None else args)  # for ``error``'s words
        """As argparse's, but an option no parser knows is refused by the (sub)command it was
        given to, with the option meant where one is close: argparse's top parser said
        ``regen-hil: error: unrecognized arguments: --duraton`` for ``regen-hil run
        --duraton``, pointing at the wrong help."""
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            command = self._command_of(parsed)
            listed = [a for a in command._actions if not a.option_strings and a.nargs == "*"]
            if listed and not any(e.startswith("-") for e in extras):
                # ``reproduce gokart --out DIR hev``: argparse ends a list of positionals at
                # the first option and leaves the names after it over; they are more of it
                given = getattr(parsed, listed[0].dest)
                setattr(parsed, listed[0].dest,
                        (list(given) if given is not listed[0].default else []) + extras)
                return parsed
            message = f"unrecognized arguments: {' '.join(extras)}"
            options = list(command._option_string_actions)
            near = close_match(extras[0].split("=", 1)[0], options, cutoff=0.6) \
                if extras[0].startswith("--") else None
            command.error(message + (f"; did you mean {near}?" if near else ""))
        return parsed

    def _command_of(self, parsed: argparse.Namespace) -> argparse.ArgumentParser:
        """The deepest (sub)command ``parsed`` was given: ``regen-hil dbc frames``'s parser."""
        parser: argparse.ArgumentParser = self
        while True:
            actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
            chosen = getattr(parsed, actions[0].dest, None) if actions else None
            if chosen is None:
                return parser
            parser = actions[0].choices[chosen]


def bus_log_format(text: str) -> str:
    """``--bus-log``'s value: a format of ``LOG_FILES``. Its value is optional, so a recording
    written straight after it (``replay --bus-log ride.log``) is taken for the format: say so."""
    if text in LOG_FILES:
        return text
    near = close_match(text, list(LOG_FILES), cutoff=0.6)
    hint = (": a recording's name? its value is optional, so put the recording before "
            "--bus-log, or give the format (--bus-log candump)") if "." in text or "/" in text \
        else f"; did you mean {near}?" if near else ""
    raise argparse.ArgumentTypeError(f"{text!r} is no log format (candump, asc or blf){hint}")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="regen-hil",
        description="E-scooter regenerative-braking firmware and its CAN hardware-in-the-loop "
                    "harness. Start with `regen-hil run`.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=f"{EPILOG_BUS}\n\n{EPILOG_EXIT}")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser(
        "run", formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=f"{EXAMPLES_RUN}\n\n{EPILOG_BUS}",
        help="HIL ride: plant and firmware as two processes talking CAN",
        description=(
            "Run a scenario as a hardware-in-the-loop test: the plant (scooter, battery, ionistor\n"
            "bank, sensors, rider) and the firmware core run as two OS processes that exchange\n"
            "only CAN frames (dbc/scooter.dbc) through python-can. Writes bus.log (candump -L,\n"
            "every frame; or bus.asc / bus.blf), signals.csv, summary.json and run.png into the\n"
            "output folder and prints a summary."))
    _scenario_options(run)
    _bus_options(run, node=False)
    _output_options(run)
    run.add_argument("--bus-log", nargs="?", const="candump", default="candump",
                     type=bus_log_format, metavar="FORMAT", dest="log_format",
                     help="bus log format, candump|asc|blf (a run always writes one; sil's "
                          "option of the same name): candump -L text (bus.log, the default), "
                          "Vector ASC (bus.asc) or Vector BLF (bus.blf); python-can reads all "
                          "three, can-utils the candump log (and ASC through asc2log), Vector "
                          "tools ASC and BLF")
    # --log-format: this option's old name (before it was spelt --bus-log, as sil's is), kept
    # unlisted so that scripts giving it still work.
    run.add_argument("--log-format", type=bus_log_format, dest="log_format",
                     default=argparse.SUPPRESS, help=argparse.SUPPRESS)

    sil = sub.add_parser(
        "sil", help="the same closed loop in one process, no bus",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EXAMPLES_SIL,
        description=textwrap.fill(
                    "Software-in-the-loop: plant and firmware in one process with no bus; frames "
                    "are still encoded and decoded with the DBC, so signals.csv is byte-identical "
                    "to `run --mode lockstep` for the same scenario and seed. Writes signals.csv, "
                    "summary.json and run.png.", 80))
    _scenario_options(sil)
    _output_options(sil)
    sil.add_argument("--bus-log", nargs="?", const="candump", default=None,
                     type=bus_log_format, metavar="FORMAT",
                     help="also log every frame, as a lock-step run's bus.log (candump, the "
                          "default; or asc, blf): the same frames, stamped the same way, "
                          "without the harness's HIL_CTRL START and STOP")

    node = sub.add_parser(
        "node", formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=f"{EXAMPLES_NODE}\n\n{EPILOG_NODE_BUS}",
        help="run one side alone (firmware or plant) on a bus",
        description=(
            "Run the firmware or the plant alone on a bus, so the other side can be real\n"
            "hardware, another tool or a node in another shell.\n\n"
            "Either side may start first: in lock-step the firmware steps once per SENSOR_ADC,\n"
            "and the plant sends each period's frames once and waits up to 10 s for each\n"
            "ESC_CMD; until a firmware has answered (it may start up to 10 s after the plant),\n"
            "the plant sends its HIL_CTRL START and the first period's frames again after\n"
            "each 0.5 s of silence (one without --wait-start, which leads its ride;\n"
            "first_period_resends in its report), so a late firmware checks that START too.\n"
            "With --wait-start a node waits up to 120 s for a HIL_CTRL START frame (id 0x7F0, as\n"
            "`run` and `replay` send); without it the plant leads the ride: it sends HIL_CTRL\n"
            "START before its first step and STOP after its last, however it ends. The plant\n"
            "stops at the end of the scenario (--duration); the firmware on HIL_CTRL STOP,\n"
            "Ctrl-C, SIGTERM or SIGHUP, or after 60 s without a frame from the plant (either\n"
            "mode, exit 1). Either side takes Ctrl-C, SIGTERM and SIGHUP (also a broken stdout or\n"
            "stderr pipe) as a stop request: it closes its files and writes its report.\n"
            "The firmware's parameters are its own --scenario's and --set's. START states the\n"
            "control period and the mode: a firmware that runs another refuses it in one line\n"
            "(exit 1) and tells the plant, which says so too. STOP states how the plant's ride\n"
            "ended, and the firmware ends the same way. A START mid-ride (a plant restarted)\n"
            "starts the firmware afresh, as at power-up, and says so. In lock-step a healthy\n"
            "bus loses no frame, so any E2E error (CRC, alive-counter jump) fails the node:\n"
            "another pair on the same channel; each pair needs its own PORT (--channel).\n\n"
            "Each node prints READY <pid> <role> <interface> <channel> once it listens, and one\n"
            "line at the end: how it ended, its steps, what it wrote. It writes nothing unless\n"
            "asked: the plant signals.csv into --out, either node its report to --report (folders\n"
            "made as needed). Exit status 0 completed, 1 failed (or the plant's ride, its STOP\n"
            "says, interrupted), 2 bad input, 128 + the signal's number when a signal to it\n"
            "stopped it (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP)."))
    node.add_argument("role", choices=("firmware", "plant"), help="the side to run")
    _scenario_options(node)
    _bus_options(node, node=True)
    node.add_argument("--wait-start", action="store_true",
                      help="wait for a HIL_CTRL START frame before the first step (and, for the "
                           "plant, leave START and STOP to whoever sends them)")
    node.add_argument("--out", type=outdir.folder_arg, default=None, metavar="DIR",
                      help="plant only: write signals.csv into DIR")
    node.add_argument("--record-hz", type=float, default=None, metavar="N",
                      help="plant only: signals.csv sample rate in Hz: the control rate divided "
                           "by a whole number, any other is refused (default: 100 Hz, or where "
                           "the control rate is no multiple of 100, the highest such rate below "
                           "100)")
    node.add_argument("--report", type=Path, default=None, metavar="FILE",
                      help="write the node's counters and status as JSON to FILE (at the end, "
                           "also when it failed or was interrupted)")
    node.add_argument("--progress", action="store_true",
                      help="the plant: print PROGRESS <step> <total> lines (used by `run`); the "
                           "firmware, which rides until the plant's STOP, knows no total and "
                           "prints none")

    dbc = sub.add_parser("dbc", help="DBC tools")
    dbc_sub = dbc.add_subparsers(dest="dbc_command", metavar="ACTION")
    check = dbc_sub.add_parser(
        "check", help="lint the DBC and print the bus load",
        description="Strict cantools load, signal overlaps and ranges, E2E layout, missing cycle "
                    "times (a GenMsgSendType Event message needs none), then the per-message and "
                    "total worst-case bus load (55 + 10 n bits per standard frame, 80 + 10 n per "
                    "extended one, as can-utils' canbusload counts) at the DBC's Baudrate (500 "
                    "kbit/s if it gives none). Each problem is printed as "
                    "FILE:LINE: text, as a compiler does. Exit 1 on any problem.")
    check.add_argument("file", nargs="?", type=Path, default=None, metavar="FILE",
                       help="DBC file (default: the project's dbc/scooter.dbc)")
    check.add_argument("--control-period", type=float, default=None, metavar="S",
                       help="the load as the nodes send at this firmware.control_period_s: "
                            "ESC_CMD, SENSOR_ADC and WHEEL_SPEED every period whatever their "
                            "GenMsgCycleTime, the others every whole number of periods (a "
                            "cycle the period does not divide is a problem); in seconds, e.g. "
                            "0.001 (default: each message at its GenMsgCycleTime)")
    c_header = dbc_sub.add_parser(
        "c-header", help="write the C pack/unpack code for the DBC",
        description="Write <db>.h and <db>.c (e.g. scooter.h, scooter.c) into OUTDIR with "
                    "cantools' C generator: one struct per message, <db>_<message>_pack/_unpack, "
                    "per-signal _encode/_decode/_is_in_range, and frame id, length and cycle-time "
                    "defines; and e2e_p01.h, e2e_p01.c: the E2E profile 1 CRC and alive counter "
                    "every frame carries (e2e_p01_protect, e2e_p01_check). Encoders round to the nearest raw step as cantools does in Python "
                    "and clamp to the DBC range as the codec does (link with -lm). Compiles with gcc -Wall -Werror. Prints the paths it wrote. The DBC "
                    "must be a usable CAN database first (no name or id twice, nothing cantools' "
                    "strict load refuses, frames of at most 8 bytes); on such a problem, or if a "
                    "file would be replaced without --force, nothing is written and the exit "
                    "status is 2.")
    c_header.add_argument("outdir", type=Path, metavar="OUTDIR",
                          help="folder to write into (created if missing)")
    c_header.add_argument("--dbc", type=Path, default=None, metavar="FILE",
                          help="DBC file (default: the project's dbc/scooter.dbc)")
    c_header.add_argument("--force", action="store_true",
                          help="replace the files if OUTDIR already has them (default: refuse)")
    frames = dbc_sub.add_parser(
        "frames", formatter_class=argparse.RawDescriptionHelpFormatter,
        help="print a bus log's frames decoded, with their E2E verdicts, or --stats per message",
        description="Print each frame of a bus log (candump -L .log, Vector .asc or .blf: a\n"
                    "run's bus.log or a bench capture) on one line, decoded with the project's\n"
                    "DBC (or --dbc FILE's): time in seconds from the log's earliest frame (it\n"
                    "need not be the first line), the channel where the log has several, the\n"
                    "id in hex, the message and its signals (units, value-table names,\n"
                    "FaultBits' set bits by name), then the E2E verdict: ok, CRC error,\n"
                    "counter jump A -> B (N frames lost: the counter runs 0..14, so 2 -> 4 is\n"
                    "1 lost, 5 -> 1 is 10), repeated counter (a stale frame), invalid counter\n"
                    "15 (0..14: 15 is no counter value);"
                    " and \"; late: ...\" where a frame came more than 1.5 cycle times\n"
                    "(GenMsgCycleTime; in a log whose HIL_CTRL START states another control\n"
                    "period, the cycle the nodes send at it) after the previous one of its id.\n"
                    "A frame of the wrong length is printed raw as malformed, one not in the\n"
                    "DBC raw as unknown; a remote frame with its DLC, an error frame with its\n"
                    "error classes (candump).\n"
                    "The alive counter is checked per id with the firmware's monitor, any step\n"
                    "over 1 a jump (the firmware accepts up to e2e_max_counter_delta); frames\n"
                    "with a CRC error or the wrong length do not count, and the counter may step\n"
                    "over them: each error is reported once, at its frame. Verdicts do not\n"
                    "depend on the filters. The whole log is checked before anything is printed:\n"
                    "a bad line is one error naming the file and line, exit 2 (a log with no\n"
                    "whole frame: exit 2). A truncated log (its writer killed) is read as far as\n"
                    "it is whole, with one line on stderr saying where it ends; the exit status\n"
                    "is then as for a whole log. Where the options pick no frame it says so on\n"
                    "stderr and exits 1, as grep does.",
        epilog="examples:\n"
               "  regen-hil dbc frames runs/RUN/bus.log --message ESC_CMD --start 10 --end 10.1\n"
               "  regen-hil dbc frames capture.asc --errors      # only the frames with an error\n"
               "  regen-hil dbc frames capture.blf --stats       # periods and errors per message\n"
               "  regen-hil dbc frames runs/RUN/bus.log | grep -v 'E2E ok$'\n"
               "  candump -L can0 | regen-hil dbc frames - --stats   # Ctrl-C: the table\n"
               "\n"
               "a line (one per frame):\n"
               "  0.004480  100  ESC_CMD(ESC_CMD_CRC: 124, ESC_CMD_Counter: 2, SupercapSwitch: "
               "Closed, BrakeLight: Off, MotorCurrentCmd: 0.00 A, SupercapCurrentCmd: 0.00 A)  "
               "E2E ok")
    frames.add_argument("log", type=Path, metavar="LOG",
                        help="bus log (.log, .asc, .blf); - for standard input, or a pipe: "
                             "read to its end (or Ctrl-C) first, its format told by its first "
                             "bytes (candump -L can0 | regen-hil dbc frames -)")
    frames.add_argument("--message", action="append", default=[], metavar="NAME",
                        help="only this message: a DBC name, or an id in hex as candump "
                             "writes it, also one not in the DBC (110, or 0x110; 00000110, 8 "
                             "digits: the 29-bit id); repeatable")
    frames.add_argument("--start", type=float, default=None, metavar="S",
                        help="only frames from S seconds after the log's earliest frame")
    frames.add_argument("--end", type=float, default=None, metavar="S",
                        help="only frames up to S seconds after the log's earliest frame")
    frames.add_argument("--errors", action="store_true",
                        help="only error frames and frames with an E2E error (CRC, counter) or a "
                             "malformed length")
    frames.add_argument("--log-channel", metavar="CH",
                        help="only this channel of a log of several buses (candump: the "
                             "interface, e.g. can0; ASC, BLF: its number, 1, 2, ...)")
    frames.add_argument("--dbc", type=Path, default=None, metavar="FILE",
                        help="DBC file to decode with (default: the project's dbc/scooter.dbc), "
                             "e.g. the one a bench capture was made with; E2E verdicts for its "
                             "messages with <NAME>_CRC and <NAME>_Counter signals")
    frames.add_argument("--stats", action="store_true",
                        help="instead of frames, a table per message: count, the bus load the "
                             "frames put on the bus over the log's span, or --start to --end (dbc check's bit count, at "
                             "the DBC's Baudrate), mean/min/max period (ms) against the DBC's "
                             "cycle time, late frames, CRC errors, counter jumps and repeats, "
                             "malformed frames; and the totals, the load against the DBC's worst case (of the "
                             "--message ones)")
    dbc_sub.add_parser(
        "path", help="print where the installed DBC file is",
        description="Print the path of the DBC the harness and the firmware use (inside the "
                    "installed package), for other tools: "
                    "python -m cantools decode \"$(regen-hil dbc path)\" < runs/RUN/bus.log")

    params = sub.add_parser(
        "params", help="list the parameters of a vehicle",
        description="List the parameters a vehicle's rides read, with value, unit and meaning; "
                    "each name works in a scenario's [set] table and with --set NAME=VALUE. "
                    "The others (another layout's parts, another battery or tyre model's "
                    "constants, ...) are refused there as the vehicle stands; --all lists them "
                    "too, each with the reason it is refused.")
    params.add_argument("vehicle", nargs="?", default=None, metavar="VEHICLE",
                        help="preset name or vehicle TOML path (default: m365-bench)")
    params.add_argument("--vehicle", dest="vehicle_option", default=None, metavar="NAME|PATH",
                        help="the same as VEHICLE, spelt as the other commands take it")
    params.add_argument("--all", action="store_true",
                        help="also list the parameters refused as the vehicle stands, with why")
    lst = sub.add_parser(
        "list", help="the built-in scenarios, vehicles, speed profiles and studies",
        description="List the built-in scenarios (with their vehicle and length), vehicle "
                    "presets, speed profiles (length, distance, top speed) and published "
                    "studies, each with what it is.")
    lst.add_argument("kind", nargs="?", choices=catalogue.KINDS, metavar="KIND",
                     help=f"one of {', '.join(catalogue.KINDS)} (default: all four)")
    lst.add_argument("--path", action="store_true",
                     help="print each built-in scenario's, vehicle's or profile's installed "
                          "file instead, one path a line (to copy one and edit it)")
    reproduce.add_parser(sub)

    rep = sub.add_parser(
        "replay", formatter_class=argparse.RawDescriptionHelpFormatter,
        help="feed a recorded bus log or bench CSV to the firmware and compare its commands",
        description="Replay a recording into the firmware core, in the plant's place (no plant\n"
                    "is simulated): a bus log (candump -L .log, Vector .asc or .blf: a run's\n"
                    "bus.log or a bench capture) or a bench CSV. The firmware steps once per\n"
                    "recorded SENSOR_ADC, as in lock-step, and each ESC_CMD it sends is compared\n"
                    "with the recorded one. A lock-step run's bus.log replays bit for bit; after\n"
                    "a firmware change it shows where the commands start to differ. Writes\n"
                    "replay.csv (replayed and recorded commands per step), bus.log (the replayed\n"
                    "session), summary.json and replay.png (and the firmware node's\n"
                    "firmware.json with --interface).",
        epilog="bench CSV columns: t_s, then per input its raw counts or its physical value\n"
               "  bus_current_counts | bus_current_a          battery_voltage_counts | battery_voltage_v\n"
               "  supercap_voltage_counts | supercap_voltage_v supercap_current_counts | supercap_current_a\n"
               "  hall_period_us | speed_mps                  throttle_counts | throttle (0..1)\n"
               "  brake_counts | brake (0..1)\n"
               "optional: hall_edges, speed_target_mps (sends SPEED_TARGET), and the recorded\n"
               "  motor_current_cmd_a, supercap_switch, supercap_current_cmd_a to compare with.\n"
               "Physical values go through the vehicle's sensor chain (ACS712, dividers, ADS1015,\n"
               "Hall timing, handlebar ADC) without noise. A run's signals.csv is a bench CSV.\n\n"
               + EXAMPLES_REPLAY)
    rep.add_argument("recording", type=Path, metavar="RECORDING",
                     help="bus log (.log, .asc, .blf) or bench CSV (.csv)")
    rep.add_argument("--scenario", default=None, metavar="S",
                     help="scenario whose vehicle's firmware is replayed (default: the one named "
                          "in a summary.json beside the recording, else m365-urban)")
    rep.add_argument("--vehicle", default=None, metavar="NAME|PATH",
                     help=VEHICLE_HELP + " (default: the one a summary.json beside the "
                          "recording names, else the scenario's)")
    rep.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="overrides",
                     help="override a firmware parameter for the replay (repeatable; of "
                          "the plant only a bench CSV's sensor chain, plant.sensors.* and the "
                          "Hall geometry, is read: other plant.* are refused); with a "
                          "summary.json beside the recording its overrides come first")
    rep.add_argument("--out", type=outdir.folder_arg, default=None, metavar="DIR",
                     help="output folder (default: runs/replay-<recording>-<timestamp>/)")
    rep.add_argument("--duration", type=float, default=None, metavar="S",
                     help="replay only the recording's first S seconds (default: all of it)")
    rep.add_argument("--interface", default=None, metavar="I",
                     help="replay over this python-can bus (udp_multicast, socketcan, virtual), "
                          "the firmware as its own node process (a thread for virtual); "
                          "default: no bus, the firmware in this process")
    rep.add_argument("--channel", default=None, metavar="C",
                     help="bus channel (default: a private one per replay; with "
                          "--external-firmware the node default, as `regen-hil node`)")
    rep.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                     help="with --interface: lockstep waits for each ESC_CMD (default); realtime "
                          "sends every control period on the wall clock and compares the latest "
                          "command (for a controller on its own clock: close, not exact)")
    rep.add_argument("--external-firmware", action="store_true",
                     help="start no firmware node: the one already on the bus answers "
                          "(another `regen-hil node firmware`, a tool, a real controller)")
    rep.add_argument("--log-channel", metavar="CH",
                     help="a bus log of several buses (candump -L any, a two-channel ASC or "
                          "BLF): replay the DBC's frames of this channel (candump: the "
                          "interface, e.g. can0; ASC, BLF: its number, 1, 2, ...)")
    rep.add_argument("--bus-log", nargs="?", const="candump", default="candump",
                     type=bus_log_format, metavar="FORMAT", dest="log_format",
                     help="the replayed session's log format, as run's: candump -L text "
                          "(bus.log, the default), Vector ASC (bus.asc) or BLF (bus.blf)")
    rep.add_argument("--check", action="store_true",
                     help="exit 1 when any recorded command, or a bus log's firmware state "
                          "or fault bits (FW_STATUS), differs from the replayed one")
    rep.add_argument("--no-progress", action="store_true", help="no progress display")
    _no_plot_option(rep, "replay.png")

    sw = sub.add_parser(
        "sweep", help="ride a scenario in SIL for every combination of parameter values",
        description=textwrap.fill(
                    "Ride one scenario in SIL (one process per case, no bus) for every "
                    "combination of the --vary values, on all cores, and tabulate per case the "
                    "energy recovered, its share of the battery's output, the battery's peak and "
                    "RMS current, the end SOC and the fault steps. Writes sweep.csv (a row per "
                    "case as it finishes: a stopped sweep keeps its finished cases, and "
                    "--resume DIR finishes it), "
                    "summary.json (every figure, with units) and sweep.png (the figures against "
                    "the first varied parameter, a line per combination of the others). A "
                    "scenario on a study preset (vehicles ev-speed-pi, ev-iswara, hev-brake, "
                    "awd-regen; built-in scenarios ev-throttle-brake, ev-iswara-throttle-brake, "
                    "hev-coast-brake, awd-throttle-coast) rides its study plant, as sil does; "
                    "its fault steps and battery voltage are blank.", 80),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  regen-hil sweep --scenario m365-coast --vary firmware.kers_level=weak,medium,"
               "strong \\\n      --vary plant.vehicle.rider_mass_kg=60,80,100\n"
               "  regen-hil sweep --scenario awd-throttle-coast "
               "--vary plant.study.coast_mode=LOW,HIGH")
    _scenario_options(sw)
    sw.set_defaults(scenario=None)  # (m365-urban: None tells a --scenario given to --resume)
    what = sw.add_mutually_exclusive_group(required=True)
    what.add_argument("--vary", action="append", metavar="NAME=V1,V2,...",
                      help="a parameter and the values to ride it at (repeatable; the sweep "
                           "rides every combination; `regen-hil params` lists the names); a "
                           "number's may be a START:STOP:STEP range, e.g. 10:25:5")
    what.add_argument("--resume", type=Path, default=None, metavar="DIR",
                      help="finish the sweep in DIR, one stopped by Ctrl-C, a signal, a failed "
                           "case or a kill: the same sweep (its summary.json keeps the "
                           "scenario, --vary, --set, --duration, --seed and --vehicle, which "
                           "are not given again), its finished rows in sweep.csv kept and only "
                           "the other cases ridden; refused where the scenario file has "
                           "changed since")
    sw.add_argument("--jobs", type=int, default=None, metavar="N",
                    help="worker processes (default: one per core, at most one per case)")
    sw.add_argument("--max-cases", type=int, default=None, metavar="N",
                    help="ride up to N cases (default: 2000); a sweep of more is refused "
                         "before its check, saying how many it has")
    sw.add_argument("--out", type=outdir.folder_arg, default=None, metavar="DIR",
                    help="output folder (default: runs/sweep-<scenario>-<timestamp>/)")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    _no_plot_option(sw, "sweep.png", "sweep")

    split = sub.add_parser(
        "split-report", help="battery peak and RMS current per ionistor split strategy",
        description=textwrap.fill(
                    "Ride a scenario in SIL once without the bank and once per "
                    "firmware.split_mode (the DC/DC ones with plant.bank.coupling=dcdc) and print "
                    "the battery's peak and RMS current and how much each strategy cuts them "
                    "against the no-bank case. With --out, writes split.csv (a row per ride "
                    "as it finishes, sweep.csv's columns) and summary.json (the rows with the "
                    "cuts, units). Scooter-layout scenarios only (the study presets have no "
                    "bank). --set applies to every ride (another bank size, "
                    "firmware.lowpass_tau_s, ...), as in a sweep (a plant.bank.* one to the "
                    "bank rides alone, a strategy's own to that strategy's ride); the cases set "
                    "plant.bank.enabled, firmware.split_mode and plant.bank.coupling.", 80),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  regen-hil split-report --duration 60 --set firmware.lowpass_tau_s=1 "
               "--set plant.bank.cell_capacitance_f=80 --out runs/split")
    _scenario_options(split)
    split.add_argument("--jobs", type=int, default=None, metavar="N",
                       help="worker processes (default: one per core, at most one per ride)")
    split.add_argument("--out", type=outdir.folder_arg, default=None, metavar="DIR",
                       help="output folder for split.csv and summary.json (default: none, the "
                            "table only)")
    split.add_argument("--no-progress", action="store_true", help="no progress bar")

    cmp_ = sub.add_parser(
        "compare", help="two run folders side by side: figures, differences, signals overlaid",
        description=textwrap.fill(
                    "Put two rides side by side (run, sil or a study ride's folder): each "
                    "one's summary figures (distance, energies in and out of the battery and "
                    "the bank, recovered energy, speed error, voltage and current maxima, SOC, "
                    "faults, balance error), B - A and its percentage of A. Writes "
                    "compare.json (the same table) and compare.png (both rides' speed, "
                    "currents, bank voltage and SOC overlaid).", 80),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples (two rides, then the comparison):\n"
               "  regen-hil sil --out runs/a\n"
               "  regen-hil sil --out runs/b --set firmware.max_regen_current_a=25\n"
               "  regen-hil compare runs/a runs/b")
    cmp_.add_argument("a", type=Path, metavar="A", help="the first run folder (the baseline)")
    cmp_.add_argument("b", type=Path, metavar="B", help="the second run folder")
    cmp_.add_argument("--out", type=outdir.folder_arg, default=None, metavar="DIR",
                      help="output folder (default: runs/compare-<timestamp>/)")
    return parser


def cmd_run(args: argparse.Namespace, sil: bool) -> int:
    from .harness import SilPlan, plan_sil, ride_sil, run_hil
    from .report import format_summary
    from .scenario import load_scenario, require_can_path

    scenario = load_scenario(args.scenario, tuple(args.overrides), args.duration, args.seed,
                             args.vehicle)
    if sil:
        plan = plan_sil(scenario, args.record_hz, bus_log=args.bus_log,
                        plot=not args.no_plot)
    else:
        require_can_path(scenario, vehicle_option=args.vehicle)
        plan = SilPlan(False, record_rate_hz(args.record_hz,
                                             scenario.tree.firmware.control_period_s),
                       plot=not args.no_plot)
    if plan.study:
        return _study_ride(args, scenario, plan)
    args.record_hz = plan.record_hz
    if not sil:
        busmod.check_interface(args.interface)
        channel = busmod.own_channel(args.interface, args.channel)
        busmod.open_bus(args.interface, channel).shutdown()  # fail before any output exists
    out = choose_out_dir(args.out, scenario.name)
    _say_profile_fit(scenario)
    if not sil:
        print(f"regen-hil: {scenario.name} on {args.interface} channel {channel}, "
              f"mode {args.mode}, writing {out}/", file=sys.stderr)
    bar, update = _ride_progress(args, scenario)
    ref = args.scenario if not Path(args.scenario).is_file() else str(Path(args.scenario).resolve())
    try:
        if sil:
            summary = ride_sil(scenario, plan, out, update)
        else:
            summary = run_hil(scenario, ref, args.interface, channel, args.mode, out,
                              args.record_hz, update, args.log_format, plot=plan.plot)
    finally:
        if bar is not None:
            bar.close()
    print(format_summary(summary, out))
    return exit_status(summary["status"])


def _ride_progress(args: argparse.Namespace, scenario: Any) -> tuple[Any, Any]:
    """A ride's progress bar, or its plain lines without a terminal (``ride_progress``)."""
    from .progress import ride_progress

    return ride_progress(not args.no_progress, scenario.duration_s)


def _say_profile_fit(scenario: Any) -> None:
    """A fitted profile, said before the ride (and again in its summary's notes): once the
    input, --out included, has been checked, so no note comes before an input error."""
    if scenario.profile_fit:
        print(f"regen-hil: {scenario.profile_fit}", file=sys.stderr)


def _study_ride(args: argparse.Namespace, scenario: Any, plan: Any) -> int:
    """``sil`` on a study plant (single_wheel, two_axle): an open-loop phase ride, no bus."""
    from .harness import ride_sil
    from .studies.phase_ride import format_study_summary

    out = choose_out_dir(args.out, scenario.name)
    _say_profile_fit(scenario)
    bar, update = _ride_progress(args, scenario)
    try:
        summary = ride_sil(scenario, plan, out, update)
    except KeyboardInterrupt:  # (a study plant's ride ends on it, its summary.json written)
        written = out / "summary.json"
        if not written.is_file():
            raise
        summary = json.loads(written.read_text(encoding="utf-8"))  # printed, as a scooter's
    finally:
        if bar is not None:
            bar.close()
    print(format_study_summary(summary, out))
    return exit_status(summary["status"])


def _node_refusals(args: argparse.Namespace) -> None:
    """What a node cannot do, refused before it opens a bus or writes anything."""
    if args.interface == "virtual":
        raise UserError("--interface virtual: a node alone on python-can's in-process bus has "
                        "nobody to talk to; use udp_multicast or socketcan (`regen-hil run "
                        "--interface virtual` runs both nodes in one process)")
    if args.role == "firmware":
        for option, value in (("--out", args.out), ("--record-hz", args.record_hz)):
            if value is not None:
                raise UserError(f"{option} is the plant's signals.csv option: the firmware node "
                                "writes only its --report")
    if args.role == "plant" and args.out is not None:
        check_can_create(args.out)
        if (args.out / "signals.csv").exists():  # as `run` refuses a folder with a ride in it
            raise _ride_in(args.out)
    if args.report is not None:
        if args.role == "plant" and args.out is not None:  # (resolved: before they exist)
            for what, path in (("folder", args.out), ("signals.csv", args.out / "signals.csv")):
                if args.report.resolve() == path.resolve():
                    raise UserError(f"--report {args.report}: is --out's {what}; name "
                                    f"another JSON file, such as {args.out / 'plant.json'}")
        if args.report.is_dir():
            raise UserError(f"--report {args.report}: is a folder; name the JSON file to write")
        if args.report.exists() or args.report.is_symlink():
            raise report_exists(args.report)
        for parent in args.report.parents:  # the folder it goes in, made as --out's is
            if parent.exists():
                if not parent.is_dir():
                    raise UserError(f"--report {args.report}: cannot make its folder "
                                    f"({parent} is a file)")
                break
        # as --out is checked: the report is written as the ride ends, so a folder that
        # cannot take it (read-only) lost a whole ride's counters after it
        check_can_create(args.report.parent, said=f"--report {args.report}")


def _ride_in(out: Path) -> UserError:
    """A plant node's refusal of an ``--out`` whose signals.csv another ride wrote (or writes)."""
    return UserError(f"--out {out}: {out / 'signals.csv'} exists (a previous ride, or another "
                     "plant node writing it?); choose another --out or remove it")


def _take_signals_csv(out: Path) -> None:
    """Create ``out``'s signals.csv exclusively for this plant node: two started together
    with one --out both passed the look for it in ``_node_refusals``, rode, and wrote one
    file, each saying it wrote it (one ride lost, or the two mixed)."""
    try:
        (out / "signals.csv").open("x").close()
    except FileExistsError:
        raise _ride_in(out) from None


#: How long a node started with --wait-start waits for HIL_CTRL START.
NODE_START_TIMEOUT_S = 120.0


def _node_timeout_hint(args: argparse.Namespace, node: Any, channel: str) -> str:
    """For a link timeout, where the node listened and how to start the other side: it never
    heard that side, or it went silent mid-ride (or, waiting for START, who sends it)."""
    where = f"on {args.interface} channel {channel}"
    if args.wait_start and not node.start_requested:
        return (f" {where} (HIL_CTRL START comes from `regen-hil run` or `replay`, or from a "
                "plant node started without --wait-start)")
    from .nodes import FIRMWARE_SENDS, RX_FIELDS

    other = "firmware" if args.role == "plant" else "plant"
    theirs = FIRMWARE_SENDS if args.role == "plant" else tuple(RX_FIELDS)  # (the plant's)
    start = (f"`regen-hil node {other} --interface {args.interface} --channel {channel} "
             f"--mode {args.mode}`")
    if any(node.stats.by_message.get(name) for name in theirs):
        return (f": the {other} heard {where} went silent (stopped or killed?); start it "
                f"with {start}")
    return f": nothing from a {other} was heard {where} (start {start})"


def _drops_note(drops: Optional[int]) -> str:
    """What a node's timeout line adds where its own socket dropped frames (its receive buffer
    full): the other side's missing frame may be among them, not the other side gone."""
    from .report import plural

    if not drops:
        return ""
    return (f"; this node's socket dropped {plural(drops, 'frame')}, its receive buffer full "
            "(this machine too busy for it to keep up?): the frame waited for may be one")


def _before_start_note(node: Any, early: int, firmware: bool) -> str:
    """What a firmware's end line adds in its steps' brackets: how many came before HIL_CTRL
    START (a real-time firmware steps from power-up), or that none came, where it stepped
    (started after a real-time plant, or driven by a tool that sends none): then nothing
    checked the control period and the mode against the plant's."""
    if firmware and node.step_index and not node.start_heard:
        return ("; no HIL_CTRL START heard (started after a real-time plant?): the control "
                "period and mode were not checked against the plant's")
    return f"; {early} of them before HIL_CTRL START" if early else ""


def _resends_note(node: Any) -> str:
    """What a plant's end line adds where its first period went out again (no firmware had
    answered: it started after the plant, or none came: the ride ended first), else ""."""
    from .nodes import FIRMWARE_SENDS
    from .report import plural

    resends = getattr(node, "first_period_resends", 0)
    if not resends:
        return ""
    if node.refusal is None and not any(node.stats.by_message.get(n) for n in FIRMWARE_SENDS):
        return f", first period resent {plural(resends, 'time')}: no firmware answered"
    return (f", first period resent {plural(resends, 'time')} before a firmware answered "
            f"(it started after the plant)")


def _firmware_end(firmware: Any) -> tuple[str, str]:
    """A firmware node's status and end-line note once HIL_CTRL STOP ended its loop: the
    plant's ride's outcome, as the STOP states it (none came: completed, no note)."""
    outcome = firmware.stop_outcome
    if outcome is None:
        return "completed", ""
    if outcome == "completed":
        return "completed", " (HIL_CTRL STOP)"
    if outcome == "unstated":  # (another tool's STOP, stating no outcome)
        return "completed", " (HIL_CTRL STOP, stating no outcome)"
    if outcome == "interrupted":
        return "interrupted", " (HIL_CTRL STOP: the plant's ride was interrupted)"
    return ("failed: the plant's ride failed (HIL_CTRL STOP)",
            " (HIL_CTRL STOP: the plant's ride failed)")


def _realtime_counts(role: str, node: Any, misses: int, timing: dict[str, float]) -> str:
    """What a real-time node's end line adds: its deadline misses, and the plant's command
    timeout steps or the firmware's fault steps (as summary.json counts them), the E2E errors
    it counted where there were any (a real-time ride does not fail on them, but two senders on
    one channel show as thousands), then how late its latest period ended and how far it was
    behind the wall clock at the end (``timing``: ``loops.pacer_timing``)."""
    from .report import plural

    if role == "plant":
        other = plural(node.command_timeout_steps, "command timeout step")
    else:
        other = plural(node.report()["fault_steps"], "fault step")
    stats = node.stats
    if stats.e2e_errors:
        other += (f", {plural(stats.e2e_errors, 'E2E error')} ("
                  f"{plural(stats.crc_errors, 'CRC failure')}, "
                  f"{plural(stats.counter_jumps, 'alive-counter jump')})")
    return (f", {plural(misses, 'deadline miss')}, {other}, at most "
            f"{timing['max_lateness_s']:.3f} s late, {timing['end_lag_s']:.3f} s behind at "
            "the end")


def cmd_node(args: argparse.Namespace) -> int:
    from . import codec as C
    from . import loops
    from .harness import make_nodes
    from .nodes import foreign_stop
    from .report import plural
    from .scenario import load_scenario, require_can_path

    scenario = load_scenario(args.scenario, tuple(args.overrides), args.duration, args.seed,
                             args.vehicle)
    require_can_path(scenario, vehicle_option=args.vehicle)
    busmod.check_interface(args.interface, busmod.NODE_INTERFACES)
    _node_refusals(args)
    args.record_hz = record_rate_hz(args.record_hz, scenario.tree.firmware.control_period_s)
    channel = busmod.default_channel(args.interface, args.channel)
    codec = C.Codec()
    bus = busmod.open_bus(args.interface, channel)  # fail before any output exists
    claim: Optional[ReportClaim] = None  # this node's claim on its --report, until written
    try:
        if args.report is not None:  # first: a node refused it has written nothing
            args.report.parent.mkdir(parents=True, exist_ok=True)
            claim = ReportClaim(args.report)  # another node given the same one is refused
        out = args.out if args.role == "plant" else None
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            _take_signals_csv(out)
        plant, firmware, recorder = make_nodes(scenario, codec, out, args.record_hz)
    except BaseException:
        bus.shutdown()
        if claim is not None:
            claim.release()
        raise
    node: Any = plant if args.role == "plant" else firmware
    node.mode = args.mode  # a START stating another mode or control period is refused
    period_s = scenario.tree.firmware.control_period_s
    if args.role == "firmware":
        def restarted(ridden: int) -> None:  # a plant restarted: HIL_CTRL START mid-ride
            print(f"regen-hil node firmware: HIL_CTRL START after {ridden} steps ("
                  f"{ridden * period_s:g} s), a plant restarted (or another one started on "
                  "this channel): the controller starts afresh as at power-up and the report "
                  "covers the new ride only", file=sys.stderr, flush=True)
        firmware.on_restart = restarted
    # A plant nobody else starts runs the ride: HIL_CTRL START before its first step, STOP
    # after its last (however it ended), so a firmware node started by hand ends with it.
    leads = args.role == "plant" and not args.wait_start
    misses = 0
    pacer: Optional[loops.Pacer] = None
    stopped_by: list[str] = []
    failure: Optional[str] = None
    timed_out: Optional[str] = None  # the error line of a link that failed (also a refusal)

    def progress(done: int, total: int) -> None:
        if args.progress:
            print(f"PROGRESS {done} {total}", flush=True)

    def request_stop(signal_name: str) -> None:  # Ctrl-C or SIGTERM: as HIL_CTRL STOP does
        stopped_by.append(signal_name)
        node.stop_requested = True

    def control(command: int, counter: int, **fields: Any) -> tuple[int, bytes]:
        return loops.send_control(bus, codec, command, counter, **fields)

    # A harness that has to kill this node first asks for every thread's stack (node_procs).
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    # however the node ends, a report it did not write leaves no claim behind
    with claim or contextlib.nullcontext(), signals_request_stop(request_stop):
        try:
            print(f"READY {os.getpid()} {args.role} {args.interface} {channel}", flush=True)
            if args.wait_start:
                loops.wait_for_start(bus, node, timeout_s=NODE_START_TIMEOUT_S)
            start = control(C.CMD_START, 0, mode=args.mode, period_s=period_s) if leads else None
            if args.mode == "realtime":
                pacer = loops.Pacer(period_s, catch_up=args.role == "plant")
            if args.role == "plant":
                if args.mode == "lockstep":
                    loops.plant_lockstep(bus, plant, progress=progress, led_with=start)
                else:
                    misses = loops.plant_realtime(bus, plant, progress=progress, pacer=pacer)
            elif args.mode == "lockstep":
                loops.firmware_lockstep(bus, firmware)
            else:
                misses = loops.firmware_realtime(bus, firmware, pacer=pacer)
        except loops.LinkTimeout as exc:  # the other side never came, or went quiet: one line
            misses = exc.deadline_misses  # a real-time loop's, up to there
            failure = f"failed: {exc}"
            hint = _node_timeout_hint(args, node, channel) if exc.other_side else ""
            timed_out = f"{exc}{hint}{_drops_note(busmod.socket_drops(bus))}"
        except loops.StartRefused as exc:  # the sides disagree: one line naming both values
            failure = f"failed: {exc}"
            timed_out = str(exc)
        except Exception as exc:  # anything else: in the report too, then raised
            failure = f"failed: {exc}"
            raise
        finally:  # files and report, however the loop ended (a signal only sets a flag)
            timing = loops.pacer_timing(pacer) if args.mode == "realtime" else {}
            status = "interrupted" if stopped_by else failure or "completed"
            how = f" ({stopped_by[0]})" if stopped_by else ""
            if status == "completed" and args.role == "firmware":
                status, how = _firmware_end(firmware)
            link_problem = node.stats.lockstep_problem() if args.mode == "lockstep" else None
            if leads and not stopped_by:  # (a STOP to a plant with --wait-start is the way)
                link_problem = foreign_stop(plant, link_problem) or link_problem
            # A broken link is the likelier cause of how a plant's STOP says its ride ended
            # (two pairs on one channel: both plants fail on it, and so does each firmware).
            if link_problem is not None and not stopped_by and failure is None:
                status, how = f"failed: {link_problem}", ""
                print(f"regen-hil: error: {link_problem}", file=sys.stderr, flush=True)
            plant.close_recording()  # its last row: where the ride ended
            stop_error = None
            try:
                if leads:
                    control(C.CMD_STOP, 1, outcome=status.split(":")[0])
            except Exception as exc:  # often the bus failure that ended the loop: report anyway
                stop_error = f"HIL_CTRL STOP not sent: {exc}"
                print(f"regen-hil: warning: {stop_error}", file=sys.stderr)
            finally:
                drops = busmod.socket_drops(bus)
                bus.shutdown()
            if claim is not None:
                report = {**node.report(), "deadline_misses": misses, **timing,
                          "status": status, "socket_drops": drops,
                          "pid": os.getpid(),
                          **({"stop_error": stop_error} if stop_error else {})}
                claim.write(report)
    if timed_out is not None:  # the error, then the end line every node prints
        print(f"regen-hil: error: {timed_out}", file=sys.stderr, flush=True)
    written = [str(p) for p in ((out / "signals.csv") if out is not None else None, args.report)
               if p is not None]
    steps = node.step_index
    early = getattr(node, "steps_before_start", 0)  # (a real-time firmware's, from power-up)
    print(f"regen-hil node {args.role}: {status.split(':')[0]}{how}, {plural(steps, 'step')} "
          f"({steps * period_s:g} s{_before_start_note(node, early, args.role == 'firmware')})"
          f"{_realtime_counts(args.role, node, misses, timing) if timing else ''}"
          f"{_resends_note(node)}"
          f"{', ' + not_taken if (not_taken := node.stats.not_taken_note()) else ''}"
          f"{'; wrote ' + ', '.join(written) if written else ''}", flush=True)
    if stopped_by:  # a signal to this node: 128 + its number, as any command's
        return interrupted_status(stopped_by[0])
    return 0 if status == "completed" else 1


def cmd_replay(args: argparse.Namespace) -> int:
    from .recordings import LOG_SUFFIXES, check_recording_path
    from .replay import (BusFirmware, check_duration, format_summary, recorded_scenario,
                         recorded_vehicle, replay, target_column)
    from .scenario import load_scenario, require_can_path

    recording: Path = args.recording
    check_recording_path(recording, bench_csv=True)
    if args.log_channel is not None and recording.suffix.lower() not in LOG_SUFFIXES:
        raise UserError("--log-channel picks a bus log's channel: a bench CSV has none")
    if args.interface is None and (args.external_firmware or args.mode != "lockstep"
                                   or args.channel is not None):
        raise UserError("--external-firmware, --mode and --channel need --interface (the bus "
                        "to replay on)")
    ref, overrides, beside = recorded_scenario(recording, args.scenario, tuple(args.overrides))
    vehicle = args.vehicle or (recorded_vehicle(beside) if beside is not None else None)
    try:
        scenario = load_scenario(ref, overrides, vehicle=vehicle)
    except UserError as exc:
        if beside is None or any(str(exc).startswith(f"--set {a}:") for a in args.overrides) \
                or args.vehicle and str(exc).startswith(f"--vehicle {args.vehicle}:"):
            raise  # the user's own --set or --vehicle: no hint about the recorded scenario
        raise UserError(f"{exc} (the scenario {beside} names; give another with --scenario)",
                        field=exc.field) from None
    require_can_path(scenario, vehicle_option=args.vehicle)
    check_duration(args.duration, scenario)
    column = target_column(recording, scenario)
    channel = ""
    if args.interface is not None:
        busmod.check_interface(args.interface)
        if args.interface == "virtual" and args.external_firmware:
            raise UserError("--external-firmware on the virtual interface: nothing outside this "
                            "process can be on it; use udp_multicast or socketcan")
        channel = (busmod.default_channel(args.interface, args.channel)
                   if args.external_firmware else busmod.own_channel(args.interface, args.channel))
        busmod.open_bus(args.interface, channel).shutdown()  # fail before any output exists
    out = choose_out_dir(args.out, f"replay-{recording.stem}")
    if beside is not None:  # once nothing can be refused: a refusal is its one line
        print(f"regen-hil: replaying into the firmware of scenario {ref} (from {beside})",
              file=sys.stderr)
    bus = None
    if args.interface is not None:
        scenario_ref = ref if not Path(ref).is_file() else str(Path(ref).resolve())
        bus = BusFirmware(scenario, scenario_ref, args.interface, channel, out,
                          args.external_firmware, args.mode)
    from .progress import ride_progress

    bar, progress = ride_progress(not args.no_progress,
                                  period_s=scenario.tree.firmware.control_period_s,
                                  desc="replaying", verb="replayed")
    try:
        summary = replay(recording, scenario, out, progress, args.duration, bus, column,
                         args.log_channel, args.log_format, plot=not args.no_plot)
    except UserError:
        # A bad recording leaves no partial output (an empty --out given in advance stays), nor
        # the folders made for it (outdir.release: runs/ where this made it).
        outdir.clear(out)
        raise
    finally:
        if bar is not None:
            bar.close()
    print(format_summary(summary, out))
    if summary["status"] != "completed" or exit_status("completed"):  # or a signal as it plotted
        return exit_status(summary["status"])
    if args.check and not summary["commands_compared"]:
        print("regen-hil: --check: the recording has no commands to compare with",
              file=sys.stderr)
        return 1
    return 1 if args.check and (summary["commands_differing"] or summary["status_differing"]
                                or summary["status_unpaired"]) else 0


def say_above_bars(text: str) -> None:
    """``regen-hil: text`` on stderr, above a progress bar if one is drawn (a sweep's notes, as
    run and sil say them, for the cases they apply to); a stop signal meanwhile is taken
    after the line (``deferred``), not inside tqdm's lock."""
    from tqdm import tqdm

    with deferred():
        tqdm.write(f"regen-hil: {text}", file=sys.stderr)


def cmd_sweep(args: argparse.Namespace) -> int:
    from .progress import Stage
    from .outdir import take_over
    from .sweep import (MAX_CASES, check_cases, format_table, make_cases, parse_vary,
                        read_sweep, refuse_too_many, resume_args, sweep)

    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs {args.jobs}: must be 1 or more")
    resume = None
    if args.resume is not None:
        out = args.resume
        given = [name for name, value in (
            ("--scenario", args.scenario), ("--set", args.overrides), ("--duration", args.duration),
            ("--seed", args.seed), ("--vehicle", args.vehicle)) if value not in (None, [])]
        if given:
            raise UserError(f"--resume takes the sweep from {out}/summary.json; drop {given[0]}")
        if args.out is not None:
            raise UserError(f"--resume writes into {out} itself; drop --out")
        if args.max_cases is not None:
            raise UserError(f"--resume rides the cases the sweep in {out} started with; drop "
                            "--max-cases")
        read_sweep(out)  # a sweep's folder, before any claim on it
        take_over(out)
        resume = read_sweep(out)  # as it stands now that it is this process's
        if resume["status"] == "completed" and (not resume.get("plot_error") or args.no_plot):
            raise UserError("the sweep completed: nothing to resume", str(out / "summary.json"))
        # (one whose sweep.png was not drawn, a stop signal or a full disk: drawn now)
        scenario, varies, overrides, duration, seed, vehicle = resume_args(resume)
    else:
        scenario, overrides = args.scenario or catalogue.DEFAULT_SCENARIO, tuple(args.overrides)
        duration, seed, vehicle = args.duration, args.seed, args.vehicle
        varies = parse_vary(args.vary, overrides)
        if args.max_cases is not None and args.max_cases < 1:
            raise UserError(f"--max-cases {args.max_cases}: must be 1 or more")
        refuse_too_many(varies, MAX_CASES if args.max_cases is None else args.max_cases)
        # the first case names the folder, checked as the sweep checks them all: the --set
        # alone may not ride (a DC/DC bank needs the DC/DC strategy each case varies)
        first = check_cases(scenario, make_cases(varies, overrides)[:1], varies, duration,
                            seed, vehicle)[0]
        out = choose_out_dir(args.out, f"sweep-{first.name}")
    checking = Stage(not args.no_progress, "checking cases", "checked")
    riding = Stage(not args.no_progress)

    try:
        summary = sweep(scenario, varies, out, overrides, duration, seed, args.jobs, riding,
                        say_above_bars, vehicle, checking, resume, plot=not args.no_plot)
    finally:
        checking.close()
        riding.close()
    print(format_table(summary, out, plot=not args.no_plot))
    if summary["error"]:
        print(f"regen-hil: {summary['error']}", file=sys.stderr)
    return exit_status(summary["status"])


def cmd_compare(args: argparse.Namespace) -> int:
    from .compare import compare, format_table, read_ride

    a, b = read_ride(args.a), read_ride(args.b)  # both checked before an output folder exists
    out = choose_out_dir(args.out, "compare")
    result = compare(a, b, out)
    print(format_table(result, out))
    return 0


def cmd_split_report(args: argparse.Namespace) -> int:
    from .progress import case_progress
    from .split_report import SPLIT_MODES, format_table, split_report
    from .sweep import CaseFailed

    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs {args.jobs}: must be 1 or more")
    out = None if args.out is None else choose_out_dir(args.out, "split")
    bar, update = case_progress(not args.no_progress, 1 + len(SPLIT_MODES))
    try:  # every case checked before any rides (bad input: one line, exit 2)
        report = split_report(args.duration, args.scenario, jobs=args.jobs, progress=update,
                              overrides=args.overrides, seed=args.seed, vehicle=args.vehicle,
                              out_dir=out)
    except CaseFailed as exc:
        if exc.traceback is not None and out is None:  # no folder to keep it in
            print(exc.traceback, end="", file=sys.stderr)
        print(f"regen-hil: split-report: a ride failed: {exc}", file=sys.stderr)
        return 1
    finally:
        if bar is not None:
            bar.close()
    print(format_table(report.rows, report.notes))
    if out is not None:
        print(f"wrote {out}/ (split.csv, summary.json)")
    if report.status != "completed":  # the rides that finished, as a stopped sweep keeps them
        print(f"regen-hil: split-report {report.status}: {len(report.rows)} of "
              f"{1 + len(SPLIT_MODES)} rides finished", file=sys.stderr)
        return exit_status(report.status)
    return 0


def cmd_dbc(args: argparse.Namespace) -> int:
    from .codec import DBC_PATH
    from .dbc_check import check, format_result

    if args.dbc_command == "c-header":
        from .c_header import write_c_source

        written = write_c_source(args.outdir, args.dbc, force=args.force)
        for path in written.paths:
            print(path)
        return 0
    if args.dbc_command == "path":
        print(Path(DBC_PATH).resolve())
        return 0
    if args.dbc_command == "frames":
        return cmd_dbc_frames(args)
    if args.dbc_command != "check":
        raise UserError("dbc: choose an action: check, c-header, frames, path")
    path = args.file or DBC_PATH
    period = args.control_period
    if period is not None and not (math.isfinite(period) and period > 0.0):
        raise UserError(f"--control-period {period:g}: must be a positive number of seconds")
    result = check(path, period)
    print(format_result(path, result))
    return 1 if result.problems else 0


def cmd_dbc_frames(args: argparse.Namespace) -> int:
    from . import frames
    from .codec import Codec
    from .recordings import check_recording_path, is_stream, spooled_log, stream_name

    for option in ("start", "end"):
        value = getattr(args, option)
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise UserError(f"--{option} {value:g}: must be a number of seconds, 0 or more")
    if args.start is not None and args.end is not None and args.end < args.start:
        raise UserError(f"--end {args.end:g} is before --start {args.start:g}")
    if args.stats and args.errors:
        raise UserError("--errors lists the frames with an error; --stats counts them already: "
                        "give one of the two")
    stream = is_stream(args.log)
    if not stream:
        check_recording_path(args.log)
    if args.dbc is not None:
        from .dbc_check import usable_database

        # a bad DBC is one line naming it, as c-header says it; a good one is loaded once
        codec = Codec(args.dbc, usable_database(args.dbc))
    else:
        codec = Codec()
    selection = frames.Selection(
        frames.message_ids(codec, args.message),
        args.start if args.start is not None else 0.0,
        args.end if args.end is not None else math.inf, args.log_channel, args.errors)
    # A pipe or standard input is read to its end into a file first: the log is checked whole
    # before a line is printed, then read again.
    with spooled_log(args.log) if stream else contextlib.nullcontext(args.log) as log:
        return _dbc_frames(args, codec, selection, log, stream_name(args.log))


def _dbc_frames(args: argparse.Namespace, codec: Any, selection: Any, log: Path,
                name: str) -> int:
    """``dbc frames`` of the log at ``log`` (a stream's spooled copy), named ``name``."""
    from . import frames

    shape = frames.begin(log, codec, selection)
    if shape.truncated:  # what a crashed rig recorded is still read: said first, on stderr
        print(f"regen-hil: {name}: {shape.truncated}", file=sys.stderr, flush=True)
    if shape.earliest_at:  # two captures put one after the other, say
        print(f"regen-hil: {name}: not in time order: times are from its earliest frame, "
              f"{shape.earliest_at.replace(str(log), name)}, not its first line",
              file=sys.stderr, flush=True)
    note = frames.period_note(codec, shape)
    picked = ([f"--message {m}" for m in args.message]
              + [f"--{o} {getattr(args, o):g}" for o in ("start", "end")
                 if getattr(args, o) is not None]
              + [f"--log-channel {args.log_channel}"] * (args.log_channel is not None)
              + ["--errors"] * args.errors)
    # grep's convention: exit 1 when nothing matched (a log with no frame at all is refused).
    nothing = f"regen-hil: {name}: no frame matches {' '.join(picked) or 'the selection'}"
    if args.stats:
        from .codec import DBC_PATH
        from .dbc_check import check

        rows = frames.stats(log, codec, selection, shape)
        print(frames.format_stats(rows))
        loads = frames.bus_loads(codec, shape, rows, selection)
        dbc_pct, dbc_of = frames.dbc_worst_case(  # as the nodes send
            codec, check(args.dbc or DBC_PATH, shape.period_s, codec.db).rows, selection)
        for load in loads:
            print(frames.format_load(load, dbc_pct, several=len(loads) > 1, dbc_of=dbc_of))
        note = note or frames.late_note(shape, rows)
        if note:
            print(f"note: {note}")
        if not any(r.count for r in rows):
            sys.stdout.flush()
            print(nothing, file=sys.stderr)
            return 1
        return 0
    if note:
        print(f"regen-hil: {note}", file=sys.stderr)
    write = sys.stdout.write
    shown = 0
    for line in frames.frame_lines(log, codec, selection, shape):
        write(line + "\n")
        shown += 1
    if not shown:
        print(nothing, file=sys.stderr)
        return 1
    return 0


def cmd_params(args: argparse.Namespace) -> int:
    from .params import iter_params
    from .scenario import load_checked_vehicle, refused_as_is

    if (args.vehicle is not None and args.vehicle_option is not None
            and args.vehicle != args.vehicle_option):
        raise UserError(f"params: vehicle given twice, {args.vehicle} and --vehicle "
                        f"{args.vehicle_option}; give one")
    # (an empty name is the loader's to refuse, as `sil --vehicle ''` does: not the default)
    vehicle = next((v for v in (args.vehicle_option, args.vehicle) if v is not None),
                   "m365-bench")
    name, tree = load_checked_vehicle(vehicle)  # one no ride accepts: refused here too
    read: list[tuple[str, str, str, str]] = []  # (name, value, unit, meaning or why refused)
    refused: list[tuple[str, str, str, str]] = []
    for p in iter_params(tree):
        reason = refused_as_is(tree, p.name)
        row = (p.name, repr(p.value) if isinstance(p.value, str) else str(p.value), p.unit,
               p.doc if reason is None else f"refused: {reason}")
        (read if reason is None else refused).append(row)
    rows = read + refused if args.all else read
    width = max(len(r[0]) for r in rows)
    vwidth = min(24, max(len(r[1]) for r in rows))
    print(f"# {name}: {len(read)} parameters its rides read (set with --set NAME=VALUE or a "
          f"scenario's [set])" + (f"; {len(refused)} more refused as it stands (" +
                                  ("listed last, with why)" if args.all else "--all lists them)")
                                  if refused else ""))
    for pname, value, unit, doc in rows:
        print(f"{pname:<{width}}  {value:<{vwidth}}  {unit:<8}  {doc}")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    if sys.stdout is None:  # started with it closed (`>&-`): every print would vanish
        print("regen-hil: error: standard output is closed, so nothing could be printed: "
              "give it a file, or /dev/null to discard it", file=sys.stderr)
        return 1
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "node" and argv is None:  # its stdout and stderr: pipes to a harness
        hang_up_on_broken_pipe()
    interrupts.taken.clear()  # (a test's earlier call in this process)
    with terminate_as_interrupt():
        return _dispatch(parser, args, own=argv is None)


def _command(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    refuse_repeated(getattr(args, "overrides", None) or ())
    if args.command in ("run", "sil"):
        return cmd_run(args, sil=args.command == "sil")
    if args.command == "node":
        return cmd_node(args)
    if args.command == "dbc":
        return cmd_dbc(args)
    if args.command == "params":
        return cmd_params(args)
    if args.command == "list":
        kinds = (args.kind,) if args.kind else catalogue.KINDS
        print((catalogue.format_paths if args.path else catalogue.format_list)(kinds))
        return 0
    if args.command == "reproduce":
        return reproduce.main(args)
    if args.command == "replay":
        return cmd_replay(args)
    if args.command == "sweep":
        return cmd_sweep(args)
    if args.command == "split-report":
        return cmd_split_report(args)
    if args.command == "compare":
        return cmd_compare(args)
    parser.print_help(sys.stderr)  # no command: a usage error, so not on stdout
    return 2


def _dispatch(parser: argparse.ArgumentParser, args: argparse.Namespace,
              own: bool = False) -> int:
    """The command's exit status, its errors each one line. ``own``: the process's own
    command (the console script's), whose stop signals are ignored once its status is known
    (``done_with_signals``), so none cuts its exit short."""
    failed = True  # a command's output folder, left empty by an error, is removed
    status: Optional[int] = None
    try:
        status = _command(parser, args)
        failed = False
        if own:
            interrupts.done_with_signals()
        # Output still buffered when the reader has gone (| head, | true) fails here, where it
        # is handled, not in the interpreter's last flush ("Exception ignored", status 120).
        sys.stdout.flush()
        return status
    except UserError as exc:
        print(f"regen-hil: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (| head): no traceback
        _silence_stdout()
        return 1
    except OSError as exc:  # a file or folder that cannot be written (a full disk, /proc): one line
        out = getattr(args, "out", None)  # a write() names no file: then at least the folder
        if exc.filename or exc.errno in WRITE_ERRNOS:
            where = (f"{exc.filename}: " if exc.filename else
                     f"writing into {out}/: " if out is not None else "")
            said = f"{where}{exc.strerror or exc}"
        else:  # no file's error (a socket's, an interface passing it on): as the OS says it
            said = str(exc)
        print(f"regen-hil: error: {said}{_ride_recorded(args, out)}", file=sys.stderr)
        return 1
    except can.CanError as exc:  # the bus failed (python-can's errors, a socket's among them)
        interface = getattr(args, "interface", None)
        bus = f"the {interface} bus" if interface else "the bus"
        print(f"regen-hil: error: {bus}: {exc}{_ride_recorded(args, getattr(args, 'out', None))}",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # where a command had nothing of its own to close
        if status is not None:  # a signal as it ended, after its result: that stands
            failed = False
            if own:
                interrupts.done_with_signals()
            return status
        print("regen-hil: interrupted", file=sys.stderr)
        return interrupted_status()  # as an interrupted ride's, whenever it comes
    finally:
        outdir.release(failed)


#: What a write into a file gives that names no file (a write() on an open file): the output
#: folder is then named instead. Any other error without a file name is no file's.
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS})


def _ride_recorded(args: argparse.Namespace, out: Optional[Path]) -> str:
    """For a ride's error line (run, sil, a plant node): how far its signals.csv got, from its
    last whole row, where the folder has one."""
    if args.command not in ("run", "sil", "node") or out is None:
        return ""
    from .harness import recorded_to

    return recorded_to(Path(out))


def _silence_stdout() -> None:
    """Point stdout at /dev/null once its reader has gone, so the interpreter's last flush
    cannot fail again ("Exception ignored ... BrokenPipeError"), as Python's documentation of
    SIGPIPE advises."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # a stdout with no file descriptor (a test's capture)
        pass


if __name__ == "__main__":
    sys.exit(main())
