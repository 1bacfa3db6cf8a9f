"""Alignment of the native vector env with Gymnasium's SyncVectorEnv over the single envs, in the
style of envpool's alignment tests: the same seeds and actions give the same observations,
rewards, flags and infos (keys, masks and values), through terminations, truncations and
autoresets, in both autoreset modes.

Regression: the native env reported ``termination`` only at episode ends and no
``episode_seed`` after an autoreset, while the single env reports ``termination`` on every step.
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import morphenv  # noqa: F401

N = 4
STEPS = 320


def actions(t):
    """Sub-env 3 pushes full yaw torque, which diverges through the rudder loop (sideslip, ~230
    steps) so terminations happen beside the truncations of episode_steps."""
    a = np.zeros((N, 3))
    a[:, 0] = 0.2 * np.sin(0.1 * t + np.arange(N))
    a[3, 1] = 1.0
    return a


def together(t):
    """No divergence: every sub-env is truncated at the same step, so on the next every one
    resets and none reports a step's info (no ``termination`` key at all)."""
    return np.zeros((N, 3))


def run(mode, autoreset, actions=actions, steps=STEPS, num_envs=N, **kwargs):
    kwargs = {"episode_steps": 300, "scenario": "paper", **kwargs}
    if mode == "sync":
        env = gym.make_vec("morphenv/Torque-v2", num_envs=num_envs, vectorization_mode="sync", vector_kwargs={"autoreset_mode": autoreset}, **kwargs)
    else:
        env = gym.make_vec("morphenv/Torque-v2", num_envs=num_envs, vectorization_mode="vector_entry_point", autoreset_mode=autoreset, **kwargs)
    out = [env.reset(seed=11)]
    for t in range(steps):
        out.append(env.step(actions(t)))
    return out


def assert_info_equal(a, b, where):
    assert sorted(a) == sorted(b), f"{where}: keys {sorted(a)} vs {sorted(b)}"
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, dict):
            assert_info_equal(x, y, f"{where}.{key}")
        elif key.startswith("_") or np.asarray(x).dtype != object:
            np.testing.assert_array_equal(x, y, err_msg=f"{where}.{key}")
            assert np.asarray(x).dtype == np.asarray(y).dtype, f"{where}.{key}: {np.asarray(x).dtype} vs {np.asarray(y).dtype}"
        else:
            for i, (u, v) in enumerate(zip(x, y, strict=True)):
                if isinstance(u, np.ndarray):
                    np.testing.assert_array_equal(u, v, err_msg=f"{where}.{key}[{i}]")
                else:
                    assert u == v, f"{where}.{key}[{i}]: {u!r} vs {v!r}"


def assert_runs_equal(sync, native):
    for t, (a, b) in enumerate(zip(sync, native, strict=True)):
        *arrays_a, info_a = a
        *arrays_b, info_b = b
        for k, (x, y) in enumerate(zip(arrays_a, arrays_b, strict=True)):
            np.testing.assert_array_equal(x, y, err_msg=f"step {t} item {k}")
        assert_info_equal(info_a, info_b, f"step {t}")


@pytest.mark.parametrize("autoreset", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_every_sub_env_ending_at_once_matches_sync_vector_env(autoreset):
    sync, native = (run(mode, autoreset, actions=together, episode_steps=40) for mode in ("sync", "native"))
    assert_runs_equal(sync, native)
    if autoreset == AutoresetMode.NEXT_STEP:
        assert "termination" not in native[41][-1] and native[41][-1]["_episode_seed"].all(), "the step after must reset them all"


@pytest.mark.parametrize("autoreset", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_early_terminations_on_random_scenarios_match_sync_vector_env(autoreset):
    """Full torque (a random sign per sub-env and channel) diverges in about 80 steps, the
    sub-envs a step or two apart: some end on the very step others reset, the case the native
    env builds its info for directly."""
    signs = np.sign(np.random.default_rng(3).uniform(-1, 1, (16, 3)))
    sync, native = (run(mode, autoreset, actions=lambda t: signs, steps=250, num_envs=16, scenario="random", episode_steps=3600) for mode in ("sync", "native"))
    assert_runs_equal(sync, native)
    ends = [np.asarray(r[2]) | np.asarray(r[3]) for r in native[1:]]
    assert sum(bool(e.any() and p.any()) for p, e in zip(ends, ends[1:], strict=False)) >= 2, "some must end where others reset"


@pytest.mark.parametrize("autoreset", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_native_vector_env_matches_sync_vector_env(autoreset):
    sync, native = run("sync", autoreset), run("native", autoreset)
    saw = {"terminated": False, "truncated": False}
    for t, (a, b) in enumerate(zip(sync, native, strict=True)):
        *arrays_a, info_a = a
        *arrays_b, info_b = b
        for k, (x, y) in enumerate(zip(arrays_a, arrays_b, strict=True)):
            np.testing.assert_array_equal(x, y, err_msg=f"step {t} item {k}")
        assert_info_equal(info_a, info_b, f"step {t}")
        if len(arrays_a) == 4:
            saw["terminated"] |= bool(arrays_a[2].any())
            saw["truncated"] |= bool(arrays_a[3].any())
    assert saw == {"terminated": True, "truncated": True}, "the run must cover both ends"
