"""Scenario suites: named, versioned, seeded lists of scenarios that every evaluator takes
(:func:`morphenv.evaluate_gains`, ``morphenv tune``, ``morphenv score --suite``).

>>> from morphenv import suites
>>> s = suites.get("test-v0")
>>> len(s), s[0]                         # (300, ScenarioRef(kind='random', seed=2000000000))
>>> s.head(20)                           # the first 20, as a suite of their own

================= ======= ===========================================================================
suite             split   scenarios
================= ======= ===========================================================================
``paper``         paper   the paper's Cases 1 and 2 (noise seed 0)
``train-v0``      train   100 000 random scenarios, reset seeds 0 ... 99 999: what tuners train on
``val-v0``        val     100 random scenarios, reset seeds 1 000 000 000 + i: for choosing among
                          candidates (a tuner's finalists), never for reporting
``test-v0``       test    300 random scenarios, reset seeds 2 000 000 000 + i: held out, only for
                          reporting; tuners refuse it unless told ``allow_test_suite``
``test-noise-v0`` test    ``test-v0``'s scenarios with sensor noise (1e-4 rad, 1e-3 rad/s) and a
                          2-step (0.02 s) measurement delay
================= ======= ===========================================================================

``train-dispersed-v0``, ``val-dispersed-v0`` and ``test-dispersed-v0`` are ``train-v0``, ``val-v0``
and ``test-v0``'s scenarios under the ``default-v0`` dispersion (option ``{"dispersion":
"default-v0"}``): each scenario draws hidden conditions (vehicle scales, delays, sensor noise and
bias, faults) from its own seed, see ``docs/conditions.md``; :meth:`Suite.nominal` gives the
undispersed twin.

A random scenario is the one an env draws when reset with the scenario's seed
(``gym.make("morphenv/Torque-v2", scenario="random").reset(seed=s)``, default randomization
ranges, the paper's 36 s), which ``morphenv.simulate(scenario="random", seed=s)`` flies exactly.

**The seed ranges are disjoint** (:data:`SEED_RANGES`): training reset seeds lie in
``[0, 1e9)``, validation in ``[1e9, 2e9)``, test in ``[2e9, 3e9)``. RL training stays out of the
validation and test scenarios this way: ``morphenv train --seed S`` resets sub-env ``i`` with
``S + i``, which it keeps inside the training range, and every later episode of a sub-env takes
its scenario from the sub-env's own episode stream (a fresh 64-bit episode seed per episode, see
``morphenv.envs``), never from a reset seed. Such an episode could only repeat a held-out one if
its 64-bit episode seed equalled one of the 400 validation and test episode seeds: for a billion
training episodes the chance of that is below 400 * 1e9 / 2**64 = 2e-8.

**Versioning**: a suite's scenarios never change. :meth:`Suite.fingerprint` digests every
scenario it holds (initial state, morphing, reference and disturbance at every control step,
sensors, actuator), and ``tests/test_suites.py`` pins each suite's: a change to the randomiser
that changes a scenario fails that test, and the changed suite ships under a new version
(``test-v1``) beside the old one.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from morphenv import _core
from morphenv._checks import check_choice, check_int
from morphenv.errors import ParameterError

__all__ = ["SEED_RANGES", "SPLITS", "SUITES", "TASK_OPTIONS", "ScenarioRef", "Suite", "check_tunable", "get", "names", "nominal_options", "register"]

#: Reset-seed ranges of the random scenarios of each split; disjoint.
SEED_RANGES: dict[str, range] = {"train": range(0, 10**9), "val": range(10**9, 2 * 10**9), "test": range(2 * 10**9, 3 * 10**9)}
#: The splits a suite belongs to.
SPLITS = ("paper", "train", "val", "test")
#: The simulate overrides that define the task a suite flies (its length, integration, actuation
#: model) rather than a condition it flies under. A suite's nominal twin (:meth:`Suite.nominal`)
#: keeps these and drops every other option (sensor noise, delays, vehicle scale, rudder changes,
#: a dispersion, ...): an option added later counts as a condition unless it is listed here.
TASK_OPTIONS: tuple[str, ...] = ("steps", "substeps", "actuator", "inertia_rate_term")


def nominal_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` without its conditions: only the :data:`TASK_OPTIONS` among them."""
    return {k: v for k, v in options.items() if k in TASK_OPTIONS}


@dataclass(frozen=True)
class ScenarioRef:
    """One scenario of a suite: ``kind`` ``"paper"`` (the paper's Case ``case``, sensor noise
    seeded ``seed``) or ``"random"`` (the random scenario an env's reset with ``seed`` draws)."""

    kind: str
    seed: int
    case: int | None = None

    @property
    def label(self) -> str:
        return f"paper case {self.case}" if self.kind == "paper" else f"random {self.seed}"

    def core(self) -> tuple[str, int, int]:
        """As the core takes it: ``(kind, case, seed)``."""
        return (self.kind, self.case or 0, self.seed)

    def simulate_kwargs(self) -> dict[str, Any]:
        """The ``scenario``, ``case`` and ``seed`` of the ``morphenv.simulate`` call flying it."""
        return {"scenario": self.kind, "case": self.case, "seed": self.seed}

    def env_kwargs(self) -> dict[str, Any]:
        """The env kwargs that make an env's ``reset(seed=self.seed)`` fly it (``scenario``, and
        ``case`` for a paper case). A paper case's sensor noise is seeded differently in the env
        (from its episode stream) than here: the same only where the suite has no sensor noise."""
        return {"scenario": "paper", "case": self.case} if self.kind == "paper" else {"scenario": "random"}


@dataclass(frozen=True)
class Suite:
    """A named, versioned list of scenarios: the paper's ``cases`` then one random scenario per
    reset seed of ``seeds``, every episode flown with the simulate overrides ``options``.

    Use :func:`get` for the registered ones; :meth:`head` and :meth:`sample` give sub-suites.
    """

    name: str
    split: str
    description: str
    cases: tuple[int, ...] = ()
    seeds: Sequence[int] = ()
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_choice("split", self.split, SPLITS)
        if self.split in SEED_RANGES:
            allowed = SEED_RANGES[self.split]
            stray = [s for s in (self.seeds[0], self.seeds[-1]) if s not in allowed] if len(self.seeds) else []
            if stray or (not isinstance(self.seeds, range) and any(s not in allowed for s in self.seeds)):
                raise ParameterError(f"suite {self.name!r}: a {self.split} suite's seeds must lie in [{allowed.start}, {allowed.stop})", name="seeds")

    def __len__(self) -> int:
        return len(self.cases) + len(self.seeds)

    def __getitem__(self, i: int) -> ScenarioRef:
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"suite {self.name!r} has {n} scenarios")
        i %= n
        if i < len(self.cases):
            return ScenarioRef("paper", 0, self.cases[i])
        return ScenarioRef("random", int(self.seeds[i - len(self.cases)]))

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def __repr__(self) -> str:
        return f"Suite({self.name!r}, split={self.split!r}, scenarios={len(self)})"

    @property
    def refs(self) -> tuple[ScenarioRef, ...]:
        """Every scenario, in order."""
        return tuple(self)

    @property
    def is_test(self) -> bool:
        """A held-out suite: only for reporting."""
        return self.split == "test"

    def head(self, k: int) -> Suite:
        """The first ``k`` scenarios (``k`` in ``[1, len]``), as a suite named ``"<name>[:k]"``."""
        k = check_int("scenarios", k, 1, len(self))
        cases = self.cases[:k]
        return self._subset(f"{self.name}[:{k}]", cases, self.seeds[: k - len(cases)])

    def sample(self, k: int, seed: int) -> Suite:
        """``k`` scenarios drawn without replacement, a pure function of ``(k, seed)`` (NumPy's
        PCG64 seeded ``seed``): paper cases first, then the random ones in the order drawn."""
        k = check_int("scenarios", k, 1, len(self))
        picks = np.random.default_rng(check_int("seed", seed, 0)).choice(len(self), size=k, replace=False)
        refs = [self[int(i)] for i in picks]
        return self._subset(f"{self.name}~{k}@{seed}", tuple(r.case for r in refs if r.kind == "paper"), tuple(r.seed for r in refs if r.kind == "random"))

    def one(self, i: int) -> Suite:
        """Scenario ``i`` alone, as a suite named ``"<name>[i]"`` (with the suite's options)."""
        i = check_int("scenario", i, 0, len(self) - 1)
        ref = self[i]
        return self._subset(f"{self.name}[{i}]", (ref.case,) if ref.kind == "paper" else (), () if ref.kind == "paper" else (ref.seed,))

    def nominal(self) -> Suite:
        """The nominal twin: the same scenarios without the condition options (every option but
        :data:`TASK_OPTIONS`, a ``dispersion`` included): the nominal problem a tuner's relative
        limits refer to. A ``*-dispersed-*`` suite whose only condition is its dispersion is named
        as its undispersed twin (``test-dispersed-v0`` -> ``test-v0``), any other ``"<name>@nominal"``;
        the suite itself when it has no condition."""
        kept = nominal_options(self.options)
        if len(kept) == len(self.options):
            return self
        only_dispersion = set(self.options) - set(kept) == {"dispersion"}
        name = self.name.replace("-dispersed-", "-", 1) if only_dispersion and "-dispersed-" in self.name else f"{self.name}@nominal"
        return Suite(name, self.split, f"{self.description} (nominal twin)", self.cases, self.seeds, kept)

    def _subset(self, name: str, cases: tuple[int, ...], seeds: Sequence[int]) -> Suite:
        return Suite(name, self.split, f"{self.description} (subset)", tuple(cases), seeds, dict(self.options))

    def fingerprint(self) -> str:
        """A hex digest of every scenario (see the module docs), with the suite's options."""
        from morphenv.simulation import run_options

        options = run_options(self.options)
        digest = hashlib.sha256()
        for ref in self:
            digest.update(_core.scenario_fingerprint(ref.core(), options).to_bytes(8, "little"))
        return digest.hexdigest()[:16]


#: The registered suites by name.
SUITES: dict[str, Suite] = {}


def register(suite: Suite) -> Suite:
    """Adds ``suite`` to :data:`SUITES` (its name must be new)."""
    if suite.name in SUITES:
        raise ParameterError(f"suite {suite.name!r} is already registered", name="suite")
    SUITES[suite.name] = suite
    return suite


def names() -> list[str]:
    return list(SUITES)


def get(suite: str | Suite) -> Suite:
    """A suite by name (or the suite itself)."""
    if isinstance(suite, Suite):
        return suite
    return SUITES[check_choice("suite", suite, SUITES)]


def check_tunable(suite: str | Suite, allow_test_suite: bool = False) -> Suite:
    """The suite, refused when it is a held-out test suite and ``allow_test_suite`` is not set:
    tuning on the suite a result is reported on makes the report worthless."""
    s = get(suite)
    if s.is_test and not allow_test_suite:
        raise ParameterError(
            f"suite {s.name!r} is a held-out test suite, kept for reporting: tune on train-v0 (choose among candidates on val-v0), "
            "or pass allow_test_suite=True (--allow-test-suite) if you really mean it",
            name="suite",
            valid="a paper, train or val suite",
        )
    return s


_TEST_SEEDS = range(SEED_RANGES["test"].start, SEED_RANGES["test"].start + 300)
register(Suite("paper", "paper", "the paper's Cases 1 and 2", cases=(1, 2)))
register(Suite("train-v0", "train", "random scenarios for training", seeds=range(0, 100_000)))
register(Suite("val-v0", "val", "random scenarios for choosing among candidates", seeds=range(SEED_RANGES["val"].start, SEED_RANGES["val"].start + 100)))
register(Suite("test-v0", "test", "held-out random scenarios, for reporting only", seeds=_TEST_SEEDS))
register(
    Suite(
        "test-noise-v0",
        "test",
        "test-v0 with sensor noise (1e-4 rad, 1e-3 rad/s) and a 2-step measurement delay",
        seeds=_TEST_SEEDS,
        options={"sensor_noise": (1e-4, 1e-3), "delay_steps": 2},
    )
)
# test-v0 and its twins under default-v0's hidden conditions (docs/conditions.md): each scenario
# draws its vehicle scales, delays, sensor noise and bias and faults from its own seed.
register(Suite("train-dispersed-v0", "train", "train-v0 under the default-v0 dispersion", seeds=range(0, 100_000), options={"dispersion": "default-v0"}))
register(
    Suite(
        "val-dispersed-v0",
        "val",
        "val-v0 under the default-v0 dispersion",
        seeds=range(SEED_RANGES["val"].start, SEED_RANGES["val"].start + 100),
        options={"dispersion": "default-v0"},
    )
)
register(Suite("test-dispersed-v0", "test", "test-v0 under the default-v0 dispersion", seeds=_TEST_SEEDS, options={"dispersion": "default-v0"}))
