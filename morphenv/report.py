"""Text and JSON output of the command line: :func:`format_table` (``morphenv eval``'s Table 6),
:func:`format_report` (``morphenv score --episodes``), :func:`to_json` (``--json`` of every
command) and :func:`fmt`, the one number formatter of the command line's tables.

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

import numpy as np

from morphenv import _core
from morphenv.paper import CHANNELS, CONTROLLER_LABELS, INDICES, PHASES, REPORTED_PHASES, SURROGATE_NOTE, VEHICLE, tec_steps
from morphenv.rollout import PAPER_SEED

__all__ = ["fmt", "format_report", "format_table", "jsonable", "to_json"]


def fmt(value: float | None, spec: str, *, infinite: str = "n/a") -> str:
    """``format(value, spec)``; ``"n/a"`` for None and NaN, ``infinite`` for +-inf (a table of
    scores says ``"diverged"`` there, one of paper figures ``"n/a"``)."""
    if value is None or math.isnan(value):
        return "n/a"
    return infinite if math.isinf(value) else format(value, spec)


def jsonable(value: Any) -> Any:
    """Turns NaN and inf into ``None`` (strict JSON), NumPy scalars and arrays into numbers and
    lists, and paths/tuples into strings/lists."""
    if isinstance(value, (np.generic, np.ndarray)):
        value = value.tolist()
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
    """``value`` as indented strict JSON (see :func:`jsonable`; any other object as its ``str``):
    the one ``--json`` writer of the command line, never a bare ``NaN`` or ``Infinity``."""
    return json.dumps(jsonable(value), indent=2, allow_nan=False, default=str)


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


def _signed(value: float | None) -> str:
    """``+0.1234`` style, with no ``-0.0000``."""
    return fmt(value, "+.4f").replace("-0.0000", "+0.0000")


#: Table 6 columns: index -> (heading, format of ours, format of paper)
_TABLE_FORMATS = {
    "ase": ("ASE (rad^2)", ".6f", ".4f"),
    "atae": ("ATAE (rad)", ".3f", ".4f"),
    "tec": ("TEC (rad)", ".4f", ".4f"),
}


def format_table(results, substeps: int | None = None) -> str:
    """The text report of ``morphenv eval``: a Table 6-shaped block, then the TEC step and the
    end-of-phase attitude errors."""
    lines: list[str] = []
    sub = f"{substeps}" if substeps is not None else f"{_core.DEFAULT_SUBSTEPS} (default)"
    lines.append(
        f"morphenv eval: the paper scenario (Che et al., Drones 2023, Sec. 4): {PHASES[-1].end:g} s, "
        f"phases {PHASES[0].name}-{PHASES[-1].name}, RK4 substeps {sub}"
    )
    lines.append(f"Vehicle: {VEHICLE}, a CALIBRATED SURROGATE (docs/vehicle.md), NOT the paper's data.")
    lines += textwrap.wrap(SURROGATE_NOTE, width=100, initial_indent="  ", subsequent_indent="  ")
    lines.append("")

    # Table 6
    cell = (10, 9, 7)  # ours, paper, ratio widths
    group_w = sum(cell) + 2
    head1 = f"{'case':>4}  {'controller':<10} |" + "|".join(f" {_TABLE_FORMATS[k][0]:^{group_w}}" for k in INDICES) + "| run"
    head2 = f"{'':>4}  {'':<10} |" + "|".join(f" {'ours':>{cell[0]}}{'paper':>{cell[1]}}{'ratio':>{cell[2]}}  " for _ in INDICES) + "|"
    lines += [head1, head2, "-" * (len(head2) + 10)]
    for r in results:
        row = f"{r['case']:>4}  {CONTROLLER_LABELS[r['controller']]:<10} |"
        for k in INDICES:
            _, f_ours, f_paper = _TABLE_FORMATS[k]
            row += f" {fmt(r['ours'][k], f_ours):>{cell[0]}}{fmt(r['paper'][k], f_paper):>{cell[1]}}{fmt(r['ratio'][k], '.2f'):>{cell[2]}}  |"
        row += " complete" if r["termination"] == "none" else f" DIVERGED: {r['termination']}"
        lines.append(row)
    lines.append("ratio = ours / paper.  ASE, ATAE, TEC are the paper's eqs. 44-46, SI radians.")

    steps = tec_steps(results)
    if steps:
        lines.append("")
        lines.append("TEC step, TEC(case 2) - TEC(case 1), rad (the rudder loop cancelling the eq. 43 disturbance):")
        for controller, s in steps.items():
            ratio = s["ours"] / s["paper"] if s["paper"] else math.nan
            lines.append(f"  {CONTROLLER_LABELS[controller]:<10} ours {fmt(s['ours'], '.4f')}   paper {fmt(s['paper'], '.4f')}   ratio {fmt(ratio, '.2f')}")

    lines.append("")
    lines.append(
        f"Attitude error, desired - actual, deg, at the end of phases {', '.join(REPORTED_PHASES)} (the last control "
        "step before t = " + ", ".join(f"{_phase_end(p):g}" for p in REPORTED_PHASES) + " s):"
    )
    ch_head = " ".join(f"{c:>8}" for c in CHANNELS)
    w = len(ch_head)
    lines.append(f"{'case':>4}  {'controller':<10} |" + "|".join(f" {'end of ' + p:^{w}} " for p in REPORTED_PHASES) + "|")
    lines.append(f"{'':>4}  {'':<10} |" + "|".join(f" {ch_head} " for _ in REPORTED_PHASES) + "|")
    for r in results:
        row = f"{r['case']:>4}  {CONTROLLER_LABELS[r['controller']]:<10} |"
        for p in REPORTED_PHASES:
            e = r["end_of_phase_error_deg"].get(p)
            cells = " ".join(f"{_signed(e[c]) if e else 'n/a':>8}" for c in CHANNELS)
            row += f" {cells} |"
        lines.append(row)
    return "\n".join(lines)


def _phase_end(name: str) -> float:
    return next(p.end for p in PHASES if p.name == name)
