"""What `--help` tells: examples that are commands the parser takes, the values an option
takes, the bus options a command accepts, the exit statuses."""

import shlex

import pytest

from hil.cli import build_parser, main


def help_of(capsys, *command):
    with pytest.raises(SystemExit) as exited:
        main([*command, "--help"])
    assert exited.value.code == 0
    return capsys.readouterr().out


def examples(text):
    """The example commands of a help's ``examples`` section, comments cut."""
    section = text.split("\nexamples", 1)[1].split("\n\n", 1)[0]
    return [shlex.split(line, comments=True) for line in section.splitlines()[1:]
            if line.strip().startswith("regen-hil ")]


@pytest.mark.parametrize("command", ["run", "sil", "replay", "node", "reproduce"])
def test_the_main_commands_help_gives_examples_the_parser_takes(capsys, command):
    """Only sweep, split-report, compare and dbc frames had examples."""
    found = examples(help_of(capsys, command))
    assert len(found) >= 2
    for argv in found:
        assert argv[1] == command
        build_parser().parse_args(argv[1:])  # an example that is no command would exit 2


def test_run_help_names_the_bus_log_formats(capsys):
    """`run --help` said "candump -L text (bus.log, default), Vector ASC (bus.asc)": not the
    values the option takes, as sil's help names them."""
    assert "candump|asc|blf" in help_of(capsys, "run")


def test_node_help_lists_no_bus_option_a_node_refuses(capsys):
    """Its epilog listed `virtual`, which a node refuses (nobody to talk to)."""
    text = help_of(capsys, "node")
    assert "udp_multicast" in text and "socketcan" in text
    assert "virtual" not in text
    with pytest.raises(Exception, match="virtual"):  # still refused, as the help now says
        from argparse import Namespace

        from hil.cli import _node_refusals
        _node_refusals(Namespace(interface="virtual", role="firmware", out=None,
                                 record_hz=None, report=None))


def test_the_main_help_gives_the_exit_statuses(capsys):
    text = help_of(capsys).split("exit status:", 1)[1]
    rows = {line.strip().split("  ")[0] for line in text.splitlines() if line[2:3].strip()}
    assert rows == {"0", "1", "2", "130 143 129"}
    assert "bad input" in text and "Ctrl-C, SIGTERM or SIGHUP" in text


@pytest.mark.parametrize("command", ["split-report", "compare"])
def test_each_example_line_is_a_whole_command_to_paste(capsys, command):
    """Their one example was wrapped with the description, so the printed lines cut a command
    in two (`... --set` / `firmware.max_regen_current_a=25 && ...`)."""
    found = examples(help_of(capsys, command))
    assert found and found[-1][1] == command
    for argv in found:
        build_parser().parse_args(argv[1:])


@pytest.mark.parametrize("command, usage", [(("dbc", "check"), "[--control-period S] [FILE]"),
                                            (("params",), "[--all] [VEHICLE]")])
def test_a_positional_is_spelt_as_readme_and_the_help_text_name_it(capsys, command, usage):
    """`dbc check` and `params` showed `[file]` and `[vehicle]`, where README's Commands table
    (and `params --vehicle`'s help, "the same as VEHICLE") say FILE and VEHICLE."""
    text = help_of(capsys, *command)
    assert usage in text.split("\n\n", 1)[0]
