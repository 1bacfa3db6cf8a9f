"""morphenv.confidence: the statistics of ``morphenv score --suite`` against cases whose answer is
known (a constant shift, Clopper-Pearson's closed form at 0 failures, Holm on textbook examples),
and the verdict's rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from morphenv.confidence import failure_rate, holm, mean_ci, paired_difference, relative_change, verdict
from morphenv.errors import ParameterError

pytest.importorskip("scipy")

FAST = {"n_resamples": 2000}


@pytest.fixture
def x():
    return np.random.default_rng(7).lognormal(0.0, 0.5, 200)


def test_mean_ci_brackets_the_mean_like_the_normal_interval(x):
    r = mean_ci(x, **FAST)
    assert r["n"] == 200 and r["mean"] == pytest.approx(x.mean()) and r["method"] == "BCa"
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert r["low"] < r["mean"] < r["high"]
    assert (r["high"] - r["low"]) == pytest.approx(2 * half, rel=0.15)


def test_the_bootstrap_is_seeded(x):
    assert mean_ci(x, seed=3, **FAST) == mean_ci(x, seed=3, **FAST)
    assert mean_ci(x, seed=3, **FAST)["low"] != mean_ci(x, seed=4, **FAST)["low"]


def test_a_constant_shift_gives_a_ci_around_the_shift(x):
    noisy = paired_difference(x + 0.3 + np.random.default_rng(1).normal(0.0, 0.05, x.size), x, **FAST)
    assert noisy["low"] < 0.3 < noisy["high"] and noisy["high"] - noisy["low"] < 0.03
    assert noisy["p"] < 1e-10
    exact = paired_difference(x + 0.3, x, **FAST)
    assert exact["low"] == pytest.approx(0.3, abs=1e-12) and exact["high"] == pytest.approx(0.3, abs=1e-12)
    # all differences equal: BCa is undefined, the percentile interval is the point
    flat = paired_difference(np.full(12, 2.0), np.full(12, 1.5), **FAST)
    assert (flat["mean"], flat["low"], flat["high"], flat["method"]) == (0.5, 0.5, 0.5, "percentile")


def test_no_difference_has_p_one_and_a_ci_around_zero(x):
    same = paired_difference(x, x, **FAST)
    assert same["p"] == 1.0 and same["low"] == same["high"] == 0.0
    swapped = paired_difference(x, np.random.default_rng(2).permutation(x), **FAST)
    assert swapped["low"] < 0.0 < swapped["high"] and swapped["p"] > 0.05


def test_relative_change_is_the_ratio_of_means_minus_one_with_a_paired_ci(x):
    r = relative_change(1.1 * x, x, **FAST)
    assert r["change"] == pytest.approx(0.1) and r["low"] == pytest.approx(0.1) and r["high"] == pytest.approx(0.1)
    # A 5 % change hidden under scenario-to-scenario spread 10x larger: pairing sees through it.
    y = 1.05 * x * np.random.default_rng(3).normal(1.0, 0.01, x.size)
    paired = relative_change(y, x, **FAST)
    assert paired["low"] < 0.05 < paired["high"] and paired["low"] > 0.03 and paired["high"] < 0.07
    assert paired["change"] == pytest.approx(y.mean() / x.mean() - 1.0)
    assert relative_change(x, np.zeros_like(x))["change"] is None


def test_fewer_than_two_values_have_no_interval():
    assert mean_ci([]) == {"mean": None, "low": None, "high": None, "n": 0, "method": None}
    one = mean_ci([1.5])
    assert one["mean"] == 1.5 and one["low"] is None and one["method"] is None


def test_clopper_pearson():
    r = failure_rate(0, 230)
    assert r["rate"] == 0.0 and r["low"] == 0.0
    assert r["high"] == pytest.approx(1.0 - 0.025 ** (1 / 230), rel=1e-9)  # the closed form at k = 0
    assert r["high"] == pytest.approx(0.0159, abs=5e-5)
    full = failure_rate(230, 230)
    assert full["high"] == 1.0 and full["low"] == pytest.approx(0.025 ** (1 / 230), rel=1e-9)
    mid = failure_rate(5, 100)
    assert mid["low"] < 0.05 < mid["high"]


@pytest.mark.parametrize(
    "pvalues, expected",
    [
        ([0.01, 0.04, 0.03, 0.005], [True, False, False, True]),  # 0.005 <= .05/4, 0.01 <= .05/3, 0.03 > .05/2: stop
        ([0.01, 0.02, 0.03, 0.04], [True, False, False, False]),
        ([0.02, 0.04], [True, True]),  # Holm rejects both where Bonferroni (0.025 each) rejects one
        ([0.04, 0.02], [True, True]),
        ([0.03, 0.2, 0.001], [False, False, True]),  # 0.03 > .05/2
        ([0.001, None], [True, False]),  # a comparison without a test counts in m
        ([], []),
    ],
)
def test_holm_textbook(pvalues, expected):
    assert holm(pvalues, alpha=0.05) == expected


def _comparison(ase, atae, tec_rel, rejects=(True, True)):
    def diff(lo_hi, reject):
        return {"mean": sum(lo_hi) / 2, "low": lo_hi[0], "high": lo_hi[1], "p": 1e-6 if reject else 0.2, "holm_rejects": reject}

    return {
        "ase": {"difference": diff(ase, rejects[0])},
        "atae": {"difference": diff(atae, rejects[1])},
        "tec": {"relative": {"change": sum(tec_rel) / 2, "low": tec_rel[0], "high": tec_rel[1]}},
    }


def test_verdict_rule():
    good = verdict("MMFAC", _comparison((-2e-4, -1e-4), (-9.0, -6.0), (0.008, 0.016)), 0, 0, comparisons=4)
    assert good["beats"] and good["line"].startswith(
        "beats MMFAC on ASE and ATAE (Holm, 4 comparisons at 5 %), TEC within +5 % by its upper bound (+1.2 %, 95 % CI [+0.8, +1.6] %)"
    )
    zero = verdict("MMFAC", _comparison((-2e-4, -1e-4), (-3.0, 1.0), (0.0, 0.01)), 0, 0, comparisons=4)
    assert not zero["beats"] and zero["line"].startswith("does not beat MMFAC: ATAE difference CI includes 0")
    assert zero["better_on"] == ["ASE"]
    # the TEC rule reads the upper bound, not the point estimate
    tec = verdict("PD-MFAC", _comparison((-2e-4, -1e-4), (-9.0, -6.0), (0.03, 0.07)), 0, 0, comparisons=2)
    assert not tec["beats"] and not tec["tec_within"] and "TEC not within +5 % by its upper bound (+5.0 %" in tec["line"]
    holm_keeps = verdict("MMFAC", _comparison((-2e-4, -1e-4), (-9.0, -6.0), (0.0, 0.01), rejects=(False, True)), 0, 0, comparisons=4)
    assert not holm_keeps["beats"] and "ASE not significant after Holm" in holm_keeps["line"]
    failures = verdict("MMFAC", _comparison((-2e-4, -1e-4), (-9.0, -6.0), (0.0, 0.01)), 3, 1, comparisons=4)
    assert not failures["beats"] and "more failures (3 vs 1)" in failures["line"]


def test_bad_input_names_the_parameter():
    with pytest.raises(ParameterError, match="as many values") as info:
        paired_difference([1.0, 2.0], [1.0])
    assert info.value.name == "b"
    with pytest.raises(ParameterError, match="not finite") as info:
        mean_ci([1.0, math.nan])
    assert info.value.name == "x"
    with pytest.raises(ParameterError, match="failures") as info:
        failure_rate(5, 3)
    assert info.value.name == "failures"
    with pytest.raises(ParameterError, match="confidence"):
        mean_ci([1.0, 2.0], confidence=1.5)
    with pytest.raises(ParameterError, match="n_resamples"):
        mean_ci([1.0, 2.0], n_resamples=0)


# --------------------------------------------------------------------------------------------
# one bootstrap, two presets: today's intervals bit for bit (values computed at commit 5ff5767,
# before the per-episode and across-seed bootstraps became presets of one function)


@pytest.fixture(scope="module")
def pinned_data():
    rng = np.random.default_rng(1234)
    episodes = rng.gamma(2.0, 0.01, 300)
    paired = episodes * rng.uniform(0.8, 1.1, 300)
    seeds = {n: rng.uniform(0.7, 1.3, n) for n in (1, 2, 5, 10)}
    return episodes, paired, seeds


def test_the_per_episode_preset_reproduces_the_pinned_intervals(pinned_data):
    episodes, paired, _ = pinned_data
    r = mean_ci(episodes)
    assert (r["low"], r["high"], r["method"]) == (0.019140529571442504, 0.022292673728993437, "BCa")
    d = paired_difference(paired, episodes)
    assert (d["mean"], d["low"], d["high"], d["p"]) == (-0.0011280636993063684, -0.001398692943088646, -0.000882349219037637, 5.519629380475168e-15)
    c = relative_change(paired[:50], episodes[:50], seed=3)
    assert (c["change"], c["low"], c["high"]) == (-0.09208084929636728, -0.11700830056350678, -0.06531287005627456)
    const = mean_ci(np.full(50, 0.3))  # BCa undefined: the percentile fallback
    assert (const["low"], const["high"], const["method"]) == (0.30000000000000004, 0.30000000000000004, "percentile")


def test_the_across_seeds_preset_reproduces_the_pinned_intervals(pinned_data):
    from morphenv.confidence import iqm_ci, probability_of_improvement

    seeds = pinned_data[2]
    assert iqm_ci(seeds[5]) == {"iqm": 1.0327971192308993, "low": 0.7809522145268798, "high": 1.257697347489649, "n": 5}
    assert iqm_ci(seeds[10]) == {"iqm": 1.0356239733185701, "low": 0.8932538937649398, "high": 1.1576904487512916, "n": 10}
    assert iqm_ci(seeds[2]) == {"iqm": 1.1030651363385418, "low": 1.0795094553412605, "high": 1.126620817335823, "n": 2}
    assert probability_of_improvement(seeds[10]) == {"p": 0.5, "low": 0.2, "high": 0.8, "n": 10}
    assert iqm_ci([1.0] * 4 + [0.9, 0.9, 1.1, 1.1, 0.95, 1.0]) == {"iqm": 0.9916666666666667, "low": 0.9500000000000001, "high": 1.0499999999999998, "n": 10}
    assert iqm_ci([0.9, 1.1, math.inf, 0.95, 1.0]) == {"iqm": 1.0166666666666666, "low": 0.9166666666666666, "high": math.inf, "n": 5}
    # between two infinite resampled IQMs the bound is inf (scipy's own quantile would give a
    # float an ulp below the largest: the preset's bounds are numpy.percentile's)
    assert iqm_ci([0.9, math.inf, 0.95, 1.0, math.inf], n_resamples=500)["high"] == math.inf
    assert iqm_ci([math.inf] * 3) == {"iqm": math.inf, "low": math.inf, "high": math.inf, "n": 3}
    nan = iqm_ci([0.9, math.nan, 1.0])
    assert nan["low"] is None and nan["high"] is None


def test_benchmark_reexports_the_across_seed_statistics():
    from morphenv import benchmark, confidence

    assert benchmark.iqm is confidence.iqm and benchmark.iqm_ci is confidence.iqm_ci
    assert benchmark.probability_of_improvement is confidence.probability_of_improvement
    assert benchmark.N_RESAMPLES == confidence.ACROSS_SEEDS.n_resamples == 50_000
    assert confidence.N_RESAMPLES == confidence.PER_EPISODE.n_resamples == 10_000


def test_bootstrap_ci_by_preset_name_and_a_clear_refusal(pinned_data):
    from morphenv.confidence import ACROSS_SEEDS, BOOTSTRAP_PRESETS, PER_EPISODE, bootstrap_ci

    episodes = pinned_data[0]
    assert BOOTSTRAP_PRESETS == {"per-episode": PER_EPISODE, "across-seeds": ACROSS_SEEDS}
    mean = lambda x, axis=-1: np.mean(x, axis=axis)  # noqa: E731
    by_name = bootstrap_ci(episodes, mean, preset="per-episode")
    assert by_name == (0.019140529571442504, 0.022292673728993437, "BCa")
    assert bootstrap_ci(episodes[:1], mean) == (None, None, None)
    with pytest.raises(ParameterError, match="preset") as e:
        bootstrap_ci(episodes, mean, preset="bca")
    assert e.value.name == "preset" and "'across-seeds'" in e.value.valid


def test_clopper_pearson_is_the_one_exact_interval():
    from morphenv.confidence import clopper_pearson, success_lower_bound

    assert failure_rate(3, 300) == {"failures": 3, "n": 300, "rate": 0.01, "low": 0.0020670072350923137, "high": 0.028944511255692713}
    assert clopper_pearson(3, 300) == (0.0020670072350923137, 0.028944511255692713)
    assert success_lower_bound(290, 300) == 0.9441152594849749 == clopper_pearson(290, 300, alternative="greater")[0]
    with pytest.raises(ParameterError, match="alternative"):
        clopper_pearson(1, 2, alternative="both")
