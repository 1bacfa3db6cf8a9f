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
