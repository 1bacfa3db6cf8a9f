"""What every command of the command line shares: the program name, the one error line, the
``--x-kwargs`` JSON objects, the command recorded in a run's provenance and the one ``--json``
writer."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from morphenv.errors import ParameterError
from morphenv.report import to_json

PROG = "morphenv"


def error(command: str, message: str) -> None:
    """The one shape of an error line: ``morphenv COMMAND: error: MESSAGE`` on stderr."""
    print(f"{PROG} {command}: error: {message}", file=sys.stderr)


def warn(command: str, message: str) -> None:
    print(f"{PROG} {command}: warning: {message}", file=sys.stderr)


def json_arg(flag: str, text: str | None) -> dict[str, Any]:
    """A ``--x-kwargs`` JSON object (``{}`` when not given); a :class:`ParameterError` naming
    ``flag`` when it is not one."""
    if text is None:
        return {}
    try:
        value = json.loads(text)
    except ValueError as exc:
        raise ParameterError(f"{flag} is not valid JSON: {exc}", name=flag) from None
    if not isinstance(value, dict):
        raise ParameterError(f"{flag} must be a JSON object, got {text!r}", name=flag)
    return value


def recorded_command(args: argparse.Namespace) -> list[str] | None:
    """The command line as typed, for a run's provenance (None when :func:`morphenv.cli.main`
    did not parse it)."""
    return [PROG, *args.argv] if getattr(args, "argv", None) is not None else None


def print_json(value: Any) -> None:
    """The one ``--json`` writer: ``value`` as strict JSON on stdout (NaN and inf become
    ``null``: :func:`morphenv.report.to_json`)."""
    print(to_json(value))


def open_backend(backend: str, address: str | None) -> Any:
    """The backend ``--backend``/``--address`` name (``tune``, ``headroom``), connected (None:
    the local threads)."""
    if backend == "local":
        if address is not None:
            raise ParameterError("--address is for --backend ray", name="--address")
        return None
    from morphenv.backends.ray import RayBackend

    return RayBackend(address=address).connect()


def missing_tuning_dependency(exc: ImportError) -> str:
    """The error line of a missing optional dependency of ``tune`` and ``headroom``."""
    # cmaes or optuna, imported where a run needs them; the Ray backend's message says what to install
    return f"{exc}: pip install cmaes optuna scipy" if isinstance(exc, ModuleNotFoundError) else str(exc)
