"""The command line's layout: a table of commands, one module each, all run through one error
mapping (morphenv.cli.run_command)."""

from __future__ import annotations

import argparse

import pytest

from morphenv import cli
from morphenv.cli import COMMANDS, Guard, command, main, run_command
from morphenv.errors import ParameterError


def test_every_command_is_a_module_with_its_parser_run_and_guard():
    parser = cli.build_parser()
    names = parser._subparsers._group_actions[0].choices
    assert list(names) == list(COMMANDS)
    for name in COMMANDS:
        module = command(name)
        assert callable(module.add_parser) and callable(module.run) and callable(module.guard)


def _args(**kw):
    return argparse.Namespace(**kw)


@pytest.mark.parametrize(
    "exc, code, message",
    [
        (ParameterError("x = 0 is out of range"), 2, "morphenv demo: error: x = 0 is out of range"),
        (ImportError("no scipy: pip install scipy"), 1, "morphenv demo: error: no scipy: pip install scipy"),
        (OSError(13, "Permission denied"), 1, "morphenv demo: error: cannot write to DIR: Permission denied"),
        (PermissionError(13, "Permission denied", "DIR/x.json"), 1, "morphenv demo: error: cannot write to DIR/x.json: Permission denied"),
        (KeyboardInterrupt(), 130, "morphenv demo: error: interrupted: the chunks so far are kept"),
    ],
)
def test_what_stops_a_command_is_one_line_and_an_exit_code(exc, code, message, capsys):
    def run(args):
        raise exc

    assert run_command("demo", run, _args(), Guard(out="DIR", interrupted="the chunks so far are kept")) == code
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == message + "\n"


def test_ctrl_c_without_a_note_and_a_missing_dependency_reworded(capsys):
    def interrupted(args):
        raise KeyboardInterrupt

    assert run_command("demo", interrupted, _args(), Guard()) == 130
    assert capsys.readouterr().err == "morphenv demo: error: interrupted\n"

    def missing(args):
        raise ModuleNotFoundError("No module named 'cmaes'")

    assert run_command("demo", missing, _args(), Guard(missing=lambda exc: f"{exc}: pip install cmaes")) == 1
    assert capsys.readouterr().err == "morphenv demo: error: No module named 'cmaes': pip install cmaes\n"


def test_eval_and_score_refusals_go_through_the_mapping(capsys):
    assert main(["eval", "--format", "png"]) == 2
    assert capsys.readouterr().err == "morphenv eval: error: --format applies only with --plot\n"
    assert main(["score", "--policy", "mmfac", "--env-kwargs", "[1]"]) == 2
    assert capsys.readouterr().err == "morphenv score: error: --env-kwargs must be a JSON object, got '[1]'\n"


def test_a_closed_stdout_stops_quietly(capsys):
    def run(args):  # `morphenv eval | head`: the reader left
        raise BrokenPipeError(32, "Broken pipe")

    assert run_command("demo", run, _args(), Guard()) == 141
    assert capsys.readouterr().err == ""


def test_the_former_module_s_names_still_import():
    from morphenv.cli import build_parser, format_table  # noqa: F401
    from morphenv.report import format_table as home

    assert cli.format_table is home
