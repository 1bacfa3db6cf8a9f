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


def run(mode, autoreset):
    kwargs = {"episode_steps": 300, "scenario": "paper"}
    if mode == "sync":
        env = gym.make_vec("morphenv/Torque-v2", num_envs=N, vectorization_mode="sync", vector_kwargs={"autoreset_mode": autoreset}, **kwargs)
    else:
        env = gym.make_vec("morphenv/Torque-v2", num_envs=N, vectorization_mode="vector_entry_point", autoreset_mode=autoreset, **kwargs)
    out = [env.reset(seed=11)]
    for t in range(STEPS):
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
