"""``render_mode="rgb_array"`` frames: valid images that follow the episode (speed: benchmarks/bench_render.py)."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

import morphenv  # noqa: F401 (registers the ids)
from morphenv.envs import ENV_IDS
from morphenv.errors import ParameterError
from morphenv.rendering import RenderHistory, render_history

TORQUE_ID = next(env_id for env_id, kind in ENV_IDS.items() if kind == "torque")


def _assert_frame(frame: np.ndarray) -> None:
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.shape == (480, 640, 3)
    assert frame.flags.c_contiguous  # video writers take it as is
    assert frame.min() < 100 and frame.max() == 255 and frame.std() > 0


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_frame_is_an_image_that_follows_the_episode(env_id):
    env = gym.make(env_id, render_mode="rgb_array", episode_steps=400)
    env.reset(seed=3)
    first = env.render()
    _assert_frame(first)
    rng = np.random.default_rng(0)
    frames = []
    for _ in range(3):
        for _ in range(20):
            _, _, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape).astype(np.float32))
            assert not (terminated or truncated)
        frames.append(env.render())
    for frame in frames:
        _assert_frame(frame)
    for a, b in zip([first, *frames], frames, strict=False):
        assert np.any(a != b)
    # Drawn series: the attitude (first colour) and the dashed black reference.
    assert np.all(frames[-1] == (31, 119, 180), axis=-1).sum() > 100
    assert np.all(frames[-1] == (0, 0, 0), axis=-1).sum() > 100
    # A new episode starts a new history: its first frame is the same seed's first frame again.
    env.reset(seed=3)
    assert np.array_equal(env.render(), first)


def test_a_copied_env_renders_the_same_frame():
    env = gym.make(TORQUE_ID, render_mode="rgb_array")
    env.reset(seed=1)
    for _ in range(50):
        env.step(np.full(3, 0.1, dtype=np.float32))
    copy = pickle.loads(pickle.dumps(env.unwrapped))
    # Below the title only: a pickled env loses the spec that gym.make set, so its title is its class.
    assert np.array_equal(copy.render()[20:], env.unwrapped.render()[20:])


def test_history_grows_past_its_capacity_and_matches_a_list_of_snapshots():
    env = gym.make(TORQUE_ID, render_mode="rgb_array")
    env.reset(seed=2)
    snapshots = [env.unwrapped._core.snapshot()]
    for _ in range(1500):
        env.step(np.zeros(3, dtype=np.float32))
        snapshots.append(env.unwrapped._core.snapshot())
    history = env.unwrapped._history
    assert isinstance(history, RenderHistory) and len(history) == len(snapshots) == 1501
    assert np.array_equal(history.t, [s["t"] for s in snapshots])
    assert np.array_equal(history.deflection, [s["deflection"] for s in snapshots])
    assert np.array_equal(render_history(snapshots, title="x"), render_history(history, title="x"))


def test_degenerate_histories_still_give_images():
    flat = {"t": 0.0, "attitude": (0.0, 0.0, 0.0), "reference": (0.0, 0.0, 0.0), "deflection": (0.0, 0.0, 0.0)}
    for history in ([], [flat], [flat, {**flat, "t": 0.01}], [flat, {**flat, "t": 0.01, "attitude": (np.inf, np.nan, 1e9)}]):
        frame = render_history(history)
        assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8 and frame.std() > 0
    assert render_history([flat], size=(320, 200)).shape == (200, 320, 3)
    with pytest.raises(ParameterError, match="size"):
        render_history([flat], size=(100, 100))
