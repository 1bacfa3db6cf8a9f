"""The ``morphenv`` command line: a table of commands, each in its own module.

``morphenv eval`` reproduces the paper's Table 6 (Cases 1 and 2, MMFAC and PD-MFAC) on the
calibrated ``paper-surrogate`` vehicle and prints ours | paper | ratio for ASE, ATAE and TEC.
``morphenv score --policy P`` scores a policy (an SB3 model, a gains file, ``mmfac`` or ``pd-mfac``,
or a kind a registered loader adds: :mod:`morphenv.policies`) on scenario suites with confidence
intervals and a verdict beside MMFAC and PD-MFAC (:mod:`morphenv.scoring`), or with
``--episodes`` on the paper's cases and a held-out randomised set (:mod:`morphenv.rollout`);
``morphenv eval --policy P`` is its deprecated alias, kept for one release. ``morphenv train`` trains a policy with stable-baselines3
(:mod:`morphenv.train`; needs ``pip install 'morphenv[sb3]'``, imported only by that subcommand
and by ``score`` of a model). ``morphenv tune`` tunes a controller's gains (:mod:`morphenv.tuning`); ``morphenv headroom`` tunes
them per scenario against fixed gains (:mod:`morphenv.tuning.headroom`).
``morphenv robustness`` runs a Monte Carlo dispersion study (:mod:`morphenv.robustness`).
``morphenv benchmark`` trains K seeds and aggregates their held-out scores (:mod:`morphenv.benchmark`).

Each command is a module of this package with ``add_parser(subparsers)`` (its options),
``run(args) -> int`` and ``guard(args)`` (what its error lines say: :class:`Guard`);
:func:`main` runs it through the one error mapping, :func:`run_command`, and its ``--json``
goes through the one writer, :func:`morphenv.report.to_json`. To add a command, write that
module and add it to :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import textwrap
from types import ModuleType

from morphenv import _core
from morphenv.cli._common import PROG
from morphenv.cli._errors import Guard, run_command
from morphenv.report import format_table  # its former home, kept for one release

__all__ = ["COMMANDS", "PROG", "Guard", "build_parser", "format_table", "main", "run_command"]

#: The commands, in the order ``morphenv --help`` lists them: name -> module.
COMMANDS: dict[str, str] = {
    "eval": "morphenv.cli.eval",
    "score": "morphenv.cli.score",
    "train": "morphenv.cli.train",
    "benchmark": "morphenv.cli.benchmark",
    "rl-study": "morphenv.cli.rl_study",
    "tune": "morphenv.cli.tune",
    "headroom": "morphenv.cli.headroom",
    "robustness": "morphenv.cli.robustness",
}


def command(name: str) -> ModuleType:
    """The module of command ``name``."""
    return importlib.import_module(COMMANDS[name])


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, but a line never breaks inside a hyphenated name: the names users
    copy from the help (``pd-mfac``, ``tuned-robust-mmfac-v0``, ``test-dispersed-v0``) stay whole."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        return textwrap.wrap(self._whitespace_matcher.sub(" ", text).strip(), width, break_on_hyphens=False)

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        text = self._whitespace_matcher.sub(" ", text).strip()
        return textwrap.fill(text, width, initial_indent=indent, subsequent_indent=indent, break_on_hyphens=False)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="morphenv: attitude control of large-scale morphing unmanned vehicles (Rust core).",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_core.__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        command(name).add_parser(subparsers)
    for sub in subparsers.choices.values():
        # argparse formats help when it is asked for, so the class can be set after construction
        if sub.formatter_class is argparse.HelpFormatter:
            sub.formatter_class = HelpFormatter
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs the command line with ``argv`` (default ``sys.argv[1:]``) and returns the exit code:
    0 on success, 2 for bad input (argparse's convention), 1 when an output cannot be written or
    an optional dependency (stable-baselines3 for ``train``) is missing, 130 on Ctrl-C."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(argv)
        args.argv = argv
    except SystemExit as exc:  # --help, --version or a usage error: argparse already printed
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    module = command(args.command)
    return run_command(args.command, module.run, args, module.guard(args))


if __name__ == "__main__":
    raise SystemExit(main())
