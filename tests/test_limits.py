"""Sizes and counts past the core's bounds are ParameterErrors naming the bound, raised before
anything is allocated: they once crashed the interpreter (a wrapped capacity, a failed allocation).
The bounds live in the core; these tests read them from ``_core`` rather than restate them."""

import os

import gymnasium as gym
import numpy as np
import pytest

import morphenv
from morphenv import _core


def test_simulate_with_2_pow_63_steps_is_a_parameter_error_not_a_segfault():
    with pytest.raises(morphenv.ParameterError, match=rf"^steps = {2**63} .*\[1, {_core.MAX_STEPS}\]"):
        morphenv.simulate(scenario="paper", case=1, steps=2**63)


def test_simulate_with_10_pow_9_steps_is_a_parameter_error_not_an_allocation_abort():
    with pytest.raises(morphenv.ParameterError, match=rf"^steps = {10**9} .*\[1, {_core.MAX_STEPS}\]"):
        morphenv.simulate(scenario="paper", case=1, steps=10**9)


def test_simulate_runs_up_to_the_bound_and_one_more_step_is_refused():
    assert len(morphenv.simulate(scenario="paper", case=1, steps=5)) == 5
    with pytest.raises(morphenv.ParameterError, match=rf"\[1, {_core.MAX_STEPS}\]"):
        morphenv.simulate(scenario="paper", case=1, steps=_core.MAX_STEPS + 1)


def test_a_core_batch_of_too_many_envs_is_a_parameter_error_naming_the_bound():
    for num_envs in (_core.MAX_NUM_ENVS + 1, 2**40, 2**63):
        with pytest.raises(morphenv.ParameterError, match=rf"^num_envs = {num_envs} .*\[1, {_core.MAX_NUM_ENVS}\]"):
            _core.EnvBatch({}, num_envs)


def test_make_vec_with_too_many_envs_is_a_parameter_error_naming_the_bound():
    with pytest.raises(morphenv.ParameterError, match=rf"\[1, {_core.MAX_NUM_ENVS}\]"):
        gym.make_vec("morphenv/Torque-v2", num_envs=2**40, vectorization_mode="vector_entry_point")


def test_an_episode_longer_than_the_bound_is_a_parameter_error_naming_it():
    with pytest.raises(morphenv.ParameterError, match=rf"^episode_steps = {2**63} .*\[1, {_core.MAX_STEPS}\]"):
        _core.Env({"episode_steps": 2**63})


def test_a_torque_env_spun_by_full_torque_terminates_at_the_body_rate_limit_not_later():
    # Full torque on every channel once spun the vehicle past 180 deg/s from step 81 on, and only
    # the sideslip limit ended it, at step 324; on the roll channel alone it ran to the time limit.
    env = gym.make("morphenv/Torque-v2", scenario="paper", case=1)
    env.reset(seed=0)
    # `step` is read after the loop: the step that ended the episode.
    for step in range(1, 3601):  # noqa: B007
        _, _, terminated, truncated, info = env.step([1.0, 1.0, 1.0])
        if terminated or truncated:
            break
    assert terminated and info["termination"] == "body_rate_limit" and step < 100, (step, info["termination"])


def test_the_failure_reasons_come_from_the_core_and_are_every_reason_but_reaching_the_end():
    assert _core.TERMINATION_NAMES[0] == "none"
    assert _core.FAILURE_TERMINATIONS == _core.TERMINATION_NAMES[1:]
    assert {"attitude_error_limit", "body_rate_limit"} <= set(_core.FAILURE_TERMINATIONS)
    assert morphenv.simulate(scenario="paper", case=1).termination not in _core.FAILURE_TERMINATIONS


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_a_batch_keeps_working_in_a_child_forked_after_its_thread_pool_started():
    """A process forked from one with a running pool (multiprocessing's fork start method) has
    none of the pool's threads: the batch must start its own and give the same results."""
    batch = _core.EnvBatch({"episode_steps": 50}, num_envs=64, threads=2)
    batch.reset(7)
    for _ in range(3):
        batch.step(np.zeros((64, 3)))  # the pool's workers are running now
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: step on, send the observations back
        try:
            obs = batch.step(np.full((64, 3), 0.1))[0]
            os.write(write, obs.tobytes())
        finally:
            os._exit(0)
    os.close(write)
    chunks = []
    while chunk := os.read(read, 1 << 16):
        chunks.append(chunk)
    os.close(read)
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
    child = np.frombuffer(b"".join(chunks), dtype=np.float32).reshape(64, -1)
    np.testing.assert_array_equal(child, batch.step(np.full((64, 3), 0.1))[0])
