"""Text and JSON output of the scoring commands: :func:`format_report` (``morphenv score``),
:func:`to_json` (``--json`` of every command) and :func:`fmt`, the one number formatter of the
command line's tables.

In JSON, NaN (no episode completed) and infinity (a worst decile with a diverged episode) become
``null``, so the output is strict JSON.
"""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from morphenv.rollout import PAPER_SEED

__all__ = ["fmt", "format_report", "jsonable", "to_json"]


def fmt(value: float | None, spec: str, *, infinite: str = "n/a") -> str:
    """``format(value, spec)``; ``"n/a"`` for None and NaN, ``infinite`` for +-inf (a table of
    scores says ``"diverged"`` there, one of paper figures ``"n/a"``)."""
    if value is None or math.isnan(value):
        return "n/a"
    return infinite if math.isinf(value) else format(value, spec)


def jsonable(value: Any) -> Any:
    """Turns NaN and inf into ``None`` (strict JSON) and paths/tuples into strings/lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def to_json(value: Any) -> str:
    """``value`` as indented strict JSON (see :func:`jsonable`)."""
    return json.dumps(jsonable(value), indent=2, allow_nan=False)


def format_report(result: Mapping[str, Any]) -> str:
    """The text report of ``morphenv score`` (:func:`morphenv.rollout.evaluate`'s result): a
    Table 6-shaped block per set (rows: the baselines, then the policy), with failure rate and
    worst-decile ASE."""

    def cell(value: float | None, spec: str) -> str:
        return fmt(value, spec, infinite="diverged")

    lines = [
        f"morphenv score --policy {result['source']}: {result['policy']} on {result['env_id']}"
        + (f", env kwargs {json.dumps(result['env_kwargs'], sort_keys=True)}" if result["env_kwargs"] else ""),
        "Baselines fly morphenv/Torque-v2 on the same scenarios. Vehicle: paper-surrogate (docs/vehicle.md), a calibrated surrogate, not the paper's data.",
        "",
    ]
    held = result["held_out"]
    label_w = max(12, *(len(v) for v in result["labels"].values()))
    head = f"{'set':<24} {'controller':<{label_w}} | {'ASE (rad^2)':>12} {'ATAE (rad)':>11} {'TEC (rad)':>10} | {'failed':>8} {'worst-10% ASE':>14}"
    lines += [head, "-" * len(head)]
    for s in result["sets"]:
        name = s["name"]
        if s["key"] == "random":
            name = f"{name} ({len(s['seeds'])})"
        for j, c in enumerate(result["controllers"]):
            sc = s["scores"][c]
            label = result["labels"][c] + (" *" if c == "policy" else "")
            failed = f"{sc['failures']}/{sc['episodes']}"
            lines.append(
                f"{name if j == 0 else '':<24} {label:<{label_w}} | {cell(sc['ase'], '.6f'):>12} {cell(sc['atae'], '.3f'):>11}"
                f" {cell(sc['tec'], '.4f'):>10} | {failed:>8} {cell(sc['worst_decile_ase'], '.6f'):>14}"
            )
    lines.append("")
    notes = [
        "* the policy.  ASE, ATAE, TEC: means over the episodes that did not diverge (n/a: none did); failed = "
        "diverged episodes; worst-10% ASE: mean ASE of the worst ceil(n/10) episodes, 'diverged' when one of them did."
    ]
    if held["episodes"]:
        notes.append(
            f"held-out random: {held['episodes']} randomised scenarios, episode i reset with seed "
            f"{held['seed']} + i ({held['seed']}-{held['seed'] + held['episodes'] - 1}); paper cases: seed {PAPER_SEED}."
        )
    for note in notes:
        lines += textwrap.wrap(note, width=100, subsequent_indent="  ")
    return "\n".join(lines)
