"""Standard clients out of the box: CleanRL's Gymnasium 1.x wrapper chain (episode statistics,
action clipping, observation and reward normalisation) over every way of vectorising the three
envs, in both autoreset modes, and ``RecordVideo``.

Episode statistics are checked against the raw stream the wrappers saw (recorded under them) and
against a single env replayed with the same seed and actions; the reward normalisation only for a
finite running variance within what a bounded per-step reward allows (its numbers are not pinned).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv, VectorWrapper

import morphenv  # noqa: F401 (registers the ids)
from morphenv.envs import ENV_IDS

IDS = sorted(ENV_IDS)
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP]
VECTORIZATIONS = ["sync", "vector_entry_point"]
NUM_ENVS = 3
EPISODE_STEPS = 12
STEPS = 4 * EPISODE_STEPS + 5  # several autoresets, and a partial episode at the end
SEED = 7
GAMMA = 0.99
#: |reward| of one env step is at most this (per control step in [0, 1], a crash step -1), so a
#: discounted return is at most REWARD_BOUND / (1 - GAMMA) in size.
REWARD_BOUND = 1.0


class _RawStream(VectorWrapper):
    """Records what the env itself returns (and the actions it is given), under the wrappers."""

    def __init__(self, env: VectorEnv) -> None:
        super().__init__(env)
        self.actions: list[np.ndarray] = []
        self.rewards: list[np.ndarray] = []
        self.dones: list[np.ndarray] = []

    def step(self, actions: Any) -> Any:
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        self.actions.append(np.array(actions, dtype=np.float64))
        self.rewards.append(np.array(rewards, dtype=np.float64))
        self.dones.append(np.logical_or(terminated, truncated))
        return obs, rewards, terminated, truncated, info


class _RawSingle(gym.Wrapper):
    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.rewards: list[float] = []
        self.dones: list[bool] = []

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.rewards.append(float(reward))
        self.dones.append(bool(terminated or truncated))
        return obs, reward, terminated, truncated, info


def _make_vector(env_id: str, vectorization: str, mode: AutoresetMode) -> VectorEnv:
    if vectorization == "sync":
        return gym.make_vec(env_id, num_envs=NUM_ENVS, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, episode_steps=EPISODE_STEPS)
    # A vector entry point gets its kwargs, not vector_kwargs.
    return gym.make_vec(env_id, num_envs=NUM_ENVS, vectorization_mode="vector_entry_point", autoreset_mode=mode, episode_steps=EPISODE_STEPS)


def _cleanrl_vector_chain(venv: VectorEnv, mode: AutoresetMode) -> VectorEnv:
    """CleanRL's ppo_continuous_action.py chain on a vector env (Gymnasium 1.x vector wrappers)."""
    venv = gym.wrappers.vector.RecordEpisodeStatistics(venv)
    venv = gym.wrappers.vector.ClipAction(venv)
    if mode == AutoresetMode.NEXT_STEP:  # Gymnasium refuses it under SAME_STEP (pinned below)
        venv = gym.wrappers.vector.NormalizeObservation(venv)
        venv = gym.wrappers.vector.TransformObservation(venv, lambda obs: np.clip(obs, -10, 10))
    venv = gym.wrappers.vector.NormalizeReward(venv, gamma=GAMMA)
    return gym.wrappers.vector.TransformReward(venv, lambda reward: np.clip(reward, -10, 10))


def _expected_episodes(rewards: list[float], dones: list[bool], skips_reset_step: bool) -> list[tuple[int, float, int]]:
    """(step, return, length) of each episode that ended, from one sub-env's raw stream; under
    NEXT_STEP the step after a done is the reset and must report reward 0, not done."""
    episodes, total, length, resetting = [], 0.0, 0, False
    for step, (reward, done) in enumerate(zip(rewards, dones, strict=True)):
        if resetting:
            assert reward == 0.0 and not done, f"the autoreset step {step} reported reward {reward}, done {done}"
            resetting = False
            continue
        total, length = total + reward, length + 1
        if done:
            episodes.append((step, total, length))
            total, length, resetting = 0.0, 0, skips_reset_step
    return episodes


def _check_episodes(recorded: list[tuple[int, float, int]], expected: list[tuple[int, float, int]], same_steps: bool = True) -> None:
    """Statistics recorded against expected, (step, return, length) each; ``same_steps=False``
    where the two count steps differently."""
    assert len(expected) >= 3, "the run should end several episodes"
    assert [n for _, _, n in recorded] == [n for _, _, n in expected]
    if same_steps:
        assert [s for s, _, _ in recorded] == [s for s, _, _ in expected]
    for (_, got, _), (_, want, _) in zip(recorded, expected, strict=True):
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert all(1 <= n <= EPISODE_STEPS for _, _, n in expected)


def _check_return_variance(var: Any) -> None:
    var = float(np.asarray(var))
    assert math.isfinite(var) and 0.0 < var <= (REWARD_BOUND / (1.0 - GAMMA)) ** 2


def _random_actions(space: gym.spaces.Box, steps: int) -> np.ndarray:
    # Half again beyond the bounds, so that ClipAction has something to clip.
    rng = np.random.default_rng(SEED)
    return rng.uniform(-1.5, 1.5, size=(steps, *space.shape)).astype(space.dtype)


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
@pytest.mark.parametrize("vectorization", VECTORIZATIONS)
@pytest.mark.parametrize("env_id", IDS)
def test_cleanrl_vector_chain(env_id, vectorization, mode):
    raw = _RawStream(_make_vector(env_id, vectorization, mode))
    assert raw.metadata["autoreset_mode"] == mode
    envs = _cleanrl_vector_chain(raw, mode)
    obs, _ = envs.reset(seed=SEED)
    assert np.all(np.isfinite(obs))
    recorded: list[list[tuple[int, float, int]]] = [[] for _ in range(NUM_ENVS)]
    for step, actions in enumerate(_random_actions(envs.action_space, STEPS)):
        obs, rewards, terminated, truncated, info = envs.step(actions)
        assert obs.shape == (NUM_ENVS, *envs.single_observation_space.shape)
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards)) and rewards.shape == (NUM_ENVS,)
        done = terminated | truncated
        assert ("episode" in info) == bool(done.any())
        if done.any():
            assert np.array_equal(info["_episode"], done)
            for i in np.flatnonzero(done):
                recorded[i].append((step, float(info["episode"]["r"][i]), int(info["episode"]["l"][i])))
    assert np.all(np.abs(np.stack(raw.actions)) <= 1.0)  # ClipAction clipped
    rewards, dones = np.stack(raw.rewards), np.stack(raw.dones)
    for i in range(NUM_ENVS):
        _check_episodes(recorded[i], _expected_episodes(list(rewards[:, i]), list(dones[:, i]), mode == AutoresetMode.NEXT_STEP))
    _check_return_variance(_find(envs, gym.wrappers.vector.NormalizeReward).return_rms.var)
    if mode == AutoresetMode.NEXT_STEP:
        assert np.all(np.isfinite(_find(envs, gym.wrappers.vector.NormalizeObservation).obs_rms.var))

    # Sub-env 1 replayed alone, seeded SEED + 1, gives its first episode's statistics.
    single = gym.make(env_id, episode_steps=EPISODE_STEPS)
    single.reset(seed=SEED + 1)
    first_step, first_return, first_length = recorded[1][0]
    total = sum(single.step(raw.actions[k][1])[1] for k in range(first_step + 1))
    assert total == pytest.approx(first_return, rel=1e-12, abs=1e-12) and first_length == first_step + 1
    envs.close()


@pytest.mark.parametrize("vectorization", VECTORIZATIONS)
def test_vector_normalize_observation_refuses_same_step(vectorization):
    # Gymnasium's own rule (final_obs would go unnormalised), for every vector env alike: under
    # SAME_STEP use the single-env wrappers inside SyncVectorEnv instead.
    envs = _make_vector(IDS[0], vectorization, AutoresetMode.SAME_STEP)
    with pytest.raises(ValueError, match="autoreset_mode"):
        gym.wrappers.vector.NormalizeObservation(envs)
    envs.close()


def _cleanrl_single_chain(env_id: str, raws: list[_RawSingle], normalizers: list[Any]) -> Callable[[], gym.Env]:
    """CleanRL's make_env thunk (single-env wrappers), recording under them."""

    def thunk() -> gym.Env:
        env = _RawSingle(gym.make(env_id, episode_steps=EPISODE_STEPS))
        raws.append(env)
        env = gym.wrappers.RecordEpisodeStatistics(env)
        env = gym.wrappers.ClipAction(env)
        env = gym.wrappers.NormalizeObservation(env)
        env = gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10), env.observation_space)
        env = gym.wrappers.NormalizeReward(env, gamma=GAMMA)
        normalizers.append(env)
        return gym.wrappers.TransformReward(env, lambda reward: np.clip(reward, -10, 10))

    return thunk


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
@pytest.mark.parametrize("env_id", IDS)
def test_cleanrl_single_env_chain_in_sync_vector_env(env_id, mode):
    raws: list[_RawSingle] = []
    normalizers: list[Any] = []
    envs = SyncVectorEnv([_cleanrl_single_chain(env_id, raws, normalizers) for _ in range(NUM_ENVS)], autoreset_mode=mode)
    obs, _ = envs.reset(seed=SEED)
    assert np.all(np.isfinite(obs))
    recorded: list[list[tuple[int, float, int]]] = [[] for _ in range(NUM_ENVS)]
    for step, actions in enumerate(_random_actions(envs.action_space, STEPS)):
        obs, rewards, terminated, truncated, info = envs.step(actions)
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards))
        done = terminated | truncated
        # Under SAME_STEP the ended episodes' infos, statistics included, are in final_info.
        ended = info.get("final_info", {}) if mode == AutoresetMode.SAME_STEP else info
        assert ("episode" in ended) == bool(done.any())
        if done.any():
            assert np.array_equal(ended["_episode"], done)
            for i in np.flatnonzero(done):
                recorded[i].append((step, float(ended["episode"]["r"][i]), int(ended["episode"]["l"][i])))
    for i in range(NUM_ENVS):
        # Single-env wrappers see no autoreset step (SyncVectorEnv resets them itself), so their
        # steps and the vector env's differ in number under NEXT_STEP.
        _check_episodes(recorded[i], _expected_episodes(raws[i].rewards, raws[i].dones, skips_reset_step=False), same_steps=mode == AutoresetMode.SAME_STEP)
        _check_return_variance(normalizers[i].return_rms.var)
    envs.close()


def _find(env: Any, kind: type) -> Any:
    while not isinstance(env, kind):
        env = env.env
    return env


def test_record_video_writes_an_mp4(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make(IDS[0], render_mode="rgb_array", episode_steps=30)
    env = gym.wrappers.RecordVideo(env, video_folder=str(tmp_path / "videos"), episode_trigger=lambda episode: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        done = terminated or truncated
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0
