"""What a tuner minimises: an objective over the mean indices of a candidate's episodes, its
constraints, and the scoring of one generation of candidates in one ``evaluate_gains`` call.

An objective is written as ``EXPR[;CONSTRAINT...]``:

- ``EXPR`` is one index (``ase``, ``atae``, ``tec``) or a weighted sum such as ``atae+100*ase``
  (or a dict ``{"atae": 1, "ase": 100}``), of the indices' means over the generation's scenarios.
- a ``CONSTRAINT`` is ``INDEX<=LIMIT``: the mean of ``INDEX`` at most ``LIMIT`` (absolute), or at
  most ``LIMIT`` times the paper gains' mean on the *nominal twin* of the same scenarios when
  ``LIMIT`` ends in ``x`` (``tec<=1.05x``).

The default, :data:`DEFAULT_OBJECTIVE` ``atae;tec<=1.05x``: minimise mean ATAE with mean TEC at
most 5 % above the paper gains' on the same scenarios flown nominally. The paper gains are flown
on every scenario set a generation uses (once per set, cached), whether or not a constraint is
relative, since the penalties below scale with their objective value; those reference episodes
are not counted in the budget.

**The nominal twin** (:meth:`Evaluator.constraint_reference`): the same scenario seeds without
the conditions: the suite's and the overrides' options reduced to
:data:`morphenv.suites.TASK_OPTIONS` (no sensor noise, delay, vehicle scale, dispersion, ...), and
flown by ``nominal_evaluate`` where the conditions live in the evaluate function itself (``tune
--dispersions``: the undispersed ``evaluate_gains``). Under an input delay gains chatter (their
TEC grows to two or three times the nominal: docs/tuning.md, "Headroom"), so a limit relative to
the reference's delayed TEC would stop constraining; against the nominal twin a relative limit
keeps its meaning, the control effort the nominal task needs. Without conditions the twin is the scenario
set itself and the reference is the one flown for the penalty scale (the same numbers as before
the twin existed). The gains a relative limit refers to are the paper's, or ``reference_gains``
(``morphenv headroom``: the fixed gains it compares against).

Scores (:class:`Score`), one rule for every optimiser:

- ``violation``: the largest relative excess over the constraints, ``mean / limit - 1``; the
  candidate meets them when it is at most 0.
- ``penalised``: ``value + PENALTY * |reference value| * max(0, violation)``: each 1 % over a
  limit costs ``PENALTY`` % of the paper gains' objective value on the same scenarios. CMA-ES (and
  Optuna's CMA-ES and random samplers, which ignore constraints) minimise this; TPE, GP and
  NSGA-II get the raw value and the violation through ``trial.set_constraint``.
- a candidate with a diverged episode (the core's failure terminations) or a non-finite mean is
  infeasible and worst: its ``penalised`` is ``DIVERGED_FACTOR * |reference value| * (1 + failed
  fraction)`` (more failures rank worse), and a CMA-ES generation ranks it below every candidate
  that flew all its episodes (:meth:`Evaluator.cma_values`).
- candidates are ranked by :func:`rank_key`: those with no failure first, then those meeting the
  constraints, then by ``penalised``; the final choice on the validation suite uses the same key.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from morphenv.errors import ParameterError

__all__ = ["DEFAULT_OBJECTIVE", "INDICES", "Constraint", "Evaluator", "Objective", "Score", "parse_objective", "rank_key"]

INDICES: tuple[str, ...] = ("ase", "atae", "tec")
DEFAULT_OBJECTIVE = "atae;tec<=1.05x"

#: Each 1 % of constraint violation costs PENALTY % of the reference objective value.
PENALTY = 10.0
#: A candidate with a diverged episode scores DIVERGED_FACTOR x the reference value (or more).
DIVERGED_FACTOR = 10.0

_VALID = "an index (ase, atae, tec), a weighted sum such as 'atae+100*ase', optionally ';INDEX<=LIMIT' or ';INDEX<=FACTORx' constraints"
_TERM = re.compile(r"^\s*(?:([0-9.eE+-]+)\s*\*\s*)?([a-z]+)\s*(?:\*\s*([0-9.eE+-]+)\s*)?$")
_CONSTRAINT = re.compile(r"^\s*([a-z]+)\s*<=\s*([0-9.eE+-]+)\s*(x?)\s*$")


@dataclass(frozen=True)
class Constraint:
    """Mean ``index`` at most ``limit`` (times the paper gains' mean when ``relative``)."""

    index: str
    limit: float
    relative: bool

    def text(self) -> str:
        return f"{self.index}<={self.limit:g}{'x' if self.relative else ''}"


@dataclass(frozen=True)
class Objective:
    """Minimise ``sum(weights[i] * mean(i))`` subject to ``constraints``."""

    weights: Mapping[str, float]
    constraints: tuple[Constraint, ...] = ()

    def text(self) -> str:
        terms = "+".join(k if w == 1 else f"{w:g}*{k}" for k, w in self.weights.items())
        return ";".join([terms, *(c.text() for c in self.constraints)])

    def value(self, means: Mapping[str, np.ndarray]) -> np.ndarray:
        return sum(w * np.asarray(means[k], dtype=float) for k, w in self.weights.items())  # type: ignore[return-value]

    def limits(self, reference: Mapping[str, float]) -> list[float]:
        return [c.limit * reference[c.index] if c.relative else c.limit for c in self.constraints]


def _error(spec: Any, why: str) -> ParameterError:
    return ParameterError(f"objective {spec!r}: {why}: valid is {_VALID}", name="objective", valid=_VALID)


def _number(spec: Any, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise _error(spec, f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise _error(spec, f"{text!r} is not finite")
    return v


def _index(spec: Any, name: str) -> str:
    if name not in INDICES:
        raise _error(spec, f"unknown index {name!r}")
    return name


def parse_objective(spec: str | Mapping[str, float] | Objective | None) -> Objective:
    """An :class:`Objective` from its text (see the module docs), a ``{index: weight}`` dict, or
    None (the default); refused with :class:`ParameterError` naming ``objective``."""
    if spec is None:
        spec = DEFAULT_OBJECTIVE
    if isinstance(spec, Objective):
        return spec
    if isinstance(spec, Mapping):
        if not spec:
            raise _error(spec, "no index")
        weights = {}
        for k, w in spec.items():
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w):
                raise _error(spec, f"the weight of {k!r} must be a finite number")
            weights[_index(spec, k)] = float(w)
        return Objective(weights)
    if not isinstance(spec, str):
        raise _error(spec, f"expected a string or a dict, got {type(spec).__name__}")
    head, *rest = spec.split(";")
    weights: dict[str, float] = {}
    # split the sum at + between terms, not inside an exponent such as 1e+2
    for term in re.split(r"(?<![0-9][eE])\+", head):
        m = _TERM.match(term)
        if m is None:
            raise _error(spec, f"cannot read the term {term.strip()!r}")
        w = _number(spec, m.group(1)) if m.group(1) else 1.0
        w *= _number(spec, m.group(3)) if m.group(3) else 1.0
        k = _index(spec, m.group(2))
        weights[k] = weights.get(k, 0.0) + w
    constraints = []
    for text in rest:
        m = _CONSTRAINT.match(text)
        if m is None:
            raise _error(spec, f"cannot read the constraint {text.strip()!r}")
        limit = _number(spec, m.group(2))
        if limit <= 0:
            raise _error(spec, f"the limit of {text.strip()!r} must be positive")
        constraints.append(Constraint(_index(spec, m.group(1)), limit, bool(m.group(3))))
    return Objective(weights, tuple(constraints))


@dataclass
class Score:
    """One candidate on one scenario set."""

    means: dict[str, float]
    value: float
    violation: float
    failed: int
    episodes: int
    penalised: float
    reference_value: float

    @property
    def feasible(self) -> bool:
        return self.failed == 0 and self.violation <= 0

    def as_dict(self) -> dict[str, Any]:
        return {
            **self.means,
            "objective": self.value,
            "violation": self.violation,
            "failed": self.failed,
            "penalised": self.penalised,
            "feasible": self.feasible,
        }


def rank_key(score: Score) -> tuple[bool, bool, float]:
    """Smaller is better: no failure, then meeting the constraints, then ``penalised``."""
    return (score.failed > 0, score.violation > 0, score.penalised)


#: ``evaluate(controller, gain_sets, suite, threads=..., **overrides)`` with evaluate_gains' result.
EvaluateFn = Callable[..., Any]


def _default_evaluate(*args: Any, **kwargs: Any) -> Any:
    from morphenv.evaluation import evaluate_gains

    return evaluate_gains(*args, **kwargs)


def suite_key(suite: Any) -> tuple[Any, ...]:
    return (suite.name, tuple(suite.refs))


@dataclass
class Evaluator:
    """Scores gain tables on a scenario suite with ``objective``, in one evaluate_gains call per
    generation, against the paper gains (or ``reference_gains``) on the same scenarios (flown
    once per scenario set), an ``x``-relative limit against them on the nominal twin (see the
    module docs)."""

    controller: str
    objective: Objective
    threads: int = 0
    overrides: Mapping[str, Any] = field(default_factory=dict)
    evaluate: EvaluateFn = _default_evaluate
    #: flies the nominal twin where ``evaluate`` itself adds conditions (None: ``evaluate``)
    nominal_evaluate: EvaluateFn | None = None
    #: the gains the references fly (None: the paper's), and their name in the outputs
    reference_gains: Any = None
    reference_name: str = "paper"
    #: whether an ``x``-relative limit refers to the nominal twin (True, the tuner's rule) or to
    #: the reference gains on the scenarios as flown, conditions and all (headroom's ``flown``)
    constraint_on_twin: bool = True
    _references: dict[tuple[Any, ...], dict[str, float]] = field(default_factory=dict)
    _twins: dict[tuple[Any, ...], dict[str, float]] = field(default_factory=dict)
    reference_episodes: int = 0
    #: the condition options the nominal twins dropped, over every set so far
    removed_options: set[str] = field(default_factory=set)

    def _fly_reference(self, evaluate: EvaluateFn, suite: Any, overrides: Mapping[str, Any]) -> dict[str, float]:
        res = evaluate(self.controller, [self.reference_gains], suite, threads=self.threads, **overrides)
        self.reference_episodes += int(np.asarray(res.ase).size)
        means = {k: float(np.mean(getattr(res, k)[0])) for k in INDICES}
        means["objective"] = float(self.objective.value({k: np.array(v) for k, v in means.items() if k in INDICES}))
        means["failed"] = int(np.sum(res.failed[0]))
        return means

    def reference(self, suite: Any) -> dict[str, float]:
        """The reference gains' mean indices and objective value on ``suite`` (cached per set)."""
        key = suite_key(suite)
        if key not in self._references:
            self._references[key] = self._fly_reference(self.evaluate, suite, self.overrides)
        return self._references[key]

    def constraint_reference(self, suite: Any) -> dict[str, float]:
        """What an ``x``-relative limit multiplies: the reference gains' means on the nominal
        twin of ``suite`` (:meth:`reference` itself when ``suite`` flies no condition)."""
        from morphenv.suites import nominal_options

        if not self.constraint_on_twin:
            return self.reference(suite)
        twin = suite.nominal()
        overrides = nominal_options(self.overrides)
        if twin is suite and len(overrides) == len(self.overrides) and self.nominal_evaluate is None:
            return self.reference(suite)
        key = suite_key(twin) + (tuple(sorted(overrides.items(), key=repr)),)
        if key not in self._twins:
            self.removed_options |= (set(suite.options) | set(self.overrides)) - (set(twin.options) | set(overrides))
            self._twins[key] = self._fly_reference(self.nominal_evaluate or self.evaluate, twin, overrides)
        return self._twins[key]

    def describe_reference(self) -> dict[str, Any]:
        """Which reference the relative limits used (for a run's outputs)."""
        relative = [c.text() for c in self.objective.constraints if c.relative]
        gains = self.reference_name
        dispersed = self.nominal_evaluate is not None
        if not relative:
            text = "no relative constraint"
        elif not self.constraint_on_twin:
            text = f"the {gains} gains on the same scenarios as flown (conditions included)"
        elif self.removed_options or dispersed:
            dropped = ", ".join(sorted(self.removed_options)) or "none"
            text = f"the {gains} gains on the nominal twin of each scenario set (options dropped: {dropped}{'; undispersed' if dispersed else ''})"
        else:
            text = f"the {gains} gains on the same scenarios (nominal: no condition to drop)"
        return {
            "gains": gains,
            "relative_constraints": relative,
            "nominal_twin": bool(relative) and self.constraint_on_twin and (bool(self.removed_options) or dispersed),
            "dropped_options": sorted(self.removed_options),
            "undispersed": dispersed,
            "text": text,
        }

    def score(self, tables: Sequence[Any], suite: Any) -> tuple[list[Score], Any]:
        """Scores of ``tables`` (anything gains= takes) on every scenario of ``suite``, and the
        raw evaluate_gains result."""
        ref = self.reference(suite)
        res = self.evaluate(self.controller, list(tables), suite, threads=self.threads, **self.overrides)
        means = {k: np.mean(np.asarray(getattr(res, k), dtype=float), axis=1) for k in INDICES}
        values = self.objective.value(means)
        limits = self.limits(suite)
        failed = np.sum(np.asarray(res.failed, dtype=bool), axis=1)
        n = np.asarray(res.ase).shape[1]
        ref_scale = max(abs(ref["objective"]), 1e-300)
        scores = []
        for g in range(len(tables)):
            m = {k: float(means[k][g]) for k in INDICES}
            nf = int(failed[g])
            if not all(math.isfinite(v) for v in (*m.values(), float(values[g]))):
                nf = max(nf, 1)
            violation = max((m[c.index] / lim - 1 for c, lim in zip(self.objective.constraints, limits, strict=True)), default=0.0)
            if nf:
                penalised = DIVERGED_FACTOR * ref_scale * (1 + nf / n)
            else:
                penalised = float(values[g]) + PENALTY * ref_scale * max(0.0, violation)
            scores.append(Score(m, float(values[g]), float(violation), nf, n, float(penalised), ref["objective"]))
        return scores, res

    def limits(self, suite: Any) -> list[float]:
        """The objective's limits on ``suite`` (a relative one against the nominal twin)."""
        relative = any(c.relative for c in self.objective.constraints)
        return self.objective.limits(self.constraint_reference(suite) if relative else self.reference(suite))

    @staticmethod
    def cma_values(scores: Sequence[Score]) -> list[float]:
        """The values told to CMA-ES: ``penalised``, a diverged candidate below every other of
        the generation (CMA-ES uses only the ranking)."""
        finite = [s.penalised for s in scores if s.failed == 0]
        worst = max([*finite, *(s.penalised for s in scores)])
        return [s.penalised if s.failed == 0 else worst + abs(s.reference_value) * (1 + s.failed) for s in scores]
