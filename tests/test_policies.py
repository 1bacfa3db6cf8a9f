"""morphenv.policies: one resolver for every policy slot, one batched rollout (``fly``)."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import morphenv
from morphenv import policies, suites
from morphenv.baselines import MmfacPolicy
from morphenv.cli import main
from morphenv.errors import ParameterError
from morphenv.policies import Policy, fly, flying, resolve, resolve_baseline

pytest.importorskip("scipy")

PACKAGE = Path(morphenv.__file__).parent
FAST = {"n_resamples": 200}


class _Inner:
    """MMFAC behind an object of a kind of its own: it flies its env, like any model."""

    def __init__(self) -> None:
        self.inner = MmfacPolicy()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.inner.predict(obs, state, episode_start, deterministic)


@pytest.fixture
def dummy(monkeypatch, tmp_path):
    """A new kind of policy (``*.dummy`` files) registered for the test only; returns its spec and the loads."""
    monkeypatch.setattr(policies, "REGISTRY", dict(policies.REGISTRY))
    calls = []

    def load(spec, *, env_id, device):
        calls.append(str(spec))
        return Policy(_Inner(), "morphenv/Torque-v2", "dummy", source=str(spec), algo="dummy")

    policies.register_loader("dummy", lambda s: isinstance(s, (str, Path)) and str(s).endswith(".dummy"), load, description="a .dummy file")
    spec = tmp_path / "my.dummy"
    spec.write_text("{}")
    return str(spec), calls


def test_every_policy_slot_flies_a_registered_kind_unchanged(dummy, tmp_path, capsys):
    from morphenv.robustness import robustness
    from morphenv.rollout import evaluate
    from morphenv.scoring import score_suites

    spec, calls = dummy
    scored = score_suites(spec, ["paper"], baselines=("mmfac",), **FAST)
    assert scored["flown"] == "env" and scored["policy"] == "dummy"
    assert evaluate(spec, episodes=1, baselines=())["policy"] == "dummy"
    study = robustness([spec], runs=2, out=tmp_path / "rob", overrides={"steps": 200}, progress=False)
    assert set(study["policies"]) == {spec}
    assert main(["score", "--policy", spec, "--suite", "paper", "--baselines", "mmfac", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["policy"] == "dummy"
    assert main(["score", "--policy", spec, "--episodes", "1", "--baselines", "mmfac", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["policy"] == "dummy"
    argv = ["robustness", "--policy", spec, "--runs", "2", "--steps", "200", "--out", str(tmp_path / "rob-cli"), "--no-progress", "--json"]
    assert main(argv) == 0
    assert spec in json.loads(capsys.readouterr().out)["policies"]
    assert calls == [spec] * 6
    # every help text of a policy slot names it
    for command in ("score", "robustness"):
        assert main([command, "--help"]) == 0
        assert "a .dummy file" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("spec", ["mmfac", "MMFAC", "pd_mfac", "paper", "tuned-mmfac-v0"])
def test_controller_specs_mean_the_same_in_every_slot(spec, tmp_path):
    from morphenv.robustness import resolve_policy

    policy = resolve(spec)
    assert policy.kind == "controller" and policy.env_id == "morphenv/Torque-v2"
    studied = resolve_policy(spec)
    assert studied.controller == policy.controller
    assert (studied.gains is None) == (policy.loader == "baseline")
    baseline = resolve_baseline(spec)
    assert (baseline.controller, baseline.gains.table()) == (policy.controller, policy.gains.table())


def test_a_constant_action_file_is_a_policy_in_robustness_too(tmp_path):
    from morphenv.robustness import resolve_policy

    path = tmp_path / "const.json"
    path.write_text(json.dumps({"constant_action": [0.0] * 15, "env_id": "morphenv/GainTuning-v2", "env_kwargs": {"gains": "tuned-mmfac-v0"}}))
    studied = resolve_policy(str(path))
    assert studied.controller == "env" and studied.model.env_id == "morphenv/GainTuning-v2"
    assert studied.env_kwargs == {"gains": "tuned-mmfac-v0"}


def test_baseline_slots_take_controllers_and_refuse_a_model_with_one_error(dummy, capsys):
    from morphenv.rollout import evaluate
    from morphenv.scoring import score_suites

    spec, _ = dummy
    assert evaluate("mmfac", episodes=0, baselines=["tuned-mmfac-v0"])["labels"]["tuned-mmfac-v0"] == "MMFAC (tuned-mmfac-v0 gains)"
    for call in (lambda: score_suites("mmfac", ["paper"], baselines=[spec], **FAST), lambda: evaluate("mmfac", episodes=0, baselines=[spec])):
        with pytest.raises(ParameterError, match="is a model .*not a controller: valid baselines are mmfac, pd-mfac") as refused:
            call()
        assert refused.value.name == "baselines"
    assert main(["score", "--policy", "mmfac", "--suite", "paper", "--baselines", spec]) == 2
    assert "not a controller" in capsys.readouterr().err


def test_a_bad_spec_is_one_error_naming_what_a_policy_is(tmp_path):
    from morphenv.robustness import resolve_policy
    from morphenv.scoring import score_suites

    with pytest.raises(ParameterError, match="cannot load policy 'nope'") as refused:
        resolve("nope")
    assert refused.value.name == "policy" and "mmfac or pd-mfac" in refused.value.valid and "a gains file" in refused.value.valid
    with pytest.raises(ParameterError, match="cannot load policy 'nope': a policy is") as scored:
        score_suites("nope", ["paper"])
    assert scored.value.name == "policy"
    with pytest.raises(ParameterError, match="policy 'nope': cannot load policy 'nope'") as studied:
        resolve_policy("nope")
    assert studied.value.name == "policy"


class _Counting:
    """A recurrent policy: its state counts the steps of each row's episode (SB3's convention:
    reset where ``episode_start``); checks that it gets back the state it returned."""

    env_id = "morphenv/Torque-v2"

    def __init__(self) -> None:
        self.last = None
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        assert state is self.last  # threaded from the previous step
        counts = np.zeros(len(obs), dtype=np.int64) if state is None else state
        counts = np.where(episode_start, 0, counts) + 1
        self.last = counts
        self.calls += 1
        return np.zeros((len(obs), 3), dtype=np.float32), counts


def test_fly_threads_a_recurrent_state_and_resets_it_at_episode_starts():
    policy = _Counting()
    short, long = fly(policy, [({"max_episode_steps": 5}, [1, 2]), ({"max_episode_steps": 8}, [3])])
    assert [r["length"] for r in short] == [5, 5] and [r["length"] for r in long] == [8]
    assert policy.calls == 8
    # the short episodes ended at step 5: their rows started afresh at step 6 (counted 6, 7, 8 as 1, 2, 3)
    np.testing.assert_array_equal(policy.last, [3, 3, 8])


class _FakeBatch:
    """An env of another observation shape (5) and action shape (2): ``fly`` takes both from it."""

    obs_dim, act_dim = 5, 2

    def __init__(self, n: int) -> None:
        self.n, self.t = n, 0

    def reset_each(self, seeds):
        return np.tile(np.arange(5, dtype=np.float32), (self.n, 1))

    def step(self, actions):
        assert actions.shape == (self.n, 2)
        self.t += 1
        end = np.full(self.n, self.t == 3)
        return np.ones((self.n, 5), dtype=np.float32), np.ones(self.n), np.zeros(self.n, dtype=bool), end

    def episode_indices(self):
        return np.zeros((self.n, 3))

    def episode_returns(self):
        return np.full(self.n, 3.0)

    def terminations(self):
        return ["none"] * self.n


def test_fly_takes_the_observation_and_action_shapes_from_the_env(monkeypatch):
    monkeypatch.setattr(flying, "make_batch", lambda env_id, kwargs, n, threads=0: _FakeBatch(n))
    seen = []

    class Shaped:
        env_id = "morphenv/Torque-v2"

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            seen.append(obs.shape)
            return np.zeros((len(obs), 2)), None

    (records,) = fly(Shaped(), [({}, [0, 1, 2, 3])])
    assert seen == [(4, 5)] * 3 and [r["length"] for r in records] == [3] * 4 and records[0]["return"] == 3.0


def test_episodes_is_the_first_n_of_test_v0_through_the_suite_path(capsys):
    from morphenv.scoring import score_suites

    assert main(["score", "--policy", "mmfac", "--episodes", "3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [s["name"] for s in data["suites"]] == ["paper", "test-v0[:3]"]
    expected = score_suites("mmfac", ["paper", suites.get("test-v0").head(3)])
    assert data["suites"][1]["scores"]["mmfac"]["records"] == expected["suites"][1]["scores"]["mmfac"]["records"]
    assert [r["seed"] for r in data["suites"][1]["scores"]["policy"]["records"]] == [2_000_000_000 + i for i in range(3)]


@pytest.mark.parametrize("seed", ["10000", "0", "2999999999"])
def test_a_seed_outside_the_test_range_is_refused_with_the_range(seed, capsys):
    assert main(["score", "--policy", "mmfac", "--episodes", "2", "--seed", seed]) == 2
    err = capsys.readouterr().err
    assert f"seed = {seed} is outside the held-out test seeds" in err and "[2000000000, 2999999998]" in err


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_layers_the_resolver_imports_no_evaluator_and_no_module_imports_it_back_in_a_circle():
    upper = ("morphenv.scoring", "morphenv.cli", "morphenv.robustness", "morphenv.rollout", "morphenv.benchmark", "morphenv.constant_action")
    for path in (PACKAGE / "policies").glob("*.py"):
        bad = sorted(m for m in _imports(path) if m.startswith(upper))
        assert not bad, (path.name, bad)
    # the modules the loaders build on do not import the policies back
    for name in ("rllib.py", "baselines.py", "envs.py", "gains.py"):
        assert not any(m.startswith("morphenv.policies") for m in _imports(PACKAGE / name)), name
    code = "import sys, morphenv.policies; print(sorted(m for m in sys.modules if m.startswith('morphenv.')))"
    loaded = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.replace("'", '"'))
    assert not [m for m in loaded if m.startswith(upper) or m in ("morphenv.rllib", "morphenv.policies.sb3", "morphenv.policies.rllib")]


def test_no_module_imports_a_private_name_of_another():
    moved = {"_ControllerPolicy", "_baseline", "_seed_score"}
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert not moved & {a.name for a in node.names}, (path, node.module)
