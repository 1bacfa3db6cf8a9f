"""The command line's one error mapping: every command runs through :func:`run_command`, which
turns what stops it into one line on stderr and an exit code."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass

from morphenv.cli._common import error
from morphenv.errors import ParameterError

__all__ = ["Guard", "run_command"]


@dataclass(frozen=True)
class Guard:
    """What a command's error lines say about one of its runs.

    Attributes:
        out: the output an :class:`OSError` without a file name was writing to.
        interrupted: what Ctrl-C left behind and how to go on, or None when there is nothing to say.
        missing: the message of a missing optional dependency (an :class:`ImportError`), from it.
    """

    out: str = "the output directory"
    interrupted: str | None = None
    missing: Callable[[ImportError], str] = str


def run_command(command: str, run: Callable[[argparse.Namespace], int], args: argparse.Namespace, guard: Guard) -> int:
    """``run(args)``'s exit code, or what stopped it as one line on stderr and its code: a refused
    parameter 2, a missing optional dependency 1, an unwritable output 1, Ctrl-C 130, a closed
    stdout (``morphenv eval | head``) 141, quietly, like other command-line tools."""
    try:
        return run(args)
    except BrokenPipeError:  # an OSError, but nothing to say: the reader left
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    except ParameterError as exc:
        error(command, str(exc))
        return 2
    except ImportError as exc:
        error(command, guard.missing(exc))
        return 1
    except OSError as exc:
        error(command, f"cannot write to {exc.filename or guard.out}: {exc.strerror or exc}")
        return 1
    except KeyboardInterrupt:
        error(command, "interrupted" if guard.interrupted is None else f"interrupted: {guard.interrupted}")
        return 130
