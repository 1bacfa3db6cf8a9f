"""morphenv.backends.resolve_backend: the one resolver of how a user names where episodes run."""

from __future__ import annotations

import importlib.util

import pytest

from morphenv.backends import BACKEND_NAMES, resolve_backend
from morphenv.errors import ParameterError
from morphenv.evaluation import LocalBackend


def test_local_is_the_evaluators_own_backend():
    assert resolve_backend() is None and resolve_backend("local") is None
    with pytest.raises(ParameterError, match="address: only with backend 'ray'") as e:
        resolve_backend("local", "10.0.0.5:6379")
    assert e.value.name == "address"


def test_a_backend_object_is_itself():
    local = LocalBackend(1)
    assert resolve_backend(local) is local and resolve_backend(local, needs="run_many") is local

    class OnlyRun:
        def run(self, *a):
            pass

    with pytest.raises(ParameterError, match="an object with run_many") as e:
        resolve_backend(OnlyRun(), needs="run_many")
    assert e.value.name == "backend" and e.value.valid == ", ".join(BACKEND_NAMES)


def test_an_unknown_name_is_refused_naming_the_choices():
    with pytest.raises(ParameterError, match="unknown backend 'dask': valid backends are 'local', 'ray'"):
        resolve_backend("dask")


@pytest.mark.skipif(importlib.util.find_spec("ray") is not None, reason="ray is installed")
def test_ray_without_ray_is_a_clear_error():
    with pytest.raises(ParameterError, match="backend 'ray' unavailable"):
        resolve_backend("ray")


def test_robustness_and_tune_resolve_backends_here(tmp_path):
    from morphenv.robustness.study import make_backend
    from morphenv.tuning.run import tune

    local = LocalBackend(1)
    assert make_backend(None) is None and make_backend(local) is local
    with pytest.raises(ParameterError, match="unknown backend 'dask'"):
        make_backend("dask")
    with pytest.raises(ParameterError, match="unknown backend 'dask'"):
        tune("mmfac", budget=64, scenarios=4, out=tmp_path / "t", backend="dask")
    assert not (tmp_path / "t").exists()  # refused before anything is written
