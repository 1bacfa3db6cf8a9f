"""A stand-in for ``morphenv.suites`` and ``morphenv.evaluate_gains`` with their documented
signatures, for test_tune while main lacks them: the scenarios are the paper's cases flown with
light sensor noise seeded per scenario (so scenarios differ), one ``simulate`` per episode.
test_tune uses it only when ``import morphenv.suites`` fails."""

from __future__ import annotations

import random
import time
from dataclasses import dataclass

import numpy as np

import morphenv
from morphenv.errors import ParameterError

_NOISE = (2e-4, 2e-3)
_FAILURES = ("diverged",)


@dataclass(frozen=True)
class ScenarioRef:
    kind: str
    seed: int
    case: int | None

    @property
    def label(self) -> str:
        return f"case{self.case}-seed{self.seed}"


class Suite:
    def __init__(self, name, split, refs, options=None):
        self.name, self.split, self.refs = name, split, tuple(refs)
        self.options = dict(options or {})
        self.description = f"stand-in {name}"

    def __len__(self):
        return len(self.refs)

    def __getitem__(self, i):
        return self.refs[i]

    @property
    def is_test(self):
        return self.split == "test"

    def head(self, k):
        return Suite(f"{self.name}[:{k}]", self.split, self.refs[:k], self.options)

    def sample(self, k, seed):
        idx = sorted(random.Random(seed).sample(range(len(self.refs)), k))
        return Suite(f"{self.name}~{k}@{seed}", self.split, [self.refs[i] for i in idx], self.options)


def _refs(start, n):
    return [ScenarioRef("random", start + i, 1 + i % 2) for i in range(n)]


_SUITES = {
    "paper": Suite("paper", "paper", [ScenarioRef("paper", 0, 1), ScenarioRef("paper", 0, 2)]),
    "train-v0": Suite("train-v0", "train", _refs(0, 1000)),
    "val-v0": Suite("val-v0", "val", _refs(10**9, 6)),
    "test-v0": Suite("test-v0", "test", _refs(2 * 10**9, 6)),
}


class suites:  # noqa: N801 - stands in for the module
    Suite = Suite

    @staticmethod
    def names():
        return list(_SUITES)

    @staticmethod
    def get(name):
        if isinstance(name, Suite):
            return name
        if name not in _SUITES:
            raise ParameterError(f"unknown suite {name!r}", name="suite", valid=", ".join(_SUITES))
        return _SUITES[name]

    @staticmethod
    def check_tunable(suite, allow_test_suite=False):
        if suite.is_test and not allow_test_suite:
            raise ParameterError(f"suite {suite.name!r} is a test suite", name="suite")


@dataclass
class Result:
    ase: np.ndarray
    atae: np.ndarray
    tec: np.ndarray
    termination: np.ndarray
    failed: np.ndarray
    refs: tuple
    episodes: int
    seconds: float


def evaluate_gains(controller, gain_sets, suite, threads=0, backend=None, **overrides):
    suite = suites.get(suite)
    t0 = time.perf_counter()
    g, s = len(gain_sets), len(suite)
    out = {k: np.zeros((g, s)) for k in ("ase", "atae", "tec")}
    term = np.empty((g, s), dtype=object)
    for i, gains in enumerate(gain_sets):
        for j, ref in enumerate(suite.refs):
            noise = {} if ref.kind == "paper" else {"sensor_noise": _NOISE}
            tr = morphenv.simulate(case=ref.case, seed=ref.seed, controller=controller, gains=gains, **noise, **suite.options, **overrides)
            for k in out:
                out[k][i, j] = tr.indices[k]
            term[i, j] = tr.termination
    failed = np.vectorize(lambda t: t != "none")(term) if term.size else np.zeros((g, s), bool)
    return Result(out["ase"], out["atae"], out["tec"], term.astype(str), failed.astype(bool), suite.refs, g * s, time.perf_counter() - t0)


def api():
    """``(suites module, evaluate_gains)``: main's when it has them, else the stand-ins."""
    try:
        from morphenv.evaluation import evaluate_gains as real_evaluate

        from morphenv import suites as real_suites
    except ImportError:
        return suites, evaluate_gains
    return real_suites, real_evaluate


def run_worker(spec: dict) -> dict:
    """One ``tune`` from a JSON-able spec (for the multi-process tests): suites by name, ``*_head``
    keys cut them, ``sleep`` slows every evaluation call down (s)."""
    from morphenv.tuning import run as tuning_run

    suite_api, evaluate = api()
    tuning_run._suites = lambda: suite_api
    spec = dict(spec)
    pause = spec.pop("sleep", 0.0)
    for key in ("val_suite", "test_suite"):
        head = spec.pop(f"{key}_head", None)
        if head is not None and spec.get(key) is not None:
            spec[key] = suite_api.get(spec[key]).head(head)

    def slow(*args, **kwargs):
        time.sleep(pause)
        return evaluate(*args, **kwargs)

    return tuning_run.tune(evaluate=slow if pause else evaluate, **spec)


if __name__ == "__main__":
    import json
    import sys

    run_worker(json.loads(sys.argv[1]))
