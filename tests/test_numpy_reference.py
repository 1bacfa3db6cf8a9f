"""Alignment with a second, independent implementation (tests/numpy_reference.py, pure NumPy),
in the style of envpool's alignment tests: same inputs, same trajectory."""

import numpy as np
import pytest

import morphenv
from morphenv import _core


def scaled_error(ours, theirs):
    """Max |ours - theirs| per column relative to that column's largest magnitude."""
    scale = np.maximum(np.max(np.abs(theirs), axis=0), 1e-300)
    return np.max(np.abs(ours - theirs), axis=0) / scale


@pytest.mark.parametrize("case", [1, 2])
@pytest.mark.parametrize("substeps", [1, 4])
def test_open_loop_plant_follows_numpy_reference_over_1s(ref, case, substeps):
    rng = np.random.default_rng(case * 10 + substeps)
    deflections = rng.uniform(-0.05, 0.05, size=(100, 3))
    ours = _core.integrate_open_loop(case, deflections, substeps)
    theirs = ref.integrate_open_loop(deflections, case=case, substeps=substeps)
    assert ours.shape == theirs.shape == (101, 12)
    err = scaled_error(ours, theirs)
    assert np.all(err <= 1e-9), dict(zip(morphenv.STATE_NAMES, err, strict=True))


@pytest.mark.parametrize("case", [1, 2])
def test_closed_loop_mmfac_matches_numpy_reference(ref, case):
    theirs = ref.simulate_paper(case=case, controller="mmfac", substeps=morphenv.DEFAULT_SUBSTEPS)
    ours = morphenv.simulate(case=case, controller="mmfac")
    for name in ("ase", "atae", "tec"):
        assert ours.indices[name] == pytest.approx(theirs["indices"][name], rel=1e-9), name
    names = [n for n in morphenv.COLUMNS if n in theirs["columns"]]
    assert len(names) == len(morphenv.COLUMNS)
    err = scaled_error(np.stack([ours[n] for n in names], 1), np.stack([theirs["columns"][n] for n in names], 1))
    assert np.all(err <= 1e-8), {n: e for n, e in zip(names, err, strict=True) if e > 1e-8}


@pytest.mark.parametrize("case", [1, 2])
def test_closed_loop_pd_mfac_matches_numpy_reference_to_its_conditioning(ref, case):
    # PD-MFAC on this plant is sensitive at the roundoff level (a 1e-15 change of the initial
    # state moves its ATAE by ~1e-3; see rust/morphenv-core/tests/substeps.rs), so two correct
    # implementations agree closely early on and only statistically over the whole run.
    theirs = ref.simulate_paper(case=case, controller="pd-mfac", substeps=morphenv.DEFAULT_SUBSTEPS)
    ours = morphenv.simulate(case=case, controller="pd-mfac")
    for name in ("ase", "atae", "tec"):
        assert ours.indices[name] == pytest.approx(theirs["indices"][name], rel=1e-2), name
    early = slice(0, 200)
    for n in ("phi", "psi", "gamma", "delta_x", "delta_y", "delta_z"):
        np.testing.assert_allclose(ours[n][early], theirs["columns"][n][early], rtol=1e-6, atol=1e-9, err_msg=n)


def test_open_loop_rejects_bad_shapes_and_nan():
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        _core.integrate_open_loop(1, np.zeros((5, 2)))
    bad = np.zeros((5, 3))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"deflections\[2\]\[1\]"):
        _core.integrate_open_loop(1, bad)
