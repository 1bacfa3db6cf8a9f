"""The core's config schemas, read from ``morphenv._core.SCHEMAS``: every field of every config
with its meaning, unit, type, valid range and default, declared once in Rust.

The Python layer renders its docstrings, CLI help and override tables from here, so none of it
restates a default or a range. :func:`describe` writes the argument list of a docstring.
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterable, Mapping
from typing import Any

from morphenv import _core

#: ``{config name: [field dict]}`` as the core declares them (see :func:`fields`).
SCHEMAS: Mapping[str, list[dict[str, Any]]] = _core.SCHEMAS


def fields(config: str) -> dict[str, dict[str, Any]]:
    """The fields of ``config`` by name. Each is a dict with ``name``, ``doc`` (its meaning),
    ``unit``, ``type`` (float, int, bool, str, table), ``optional`` (None accepted), ``valid`` (the
    valid range or choices, in words), ``choices``, ``table`` (the schema of a table field) and
    ``default``."""
    return {f["name"]: f for f in SCHEMAS[config]}


def defaults(config: str) -> dict[str, Any]:
    """Every field's default value."""
    return {name: f["default"] for name, f in fields(config).items()}


def _default_text(f: Mapping[str, Any]) -> str:
    d = f["default"]
    if d is None:
        return "None"
    if f["type"] == "table":
        return f"morphenv.schema.defaults({f['table']!r})"
    if isinstance(d, float) and d == float("inf"):
        return "inf"
    return repr(d)


def field_line(f: Mapping[str, Any]) -> str:
    """One field as a sentence: ``name`` (unit; valid; default): meaning."""
    unit = f["unit"]
    valid = f["valid"] if f["type"] != "table" else f"a table of {f['table']} fields" + (", or None" if f.get("optional") else "")
    parts = [p for p in (unit if unit not in ("", "1") else "", valid, f"default {_default_text(f)}") if p]
    return f"``{f['name']}`` ({'; '.join(parts)}): {f['doc']}"


def describe(config: str, names: Iterable[str] | None = None, indent: str = "    ") -> str:
    """A bullet list of ``config``'s fields (all, or ``names`` in that order) for a docstring."""
    table = fields(config)
    chosen = list(table) if names is None else list(names)
    return "\n".join(
        textwrap.fill(field_line(table[n]), width=96, initial_indent=f"{indent}- ", subsequent_indent=f"{indent}  ", break_on_hyphens=False) for n in chosen
    )
