"""sbx's PPO with its per-step and per-minibatch dispatch compiled away.

sbx (SB3's PPO in JAX) compiles one minibatch update and one policy evaluation, and calls them
from Python: on Torque-v2's update-heavy layout (64 envs x 128 steps, minibatches of 512, 10
epochs) about 1 ms a minibatch and 2 ms an env step went to JAX dispatch, the random-key split
sbx makes outside its compiled code each step, and the host syncs it makes per minibatch
(docs/rl.md, ``benchmarks/sbx_ppo_profile.py``), several times the arithmetic. :class:`PPO` is
the same algorithm: each rollout's epochs run as one compiled scan of sbx's own update over the
same minibatches (the same numpy permutations), and each env step's key split, action sample,
log-probability and value are one compiled call on the networks' parameters. The rollouts are
sbx's bit for bit. The updates are too on one layout measured (X1o's, minibatches of 512:
``benchmarks/sbx_ppo_bits.py``); on others XLA, compiling the scan as a whole, may sum a
gradient in another order, a rounding step (``tests/test_sbx.py``; the shipped Torque-v2
layout's parameters differ by at most 8.5e-7 after four rollouts). Its models are sbx's: they save
with sbx's policy class and load with ``sbx.PPO.load``.

What it leaves to sbx: ``target_kl`` (which adapts the learning rate minibatch by minibatch, on
the host), gSDE, image policies (their shared feature extractor) and discrete actions take
sbx's own loop.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
import sbx
import torch as th
from sbx.ppo.policies import CnnPolicy
from stable_baselines3.common.utils import explained_variance

__all__ = ["PPO"]


@partial(jax.jit, static_argnames=("batch_size", "normalize_advantage"))
def _epochs(
    actor_state: Any,
    vf_state: Any,
    observations: jax.Array,
    actions: jax.Array,
    advantages: jax.Array,
    returns: jax.Array,
    old_log_prob: jax.Array,
    permutations: jax.Array,
    clip_range: float,
    ent_coef: float,
    vf_coef: float,
    batch_size: int,
    normalize_advantage: bool,
):
    """Every epoch of one rollout: for each row of ``permutations`` (one epoch's order, as SB3's
    rollout buffer draws it), sbx's update on each minibatch of ``batch_size`` in turn, the last
    one shorter when the rollout does not divide. Returns the states and, per minibatch, the
    losses of the update and its approximate KL divergence and clip fraction."""
    n = permutations.shape[1]
    full, tail = divmod(n, batch_size)

    def update(states, indices):
        (actor, vf), (pg_loss, policy_loss, entropy_loss, value_loss, ratio) = sbx.PPO._one_update(
            actor_state=states[0],
            vf_state=states[1],
            observations=observations[indices],
            actions=actions[indices],
            advantages=advantages[indices],
            returns=returns[indices],
            old_log_prob=old_log_prob[indices],
            clip_range=clip_range,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            normalize_advantage=normalize_advantage,
            share_features_extractor=False,
        )
        eps = 1e-7  # as sbx: avoids NaN in the log
        approx_kl = jnp.mean((ratio - 1.0 + eps) - jnp.log(ratio + eps))
        clip_fraction = jnp.mean(jnp.abs(ratio - 1) > clip_range)
        return (actor, vf), jnp.stack([pg_loss, policy_loss, entropy_loss, value_loss, approx_kl, clip_fraction])

    def epoch(states, order):
        states, stats = jax.lax.scan(update, states, order[: full * batch_size].reshape(full, batch_size))
        if tail:
            states, last = update(states, order[full * batch_size :])
            stats = jnp.concatenate([stats, last[None]])
        return states, stats

    states, stats = jax.lax.scan(epoch, (actor_state, vf_state), permutations)
    return states, stats.reshape(-1, stats.shape[-1])


@partial(jax.jit, static_argnames=("actor_fn", "vf_fn"))
def _sample(actor_fn: Any, vf_fn: Any, actor_params: Any, vf_params: Any, observations: jax.Array, key: jax.Array):
    """One env step's policy evaluation: sbx's ``reset_noise`` split, then its ``predict_all``
    with the new noise key, compiled as one call on the parameters alone (handing sbx's whole
    ``TrainState``s over flattens their optimiser states too, on every call)."""
    key, noise_key = jax.random.split(key, 2)
    dist = actor_fn(actor_params, observations)
    actions = dist.sample(seed=noise_key)
    return key, noise_key, actions, dist.log_prob(actions), vf_fn(vf_params, observations).flatten()


class PPO(sbx.PPO):
    """sbx's PPO (same arguments, same results' distribution, same saved models) whose rollout
    collection and epochs run compiled whole."""

    def _fused(self) -> bool:
        return self.target_kl is None and not isinstance(self.policy, CnnPolicy) and isinstance(self.action_space, gym.spaces.Box) and not self.use_sde

    def train(self) -> None:
        if not self._fused():
            return super().train()
        self._update_learning_rate(
            [self.policy.actor_state.opt_state[1], self.policy.vf_state.opt_state[1]],
            learning_rate=self.lr_schedule(self._current_progress_remaining),
        )
        clip_range = self.clip_range_schedule(self._current_progress_remaining)
        buffer = self.rollout_buffer
        n = buffer.buffer_size * buffer.n_envs
        # One draw per epoch from numpy's global generator, as each of SB3's buffer.get() makes.
        permutations = np.stack([np.random.permutation(n) for _ in range(self.n_epochs)])
        flat = buffer.swap_and_flatten  # SB3's: (n_steps, n_envs, ...) to (n_envs * n_steps, ...), as its get()
        (self.policy.actor_state, self.policy.vf_state), stats = _epochs(
            self.policy.actor_state,
            self.policy.vf_state,
            flat(buffer.observations),
            flat(buffer.actions),
            flat(buffer.advantages).reshape(-1),
            flat(buffer.returns).reshape(-1),
            flat(buffer.log_probs).reshape(-1),
            permutations,
            clip_range,
            self.ent_coef,
            self.vf_coef,
            batch_size=self.batch_size,
            normalize_advantage=self.normalize_advantage,
        )
        stats = np.asarray(stats)
        pg_loss, policy_loss, entropy_loss, value_loss = stats[-1, :4]
        self._n_updates += self.n_epochs
        self.logger.record("train/entropy_loss", float(entropy_loss))
        self.logger.record("train/policy_gradient_loss", float(policy_loss))
        self.logger.record("train/value_loss", float(value_loss))
        self.logger.record("train/approx_kl", float(stats[:, 4].mean()))
        self.logger.record("train/clip_fraction", float(stats[:, 5].mean()))
        self.logger.record("train/pg_loss", float(pg_loss))
        self.logger.record("train/explained_variance", explained_variance(buffer.values.flatten(), buffer.returns.flatten()))
        log_std = self.policy.actor_state.params["params"].get("log_std")
        if log_std is not None:
            self.logger.record("train/std", np.exp(log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        return None

    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps: int) -> bool:  # type: ignore[no-untyped-def]
        if not self._fused():
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        assert self._last_obs is not None, "No previous observation was provided"
        policy = self.policy
        n_steps = 0
        rollout_buffer.reset()
        callback.on_rollout_start()
        low, high = self.action_space.low, self.action_space.high
        while n_steps < n_rollout_steps:
            obs, _ = policy.prepare_obs(self._last_obs)
            actor, vf = policy.actor_state, policy.vf_state
            policy.key, policy.noise_key, *out = _sample(actor.apply_fn, vf.apply_fn, actor.params, vf.params, obs, policy.key)
            actions, log_probs, values = (np.array(a) for a in out)
            new_obs, rewards, dones, infos = env.step(np.clip(actions, low, high))
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if callback.on_step() is False:
                return False
            self._update_info_buffer(infos)
            n_steps += 1
            # Timeouts bootstrap with the value of the final observation (SB3 issue 633), as sbx.
            for idx in dones.nonzero()[0]:
                if infos[idx].get("terminal_observation") is not None and infos[idx].get("TimeLimit.truncated", False):
                    terminal_obs = policy.prepare_obs(infos[idx]["terminal_observation"])[0]
                    terminal_value = np.array(self.vf.apply(policy.vf_state.params, terminal_obs).flatten()).item()
                    rewards[idx] += self.gamma * terminal_value
            rollout_buffer.add(self._last_obs, actions, rewards, self._last_episode_starts, th.as_tensor(values), th.as_tensor(log_probs))
            self._last_obs = new_obs
            self._last_episode_starts = dones
        values = np.array(self.vf.apply(policy.vf_state.params, policy.prepare_obs(new_obs)[0]).flatten())
        rollout_buffer.compute_returns_and_advantage(last_values=th.as_tensor(values), dones=dones)
        callback.on_rollout_end()
        return True
