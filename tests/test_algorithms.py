"""The one table of RL algorithms (morphenv.algorithms) and the tables read from it."""

import doctest

import morphenv.algorithms as algorithms
from morphenv import hyperparams, policies, train
from morphenv.algorithms import ALGORITHMS, LOADED_BY_SCORE, TRAINED_BY_RLLIB, TRAINED_BY_SB3, WITH_HYPERPARAMS


def test_every_use_reads_the_one_table():
    assert policies.ALGOS is LOADED_BY_SCORE and train.ALGOS is TRAINED_BY_SB3 and hyperparams.ALGOS is WITH_HYPERPARAMS
    assert list(LOADED_BY_SCORE) == ["ppo", "sac", "td3", "a2c", "ddpg"]  # the order messages list them in
    assert TRAINED_BY_SB3 == {"ppo": "PPO", "sac": "SAC", "td3": "TD3"} and TRAINED_BY_RLLIB == ("ppo",)


def test_each_algorithm_is_declared_once_and_what_trains_loads_and_has_its_file():
    names = [a.name for a in ALGORITHMS]
    assert len(names) == len(set(names))
    for a in ALGORITHMS:
        if a.trains or a.rllib:
            assert a.loads, a.name  # morphenv score loads what morphenv train writes
        if a.trains:
            assert a.hyperparams is not None and (hyperparams.HYPERPARAMS_DIR / a.hyperparams).is_file()
            assert hyperparams.shipped_file(a.name) == hyperparams.HYPERPARAMS_DIR / a.hyperparams


def test_the_command_line_offers_the_table_s_algorithms():
    from morphenv.cli import build_parser

    subparsers = build_parser()._subparsers._group_actions[0].choices
    choices = {name: next(a.choices for a in p._actions if a.dest == "algo") for name, p in subparsers.items() if name in ("train", "benchmark")}
    assert tuple(choices["train"]) == tuple(TRAINED_BY_SB3)
    assert tuple(choices["benchmark"]) == (*TRAINED_BY_SB3, "constant")


def test_doctests():
    assert doctest.testmod(algorithms).failed == 0
