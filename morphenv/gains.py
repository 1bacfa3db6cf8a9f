"""Gain sets: the adaptive-law gains of every loop (MMFAC, PD-MFAC, the rudder loop) per
channel, and the gains file that carries them.

A gains file names the controller it flies and overrides any subset of the paper's Tables 3-5::

    {"controller": "mmfac",
     "gains": {"mmfac": {"roll": {"rho1": 0.02}, "pitch": {"eta": 0.02}},
               "rudder": {"yaw": {"rho": 0.6}}}}

Loops are ``mmfac``, ``pd-mfac`` and ``rudder``; channels ``roll``, ``yaw``, ``pitch`` (body axes
x, y, z); the gains of each loop, their meaning, unit and valid range are
``morphenv.schema.fields("mmfac gains by channel")`` (and ``"pd-mfac ..."``, ``"rudder ..."``).
Only the laws' gains are here: torque and deflection limits, the control step and the reset
thresholds belong to the controller config, the actuator and the scenario.

Anything that takes ``gains=`` (``morphenv.simulate``, every env, ``MmfacPolicy``,
``PdMfacPolicy``, ``morphenv score``) accepts a :class:`GainSet`, a gains file's content (a
dict with ``"gains"``), a bare gains table ``{loop: {channel: {gain: value}}}``, a preset name
(:data:`PRESETS`) or the path of a gains file.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from morphenv import _core
from morphenv._checks import check_choice
from morphenv._files import write_atomic
from morphenv.errors import ParameterError

__all__ = ["CHANNELS", "CONTROLLERS", "GainSet", "LOOPS", "PRESETS", "load", "resolve"]

#: Loop names, as in gains files.
LOOPS: tuple[str, ...] = tuple(_core.GAIN_LOOPS)
#: Channel names in body-axis order (x, y, z).
CHANNELS: tuple[str, ...] = tuple(_core.CHANNELS)
#: The attitude controllers a gains file can name, and the attitude loop each flies.
CONTROLLERS: dict[str, str] = {"mmfac": "mmfac", "pd-mfac": "pd-mfac"}

_FILE_KEYS = ("controller", "gains", "provenance")


class GainSet(Mapping[str, Any]):
    """Every loop's gains, every channel: a read-only mapping ``{loop: {channel: {gain: value}}}``
    validated by the core, optionally naming the controller it is meant for.

    Build one with :meth:`paper`, :meth:`from_overrides`, :func:`load` or :func:`resolve`.
    """

    __slots__ = ("_table", "controller", "provenance")

    def __init__(self, table: Mapping[str, Any] | None = None, controller: str | None = None, provenance: Mapping[str, Any] | None = None) -> None:
        if controller is not None:
            check_choice("controller", controller, CONTROLLERS)
        self._table: dict[str, Any] = _core.gain_set(_plain(table) if table is not None else None)
        self.controller = controller
        #: Where the gains come from (a tuner's command, commit, versions, seeds, scores), or None.
        self.provenance: dict[str, Any] | None = json.loads(json.dumps(provenance)) if provenance is not None else None

    @classmethod
    def paper(cls, controller: str | None = None) -> GainSet:
        """The paper's Tables 3-5."""
        return cls(None, controller)

    @classmethod
    def from_overrides(cls, overrides: Mapping[str, Any], controller: str | None = None) -> GainSet:
        """The paper's gains with ``overrides`` (any subset of the table) applied."""
        return cls(overrides, controller)

    def __getitem__(self, loop: str) -> Any:
        return self._table[loop]

    def __iter__(self):
        return iter(self._table)

    def __len__(self) -> int:
        return len(self._table)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, GainSet):
            return self._table == other._table and self.controller == other.controller
        return NotImplemented

    def __hash__(self) -> int:
        # Provenance is not part of the gains: two files with the same gains are equal.
        return hash(json.dumps([self.controller, self._table], sort_keys=True))

    def __repr__(self) -> str:
        changed = self.overrides()
        return f"GainSet(controller={self.controller!r}, overrides={changed!r})"

    def table(self) -> dict[str, Any]:
        """The whole table as plain nested dicts (a copy)."""
        return json.loads(json.dumps(self._table))

    def overrides(self) -> dict[str, Any]:
        """The gains that differ from the paper's, as a table."""
        paper = _core.gain_set(None)
        out: dict[str, Any] = {}
        for loop, channels in self._table.items():
            for channel, values in channels.items():
                for name, v in values.items():
                    if paper[loop][channel][name] != v:
                        out.setdefault(loop, {}).setdefault(channel, {})[name] = v
        return out

    def to_dict(self) -> dict[str, Any]:
        """The gains file's content: ``{"controller": ..., "gains": {...}}`` (every gain), and
        ``"provenance"`` where the gain set has one."""
        out: dict[str, Any] = {"controller": self.controller, "gains": self.table()}
        if self.provenance is not None:
            out["provenance"] = json.loads(json.dumps(self.provenance))
        return out

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the gains file atomically: a reader never sees a half-written file."""
        path = write_atomic(path, self.to_json() + "\n")
        return path

    def attitude_loop_for(self, controller: str) -> None:
        """Refuses a gain set meant for another controller, or one that overrides the gains of
        an attitude loop ``controller`` does not fly (almost certainly a mistake)."""
        check_choice("controller", controller, CONTROLLERS)
        if self.controller is not None and self.controller != controller:
            raise ParameterError(
                f"gains: the gains file is for controller {self.controller!r}; it must be {controller!r} to fly with controller={controller!r}",
                name="gains.controller",
                valid=repr(controller),
            )
        foreign = [loop for loop in self.overrides() if loop in CONTROLLERS.values() and loop != CONTROLLERS[controller]]
        if foreign:
            raise ParameterError(
                f"gains: overrides {foreign[0]!r} gains, but {controller!r} flies the {CONTROLLERS[controller]!r} loop: "
                f"valid loops are {CONTROLLERS[controller]!r} and 'rudder'",
                name=f"gains.{foreign[0]}",
                valid=f"{CONTROLLERS[controller]!r} and 'rudder'",
            )


def _plain(value: Any) -> Any:
    """Nested mappings as plain dicts (so the core sees dicts, whatever the Mapping type)."""
    if isinstance(value, GainSet):
        return value.table()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


#: Where the shipped presets' gains files live: ``<name>.json`` each, with its provenance.
PRESET_DIR = Path(__file__).with_name("presets")


def _shipped_presets() -> dict[str, GainSet]:
    return {path.stem: load(path) for path in sorted(PRESET_DIR.glob("*.json"))}


#: Named gain sets usable wherever a gains file is: ``{name: GainSet}``: ``paper`` (Tables 3-5)
#: and the gains files shipped in :data:`PRESET_DIR` (``tuned-mmfac-v0``, ``tuned-pd-mfac-v0``:
#: what the default ``morphenv tune`` found, its provenance in ``PRESETS[name].provenance``).
PRESETS: dict[str, GainSet] = {"paper": GainSet.paper()}


def load(path: str | os.PathLike[str]) -> GainSet:
    """Reads a gains file (see the module docs); refused with :class:`ParameterError` naming the
    file when it is unreadable, not JSON, or out of the validated ranges."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(f"gains file {str(path)!r} cannot be read: {exc.strerror or exc}", name="gains") from exc
    try:
        content = json.loads(text)
    except ValueError as exc:
        raise ParameterError(f"gains file {str(path)!r} is not valid JSON: {exc}", name="gains") from exc
    try:
        return from_content(content)
    except ParameterError as exc:
        raise ParameterError(f"gains file {str(path)!r}: {exc}", name=exc.name, valid=exc.valid) from exc


def from_content(content: Any) -> GainSet:
    """A gains file's parsed content: ``{"controller": ..., "gains": {...}}``."""
    if not isinstance(content, Mapping) or "gains" not in content:
        raise ParameterError('a gains file holds {"controller": ..., "gains": {loop: {channel: {gain: value}}}}', name="gains")
    unknown = sorted(set(content) - set(_FILE_KEYS))
    if unknown:
        raise ParameterError(f"unknown gains file key {unknown[0]!r}: valid keys are {', '.join(_FILE_KEYS)}", name=unknown[0], valid=", ".join(_FILE_KEYS))
    provenance = content.get("provenance")
    if provenance is not None and not isinstance(provenance, Mapping):
        raise ParameterError("a gains file's provenance is a table {key: value}", name="provenance")
    return GainSet(content["gains"], content.get("controller"), provenance)


def resolve(gains: Any) -> GainSet:
    """Whatever a ``gains=`` argument takes (see the module docs) as a :class:`GainSet`; None is
    the paper's."""
    if gains is None:
        return GainSet.paper()
    if isinstance(gains, GainSet):
        return gains
    if isinstance(gains, Mapping):
        return from_content(gains) if "gains" in gains else GainSet(gains)
    if isinstance(gains, str) and gains in PRESETS:
        return PRESETS[gains]
    if isinstance(gains, (str, os.PathLike)):
        if isinstance(gains, str) and not gains.endswith(".json") and not Path(gains).exists():
            raise ParameterError(
                f"unknown gains {gains!r}: a preset ({', '.join(PRESETS)}), a gains file path, or a gains table",
                name="gains",
                valid=", ".join(PRESETS),
            )
        return load(gains)
    raise ParameterError(f"gains: expected a GainSet, a gains table, a preset name or a file path, got {type(gains).__name__}", name="gains")


PRESETS.update(_shipped_presets())
