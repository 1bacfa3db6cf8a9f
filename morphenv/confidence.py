"""The statistics of a claim, in one home: the bootstrap (:func:`bootstrap_ci`, two presets), the
interquartile mean (:func:`iqm`), the exact binomial interval (:func:`clopper_pearson`), and what is
built from them. For a suite's scores (``morphenv score --suite``): bootstrap intervals of means,
paired differences and relative changes, Clopper-Pearson failure bounds, Holm's step-down over a
family of comparisons, and the verdict line; across seeds (``morphenv benchmark``, as rliable):
the IQM with its CI and the probability of improvement; for Monte Carlo studies (``morphenv
robustness``) the one-sided success lower bound and McNemar's test on paired outcomes.

Every interval comes from :mod:`scipy.stats` (``bootstrap``, ``binomtest``, ``wilcoxon``), not
from formulas restated here; scipy is imported inside the functions, so ``import morphenv`` works
without it (it is in the ``tune`` extra). The bootstrap is seeded (``seed``: every call draws from
a fresh ``numpy.random.default_rng(seed)``, so a result does not depend on what ran before it).
Its two presets (:data:`BOOTSTRAP_PRESETS`):

- ``"per-episode"`` (:data:`PER_EPISODE`; a suite's episodes, ``morphenv score``): 10 000
  resamples, seed 0, BCa where BCa is defined and ``percentile`` where it is not (degenerate
  data, e.g. a constant shift, make BCa's acceleration 0/0); each result says which in
  ``"method"``. A resample whose statistic is not finite gives no interval.
- ``"across-seeds"`` (:data:`ACROSS_SEEDS`; one value per training seed, ``morphenv
  benchmark``): 50 000 resamples (rliable's), seed 0, ``percentile`` (rliable's
  ``get_interval_estimates`` default; with one task its stratified bootstrap is this plain one).
  scipy draws the resamples and computes the bootstrap distribution; the bounds are
  ``numpy.percentile`` of it (linear), where an infinite statistic (a seed that diverged on every
  scenario has an infinite ratio) is kept, ranked as the largest float so that interpolating
  between two of them is not ``inf - inf``, and a bound there is ``inf``; a NaN statistic gives no
  interval. (scipy's own quantile, ``(1 - g) y[j] + g y[j + 1]``, can differ from numpy's in the
  last bit where neighbouring resampled statistics tie: these bounds are the ones ``morphenv
  benchmark`` has always reported.)

Lower is better for every index (ASE, ATAE, TEC), so a policy *beats* a baseline on an index when
the paired difference ``policy - baseline`` is below zero with confidence. The rule of
:func:`verdict`, for a policy A against a baseline B on one suite:

- **beats B** on ASE and on ATAE: for each, the paired bootstrap CI of ``mean(A - B)`` lies
  wholly below zero AND Holm's step-down (:func:`holm`) rejects "no difference" (the two-sided
  Wilcoxon signed-rank p-value) at ``alpha`` over the whole family of comparisons the score makes
  on that suite (ASE and ATAE against every baseline: 2 x baselines comparisons);
- **TEC within +5 %**: the *upper* CI bound of the relative change ``mean(A) / mean(B) - 1`` is at
  most +5 % (the bound, not the point estimate: the stricter reading);
- **no more failures** than B: A's count of diverged episodes is at most B's.

A, B "beats" only when all three hold. Episodes where either side diverged drop out of that
paired comparison (their indices describe a vehicle tumbling out of its envelope, not a score);
the number dropped is reported and the failures are counted separately.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from morphenv._checks import check_choice, check_float, check_int
from morphenv.errors import ParameterError

__all__ = [
    "ACROSS_SEEDS",
    "BOOTSTRAP_PRESETS",
    "MissingScipy",
    "N_RESAMPLES",
    "PER_EPISODE",
    "TEC_MARGIN",
    "BootstrapPreset",
    "bootstrap_ci",
    "clopper_pearson",
    "failure_rate",
    "holm",
    "iqm",
    "iqm_ci",
    "mcnemar",
    "mean_ci",
    "paired_difference",
    "probability_of_improvement",
    "relative_change",
    "success_lower_bound",
    "verdict",
]

#: Bootstrap resamples by default of the per-episode statistics (:data:`PER_EPISODE`'s).
N_RESAMPLES = 10_000
#: How far above the baseline's TEC a policy's may be and still count as "within" (a fraction).
TEC_MARGIN = 0.05


class MissingScipy(ImportError):
    """scipy, which the statistics need, is not installed (it comes with ``pip install 'morphenv[tune]'``)."""


def _scipy_stats():
    try:
        from scipy import stats
    except ImportError as exc:
        raise MissingScipy("confidence statistics need scipy: pip install 'morphenv[tune]' (or pip install scipy)") from exc
    return stats


def _array(name: str, x: Any) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise ParameterError(f"{name} must be a 1-D array of episode values, got shape {a.shape}", name=name)
    if not np.isfinite(a).all():
        raise ParameterError(f"{name} holds a value that is not finite (leave diverged episodes out)", name=name, valid="finite numbers")
    return a


def _pair(a: Any, b: Any) -> tuple[np.ndarray, np.ndarray]:
    a, b = _array("a", a), _array("b", b)
    if a.shape != b.shape:
        raise ParameterError(f"a paired comparison needs as many values on each side: a has {a.size}, b has {b.size}", name="b")
    return a, b


def _check_common(confidence: float, n_resamples: int) -> None:
    check_float("confidence", confidence, 0.5, 0.999999)
    check_int("n_resamples", n_resamples, 100)


# --------------------------------------------------------------------------------------------
# the bootstrap, the IQM, Clopper-Pearson


@dataclass(frozen=True)
class BootstrapPreset:
    """How :func:`bootstrap_ci` draws an interval: ``methods`` (``scipy.stats.bootstrap``'s, tried
    in order until one gives finite bounds), ``n_resamples`` and ``seed`` by default, and
    ``bounds``: ``"scipy"`` (scipy's interval; a non-finite one gives none) or
    ``"numpy-percentile"`` (``numpy.percentile`` of scipy's bootstrap distribution, an infinite
    statistic kept as an infinite bound; percentile method only)."""

    name: str
    methods: tuple[str, ...]
    n_resamples: int
    seed: int
    bounds: str
    description: str


#: A suite's episodes (``morphenv score``): BCa, percentile where BCa is undefined; 10 000 resamples, seed 0.
PER_EPISODE = BootstrapPreset(
    "per-episode", ("BCa", "percentile"), N_RESAMPLES, 0, "scipy", "BCa (percentile where BCa is undefined), 10 000 resamples, seed 0: a suite's episodes"
)
#: One value per training seed (``morphenv benchmark``, rliable's): percentile; 50 000 resamples, seed 0.
ACROSS_SEEDS = BootstrapPreset(
    "across-seeds",
    ("percentile",),
    50_000,
    0,
    "numpy-percentile",
    "percentile (rliable's), 50 000 resamples, seed 0, infinite values kept: one value per seed",
)
#: The presets by name.
BOOTSTRAP_PRESETS: dict[str, BootstrapPreset] = {p.name: p for p in (PER_EPISODE, ACROSS_SEEDS)}

_BIG = np.finfo(np.float64).max


def _preset(preset: str | BootstrapPreset) -> BootstrapPreset:
    if isinstance(preset, BootstrapPreset):
        return preset
    return BOOTSTRAP_PRESETS[check_choice("preset", preset, BOOTSTRAP_PRESETS)]


def bootstrap_ci(
    data: Any,
    statistic: Callable[..., Any],
    *,
    preset: str | BootstrapPreset = PER_EPISODE,
    paired: bool = False,
    confidence: float = 0.95,
    n_resamples: int | None = None,
    seed: int | None = None,
) -> tuple[float | None, float | None, str | None]:
    """``(low, high, method)`` of ``scipy.stats.bootstrap``'s two-sided CI of ``statistic`` by a
    preset (``"per-episode"`` or ``"across-seeds"``, see the module docs).

    Args:
        data: one 1-D array of observations, or a tuple of them (several samples; ``paired``:
            resampled together, as pairs).
        statistic: vectorized, ``statistic(*samples, axis=-1)`` (scipy's ``vectorized=True``).
        n_resamples, seed: the preset's unless given; every call draws from a fresh
            ``numpy.random.default_rng(seed)``.

    Fewer than 2 observations, or a preset's every method failing, give no interval:
    ``(None, None, None)``.
    """
    p = _preset(preset)
    n_resamples = p.n_resamples if n_resamples is None else n_resamples
    seed = p.seed if seed is None else seed
    _check_common(confidence, n_resamples)
    check_int("seed", seed, 0)
    samples = tuple(np.asarray(d, dtype=np.float64) for d in (data if isinstance(data, tuple) else (data,)))
    if samples[0].size < 2:
        return None, None, None
    stats = _scipy_stats()

    for method in p.methods:
        with warnings.catch_warnings():
            # Degenerate data: BCa's NaN is the signal to fall back, its warning says nothing more;
            # an infinite statistic makes scipy's own interval and standard error warn, unused then.
            warnings.simplefilter("ignore")
            res = stats.bootstrap(
                samples,
                statistic,
                paired=paired,
                vectorized=True,
                n_resamples=n_resamples,
                confidence_level=confidence,
                method=method,
                rng=np.random.default_rng(seed),
            )
        if p.bounds == "numpy-percentile":
            return (*_percentile_bounds(res.bootstrap_distribution, confidence), method)
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(low) and math.isfinite(high):
            return low, high, method
    return None, None, None


def _percentile_bounds(theta: np.ndarray, confidence: float) -> tuple[float | None, float | None]:
    """The two-sided percentile bounds of a bootstrap distribution by ``numpy.percentile``; an
    infinite value ranked as the largest float (and a bound there mapped back to ``inf``); none
    where a value is NaN."""
    if np.isnan(theta).any():
        return None, None
    alpha = (1.0 - confidence) / 2.0
    bounds = np.percentile(np.minimum(theta, _BIG), [100 * alpha, 100 * (1 - alpha)])
    low, high = (float(v) if v < _BIG else math.inf for v in bounds)
    return low, high


def _interquartile_mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """The IQM along ``axis``: sorted, ``floor(n / 4)`` values cut from each end, the mean of the rest."""
    s = np.sort(np.moveaxis(x, axis, -1), axis=-1)
    cut = int(0.25 * s.shape[-1])
    middle = s[..., cut : s.shape[-1] - cut]
    with np.errstate(invalid="ignore"):  # inf - inf in a row of infinite ratios: NaN, as the mean
        return middle.mean(axis=-1)


def iqm(x: Any) -> float:
    """The interquartile mean: ``scipy.stats.trim_mean(x, 0.25)`` (the mean of the middle half,
    ``floor(n / 4)`` values cut from each end), computed without scipy; NaN for no values."""
    x = np.asarray(x, dtype=np.float64).ravel()
    return float(_interquartile_mean(x)) if x.size else math.nan


def iqm_ci(x: Any, confidence: float = 0.95, n_resamples: int = ACROSS_SEEDS.n_resamples, seed: int = ACROSS_SEEDS.seed) -> dict[str, Any]:
    """The IQM of ``x`` (one value per seed) with its ``"across-seeds"`` bootstrap CI:
    ``{"iqm", "low", "high", "n"}``; no CI (``None``) below 2 seeds or when a resample's IQM is
    undefined."""
    x = np.asarray(x, dtype=np.float64).ravel()
    low, high, _ = bootstrap_ci(x, _interquartile_mean, preset=ACROSS_SEEDS, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return {"iqm": iqm(x), "low": low, "high": high, "n": int(x.size)}


def _improvement(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return (x < 1.0).mean(axis=axis) + 0.5 * (x == 1.0).mean(axis=axis)


def probability_of_improvement(
    ratios: Any, confidence: float = 0.95, n_resamples: int = ACROSS_SEEDS.n_resamples, seed: int = ACROSS_SEEDS.seed
) -> dict[str, Any]:
    """P(a seed's policy does better than the baseline) from its ratios to the baseline (lower is
    better; a baseline is one deterministic run, so rliable's Mann-Whitney count reduces to the
    fraction of ratios below 1, ties counting half), with its ``"across-seeds"`` bootstrap CI:
    ``{"p", "low", "high", "n"}``."""
    x = np.asarray(ratios, dtype=np.float64).ravel()
    low, high, _ = bootstrap_ci(x, _improvement, preset=ACROSS_SEEDS, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return {"p": float(_improvement(x)) if x.size else math.nan, "low": low, "high": high, "n": int(x.size)}


def clopper_pearson(k: int, n: int, confidence: float = 0.95, alternative: str = "two-sided") -> tuple[float, float]:
    """The exact (Clopper-Pearson) CI ``(low, high)`` of a rate from ``k`` events in ``n`` trials:
    ``scipy.stats.binomtest(k, n, alternative=...).proportion_ci(method="exact")``;
    ``alternative`` ``"two-sided"``, ``"greater"`` (a lower bound) or ``"less"`` (an upper one)."""
    n = check_int("n", n, 1)
    k = check_int("k", k, 0, n)
    check_float("confidence", confidence, 0.5, 0.999999)
    check_choice("alternative", alternative, ("two-sided", "greater", "less"))
    stats = _scipy_stats()

    ci = stats.binomtest(k, n, alternative=alternative).proportion_ci(confidence_level=confidence, method="exact")
    return float(ci.low), float(ci.high)


# --------------------------------------------------------------------------------------------
# a suite's episodes


def _mean(x, axis=-1):
    return np.mean(x, axis=axis)


def mean_ci(x: Any, confidence: float = 0.95, seed: int = 0, n_resamples: int = N_RESAMPLES) -> dict[str, Any]:
    """The mean of ``x`` with its ``"per-episode"`` bootstrap CI: ``{"mean", "low", "high", "n", "method"}``
    (``mean`` None for no values; ``low``/``high``/``method`` None below 2 values)."""
    _check_common(confidence, n_resamples)
    x = _array("x", x)
    if x.size == 0:
        return {"mean": None, "low": None, "high": None, "n": 0, "method": None}
    low, high, method = bootstrap_ci(x, _mean, preset=PER_EPISODE, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return {"mean": float(x.mean()), "low": low, "high": high, "n": int(x.size), "method": method}


def _wilcoxon_p(d: np.ndarray) -> float | None:
    """Two-sided p-value of the Wilcoxon signed-rank test of ``d`` around 0 (1.0 when every
    difference is 0: nothing tells the sides apart)."""
    if d.size == 0:
        return None
    if not np.any(d):
        return 1.0
    stats = _scipy_stats()

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # few non-zero differences: scipy warns, the p-value stands
        return float(stats.wilcoxon(d, alternative="two-sided").pvalue)


def paired_difference(a: Any, b: Any, confidence: float = 0.95, seed: int = 0, n_resamples: int = N_RESAMPLES) -> dict[str, Any]:
    """``mean(a - b)`` of paired episode values with its bootstrap CI and the two-sided Wilcoxon
    signed-rank p-value (the input of :func:`holm`): ``{"mean", "low", "high", "n", "method", "p"}``."""
    _check_common(confidence, n_resamples)
    a, b = _pair(a, b)
    d = a - b
    out = mean_ci(d, confidence=confidence, seed=seed, n_resamples=n_resamples)
    out["p"] = _wilcoxon_p(d)
    return out


def _ratio_minus_one(a, b, axis=-1):
    return np.mean(a, axis=axis) / np.mean(b, axis=axis) - 1.0


def relative_change(a: Any, b: Any, confidence: float = 0.95, seed: int = 0, n_resamples: int = N_RESAMPLES) -> dict[str, Any]:
    """``mean(a) / mean(b) - 1`` (the ratio of the suite means minus one, a fraction) with a paired
    bootstrap CI of that ratio (episodes resampled as pairs): ``{"change", "low", "high", "n",
    "method"}``; ``change`` None when ``b``'s mean is 0 or there are no pairs."""
    _check_common(confidence, n_resamples)
    a, b = _pair(a, b)
    if a.size == 0 or b.mean() == 0.0:
        return {"change": None, "low": None, "high": None, "n": int(a.size), "method": None}
    # (A resample whose b-mean is 0 gives an infinite ratio: then no interval, rather than a wrong one.)
    low, high, method = bootstrap_ci((a, b), _ratio_minus_one, preset=PER_EPISODE, paired=True, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return {"change": float(_ratio_minus_one(a, b)), "low": low, "high": high, "n": int(a.size), "method": method}


def failure_rate(failures: int, n: int, confidence: float = 0.95) -> dict[str, Any]:
    """The failure rate ``failures / n`` with its exact (Clopper-Pearson) two-sided CI
    (:func:`clopper_pearson`): ``{"failures", "n", "rate", "low", "high"}``."""
    n = check_int("n", n, 1)
    failures = check_int("failures", failures, 0, n)
    low, high = clopper_pearson(failures, n, confidence)
    return {"failures": failures, "n": n, "rate": failures / n, "low": low, "high": high}


def success_lower_bound(successes: int, n: int, confidence: float = 0.95) -> float:
    """The one-sided exact (Clopper-Pearson) lower confidence bound of a success rate
    (:func:`clopper_pearson` with ``alternative="greater"``): the smallest rate that
    ``successes`` out of ``n`` runs do not rule out at ``confidence``. With no failure it is
    ``(1 - confidence) ** (1 / n)``: 299 clean runs show 99 % at 95 %."""
    n = check_int("n", n, 1)
    successes = check_int("successes", successes, 0, n)
    return clopper_pearson(successes, n, confidence, alternative="greater")[0]


def mcnemar(a: Any, b: Any) -> dict[str, Any]:
    """McNemar's exact test of paired success outcomes (``a[i]``, ``b[i]``: run ``i``'s success
    under each policy, on the same draws): only the discordant pairs count, ``a_only`` (A
    succeeded, B did not) and ``b_only``; under "no difference" each discordant pair is a fair
    coin, so the two-sided p-value is ``binomtest(a_only, a_only + b_only, 0.5)``'s (1.0 with no
    discordant pair). ``{"a_only", "b_only", "n", "p"}``."""
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.ndim != 1 or a.shape != b.shape:
        raise ParameterError(f"mcnemar needs two 1-D outcome arrays of one length, got shapes {a.shape} and {b.shape}", name="b")
    a_only, b_only = int(np.sum(a & ~b)), int(np.sum(~a & b))
    p = 1.0
    if a_only + b_only:
        p = float(_scipy_stats().binomtest(a_only, a_only + b_only, 0.5).pvalue)
    return {"a_only": a_only, "b_only": b_only, "n": int(a.size), "p": p}


def holm(pvalues: Sequence[float | None], alpha: float = 0.05) -> list[bool]:
    """Holm-Bonferroni step-down: which of the family's null hypotheses are rejected at family-wise
    error ``alpha``. The ``k``-th smallest p-value (from 0) is compared with ``alpha / (m - k)``;
    the first that fails stops the rejections. A None p-value (no test) is never rejected and
    still counts in ``m``."""
    check_float("alpha", alpha, 0.0, 1.0)
    p = [math.inf if v is None else float(v) for v in pvalues]
    m = len(p)
    rejected = [False] * m
    for k, i in enumerate(sorted(range(m), key=lambda i: p[i])):
        if p[i] > alpha / (m - k):
            break
        rejected[i] = True
    return rejected


# --------------------------------------------------------------------------------------------
# the verdict


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{value * 100:+.1f}"


def _level(confidence: float) -> str:
    return f"{confidence * 100:g} %"


def verdict(
    baseline: str,
    comparison: Mapping[str, Any],
    failures: int,
    baseline_failures: int,
    *,
    comparisons: int,
    alpha: float = 0.05,
    confidence: float = 0.95,
    tec_margin: float = TEC_MARGIN,
) -> dict[str, Any]:
    """The plain verdict of a policy against ``baseline`` (its label) on one suite, by the rule of
    the module docs.

    Args:
        comparison: per index (``"ase"``, ``"atae"``, ``"tec"``) ``{"difference":
            paired_difference(...) + {"holm_rejects": bool}, "relative": relative_change(...)}``.
        failures, baseline_failures: diverged episodes of the policy and of the baseline.
        comparisons: the size of the Holm family the ``holm_rejects`` flags came from.

    Returns:
        ``{"beats": bool, "better_on": [...], "tec_within": bool, "failures_ok": bool, "line": str}``.
    """
    better, reasons = [], []
    for index in ("ase", "atae"):
        d = comparison[index]["difference"]
        name = index.upper()
        if d["high"] is None:
            reasons.append(f"{name} difference has no CI")
        elif d["high"] >= 0.0:
            reasons.append(f"{name} difference CI {'includes 0' if d['low'] <= 0.0 else 'lies above 0 (worse)'}")
        elif not d.get("holm_rejects"):
            reasons.append(f"{name} not significant after Holm (p = {d['p']:.3g})")
        else:
            better.append(name)
    rel = comparison["tec"]["relative"]
    tec_within = rel["high"] is not None and rel["high"] <= tec_margin
    tec_text = (
        f"TEC {'within' if tec_within else 'not within'} +{tec_margin * 100:g} % by its upper bound "
        f"({_pct(rel['change'])} %, {_level(confidence)} CI [{_pct(rel['low'])}, {_pct(rel['high'])}] %)"
    )
    if not tec_within:
        reasons.append(tec_text if rel["high"] is not None else "TEC change has no CI")
    failures_ok = failures <= baseline_failures
    if not failures_ok:
        reasons.append(f"more failures ({failures} vs {baseline_failures})")
    beats = len(better) == 2 and tec_within and failures_ok
    family = f"Holm, {comparisons} comparison{'s' if comparisons != 1 else ''} at {alpha * 100:g} %"
    if beats:
        line = f"beats {baseline} on ASE and ATAE ({family}), {tec_text}, failures {failures} vs {baseline_failures}"
    else:
        line = f"does not beat {baseline}: " + "; ".join(reasons)
        if better:
            line += f" (better on {' and '.join(better)}, {family})"
    return {"beats": beats, "better_on": better, "tec_within": tec_within, "failures_ok": failures_ok, "line": line}
