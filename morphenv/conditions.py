"""Hidden conditions for Python: the ``dispersion=`` argument of ``morphenv.simulate``,
``morphenv.evaluate_gains`` (through a suite's ``options``) and every env, converted to what the
core takes. The quantities, their ranges and the named dispersions live in the core
(``rust/morphenv-core/src/conditions.rs``) and are read from ``morphenv._core`` here; see
``docs/conditions.md`` for the spec format, the faults and the seed rule.

A dispersion is given as a name (:data:`NAMES`: ``"none"``, ``"default-v0"``), a spec dict
``{quantity: distribution, "effectiveness_fault": {...}, "disturbance_fault": {...}}``, or the
path of a JSON or TOML file holding such a dict.
"""

from __future__ import annotations

import json
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from morphenv import _core
from morphenv.errors import ParameterError

__all__ = ["DISPERSIONS", "FAULTS", "NAMES", "QUANTITIES", "read_table", "resolve", "spec"]

#: Every dispersible quantity by name: ``nominal``, ``valid`` (its range, in words), ``unit``,
#: ``integer`` and ``doc``, as the core declares them (they are run options).
QUANTITIES: dict[str, dict[str, Any]] = {q["name"]: q for q in _core.CONDITION_QUANTITIES}

#: The fault entries a spec may hold besides the quantities, as the core declares them.
FAULTS: tuple[str, ...] = tuple(_core.FAULTS)

#: The named dispersions' specs, from the core.
DISPERSIONS: Mapping[str, dict[str, Any]] = _core.DISPERSIONS

#: The names a dispersion may be given by.
NAMES: tuple[str, ...] = tuple(DISPERSIONS)


def read_table(path: str | os.PathLike[str], what: str = "dispersion") -> dict[str, Any]:
    """The table a spec file holds: ``.toml`` is TOML, anything else JSON. A file that cannot be
    read, parsed, or holds no table is refused naming it (``ParameterError`` named ``what``);
    ``morphenv robustness``'s ``dispersions`` files are read here too."""
    path = Path(path)
    kind = "TOML" if path.suffix.lower() == ".toml" else "JSON"
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(f"{what} file {str(path)!r} cannot be read: {exc.strerror or exc}", name=what) from None
    try:
        data = tomllib.loads(text) if kind == "TOML" else json.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"{what} file {str(path)!r} is not valid {kind}: {exc}", name=what) from None
    if not isinstance(data, dict):
        raise ParameterError(f"{what} file {str(path)!r} must hold a table, got {type(data).__name__}", name=what)
    return data


def resolve(dispersion: Any) -> str | dict[str, Any] | None:
    """``dispersion`` as the core's run option: a name stays a name, a file path becomes its
    dict, a dict stays a dict; every entry checked by the core (``ParameterError`` naming it)."""
    if dispersion is None:
        return None
    if isinstance(dispersion, str) and dispersion in DISPERSIONS:
        return dispersion
    if isinstance(dispersion, (str, os.PathLike)):
        path = Path(dispersion)
        if not (path.suffix in (".json", ".toml") or path.exists()):
            raise ParameterError(
                f"unknown dispersion {str(dispersion)!r}: valid names are {', '.join(NAMES)}, or a spec dict, or a .json / .toml file",
                name="dispersion",
                valid=", ".join(NAMES),
            )
        dispersion = read_table(path)
    if not isinstance(dispersion, Mapping):
        raise ParameterError(f"dispersion must be a name, a dict or a file path, got {type(dispersion).__name__}", name="dispersion")
    spec_dict = dict(dispersion)
    _core.dispersion_spec(spec_dict)
    return spec_dict


def spec(dispersion: Any) -> dict[str, Any]:
    """The full spec dict of ``dispersion`` (a named one's table), as the core reads it."""
    resolved = resolve(dispersion)
    return _core.dispersion_spec("none" if resolved is None else resolved)
