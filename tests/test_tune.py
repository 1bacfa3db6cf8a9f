"""morphenv.tuning and ``morphenv tune``: search spaces, objectives, every optimiser on a tiny
budget, determinism, resume, several workers on one Optuna storage, a SIGKILLed worker, bad input.

Episodes are shortened (``steps=300``) and suites cut (``head``) so the whole file runs in
seconds per test."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("cmaes")
optuna = pytest.importorskip("optuna")

import morphenv  # noqa: E402
from morphenv import gains as gains_module  # noqa: E402
from morphenv import suites as SUITES  # noqa: E402, N812
from morphenv.errors import ParameterError  # noqa: E402
from morphenv.evaluation import evaluate_gains as EVALUATE  # noqa: E402, N812
from morphenv.tuning import run as tuning_run  # noqa: E402
from morphenv.tuning.objective import parse_objective  # noqa: E402
from morphenv.tuning.optimizers import OPTIMIZERS  # noqa: E402
from morphenv.tuning.space import space_for, valid_range  # noqa: E402

TESTS = pathlib.Path(__file__).parent
_spec = importlib.util.spec_from_file_location("tune_worker", TESTS / "tune_worker.py")
worker = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(worker)

SHORT = {"steps": 300}
K = 2


def small(out, **kw):
    """A tiny run: K scenarios, 300-step episodes, short validation and test suites."""
    args = dict(
        controller="mmfac",
        optimizer="cmaes",
        suite="train-v0",
        scenarios=K,
        budget=16,
        seed=3,
        out=out,
        population=4,
        finalists=2,
        val_suite=SUITES.get("val-v0").head(2),
        test_suite=SUITES.get("test-v0").head(2),
        progress=False,
        overrides=SHORT,
        evaluate=EVALUATE,
    )
    args.update(kw)
    return tuning_run.tune(**args)


def gains_of(out):
    return json.loads((pathlib.Path(out) / "gains.json").read_text())["gains"]


# --------------------------------------------------------------------------------------------
# space and objective


@pytest.mark.parametrize("controller", ["mmfac", "pd-mfac"])
def test_space_bounds_lie_in_the_valid_ranges_and_hold_the_paper_gains(controller):
    space = space_for(controller, include_rudder=True)
    paper = gains_module.GainSet.paper().table()
    assert len(space) == 3 * (6 if controller == "mmfac" else 7) + 3 * 4
    for d in space.dimensions:
        rng = valid_range(d.loop, d.gain)
        assert d.low < d.high
        assert rng.contains(d.low) and rng.contains(d.high), d
        assert d.low <= paper[d.loop][d.channel][d.gain] <= d.high, d
    # what a CMA-ES found on MMFAC (the issue): rho2 0.28-0.41 on yaw and roll, roll eta 0.30
    if controller == "mmfac":
        dims = {d.name: d for d in space.dimensions}
        for name, v in [("mmfac.yaw.rho2", 0.28), ("mmfac.roll.rho2", 0.41), ("mmfac.roll.eta", 0.30)]:
            assert dims[name].low <= v <= dims[name].high


def test_space_encoding_round_trips_and_decodes_to_valid_gain_sets():
    space = space_for("pd-mfac")
    u = space.encode()
    back = space.decode(u)
    paper = gains_module.GainSet.paper().table()
    for d in space.dimensions:
        assert math.isclose(back[d.loop][d.channel][d.gain], paper[d.loop][d.channel][d.gain], rel_tol=1e-9)
    for corner in (0.0, 1.0):
        gains_module.GainSet(space.decode([corner] * len(space)))  # the core accepts every corner


def test_params_select_by_glob_and_bounds_override():
    assert space_for("mmfac", params="mmfac.*.rho*").names == [f"mmfac.{c}.{g}" for c in ("roll", "yaw", "pitch") for g in ("rho1", "rho2")]
    assert all(".roll." in n for n in space_for("mmfac", params="roll").names)
    s = space_for("mmfac", params=["roll"], bounds={"mmfac.roll.eta": (0.01, 0.5)})
    assert (s.dimensions[0].low, s.dimensions[0].high) == (0.01, 0.5)
    with pytest.raises(ParameterError, match="params") as e:
        space_for("mmfac", params="mmfac.*.k_y")
    assert e.value.name == "params"
    with pytest.raises(ParameterError, match="inverted") as e:
        space_for("mmfac", bounds={"mmfac.roll.eta": (0.5, 0.1)})
    assert e.value.name == "bounds.mmfac.roll.eta"
    with pytest.raises(ParameterError, match="valid range") as e:
        space_for("mmfac", bounds={"mmfac.roll.eta": (0.1, 2.0)})
    assert e.value.name == "bounds.mmfac.roll.eta"
    with pytest.raises(ParameterError, match="unknown dimension") as e:
        space_for("mmfac", bounds={"mmfac.roll.k_y": (1, 2)})
    assert e.value.name == "bounds"


def test_objectives_parse_and_bad_ones_are_refused():
    o = parse_objective(None)
    assert o.weights == {"atae": 1.0} and o.constraints[0].index == "tec" and o.constraints[0].relative
    assert parse_objective("atae+100*ase").weights == {"atae": 1.0, "ase": 100.0}
    assert parse_objective({"ase": 2}).weights == {"ase": 2.0}
    for bad in ("speed", "atae;tec>1", "atae;tec<=0", "", {"atae": "x"}):
        with pytest.raises(ParameterError, match="objective") as e:
            parse_objective(bad)
        assert e.value.name == "objective"


# --------------------------------------------------------------------------------------------
# runs


@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_each_optimizer_spends_the_budget_and_writes_its_files(tmp_path, optimizer):
    budget = 14 if optimizer == "cmaes" else 12  # cmaes: generations of 4, the last cut to 3
    config = small(tmp_path, optimizer=optimizer, budget=budget)
    files = {p.name for p in tmp_path.iterdir()}
    assert {"gains.json", "history.csv", "config.json", "convergence.png", "test.json"} <= files
    assert ("pareto.csv" in files and "pareto.png" in files) == (optimizer == "nsga2")
    assert not [f for f in files if f.endswith(".tmp")]
    assert config["episodes"] == budget
    rows = (tmp_path / "history.csv").read_text().splitlines()
    assert len(rows) == 1 + budget // K
    assert rows[-1].split(",")[-2] == str(budget)  # episodes so far
    content = json.loads((tmp_path / "gains.json").read_text())
    assert content["controller"] == "mmfac" and content["provenance"]["budget"] == budget
    assert content["provenance"]["versions"]["optuna"] == optuna.__version__
    traj = morphenv.simulate(gains=str(tmp_path / "gains.json"), **SHORT)
    assert traj.termination == "none"
    test = json.loads((tmp_path / "test.json").read_text())
    assert set(test["relative"]) == {"ase", "atae", "tec"}


@pytest.mark.parametrize("optimizer", ["cmaes", "tpe"])
def test_same_seed_one_worker_gives_the_same_gains(tmp_path, optimizer):
    small(tmp_path / "a", optimizer=optimizer)
    small(tmp_path / "b", optimizer=optimizer)
    assert gains_of(tmp_path / "a") == gains_of(tmp_path / "b")
    small(tmp_path / "c", optimizer=optimizer, seed=4)
    assert gains_of(tmp_path / "c") != gains_of(tmp_path / "a")


def test_resample_draws_new_scenarios_each_generation(tmp_path):
    small(tmp_path, resample=True, budget=24)
    rows = (tmp_path / "history.csv").read_text().splitlines()[1:]
    assert len({r.split(",")[0] for r in rows}) == 3


def test_cmaes_resumes_after_an_interruption_to_the_same_gains(tmp_path):
    budget = K * 4 * 5
    small(tmp_path / "whole", budget=budget)
    calls = {"n": 0}

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 4:  # the reference set, generations 0 and 1, then Ctrl-C
            raise KeyboardInterrupt
        return EVALUATE(*args, **kwargs)

    with pytest.raises(KeyboardInterrupt):
        small(tmp_path / "cut", budget=budget, evaluate=interrupted)
    assert not (tmp_path / "cut" / "gains.json").exists()
    assert len((tmp_path / "cut" / "history.csv").read_text().splitlines()) == 1 + 8
    with pytest.raises(ParameterError, match="resume") as e:
        small(tmp_path / "cut", budget=budget)
    assert e.value.name == "out"
    with pytest.raises(ParameterError, match="budget") as e:
        small(tmp_path / "cut", budget=budget + K, resume=True)
    assert e.value.name == "budget"
    config = small(tmp_path / "cut", budget=budget, resume=True)
    assert config["episodes"] == budget
    assert gains_of(tmp_path / "cut") == gains_of(tmp_path / "whole")

    def strip(path):
        return [r.rsplit(",", 1)[0] for r in (path / "history.csv").read_text().splitlines()]

    assert strip(tmp_path / "cut") == strip(tmp_path / "whole")


# --------------------------------------------------------------------------------------------
# several workers on one Optuna storage


def _spec(tmp_path, name, **kw):
    spec = dict(
        controller="mmfac",
        optimizer="random",
        suite="train-v0",
        scenarios=K,
        budget=K * 12,
        seed=1,
        out=str(tmp_path / name),
        population=3,
        finalists=2,
        val_suite="val-v0",
        val_suite_head=2,
        test_suite=None,
        progress=False,
        overrides=SHORT,
        storage=f"journal:{tmp_path / 'shared.journal'}",
        study="shared",
    )
    spec.update(kw)
    return spec


def _worker(spec):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS.parent), os.environ.get("PYTHONPATH", "")])}
    return subprocess.Popen([sys.executable, str(TESTS / "tune_worker.py"), json.dumps(spec)], env=env, stderr=subprocess.PIPE, text=True)


def _trials(tmp_path):
    from optuna.storages.journal import JournalFileBackend

    storage = optuna.storages.JournalStorage(JournalFileBackend(str(tmp_path / "shared.journal")))
    return optuna.load_study(study_name="shared", storage=storage).get_trials(deepcopy=False)


def _complete(tmp_path):
    return [t for t in _trials(tmp_path) if t.state == optuna.trial.TrialState.COMPLETE]


def test_two_workers_on_one_journal_finish_with_exactly_the_budget(tmp_path):
    procs = [_worker(_spec(tmp_path, f"w{i}", sleep=0.05)) for i in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=240)
        assert p.returncode == 0, err
    assert len(_complete(tmp_path)) == 12
    workers = {t.user_attrs["worker"] for t in _complete(tmp_path)}
    assert len(workers) == 2  # both shared the work
    for i in range(2):
        config = json.loads((tmp_path / f"w{i}" / "config.json").read_text())
        assert config["episodes"] == K * 12
    assert gains_of(tmp_path / "w0") == gains_of(tmp_path / "w1")


def test_a_sigkilled_worker_restarted_completes_the_study(tmp_path):
    spec = _spec(tmp_path, "w", sleep=0.4)
    p = _worker(spec)
    deadline = time.time() + 120

    def in_flight():  # a batch asked, owned and being evaluated (the evaluation sleeps 0.4 s)
        if not (tmp_path / "shared.journal").exists():
            return False
        trials = _trials(tmp_path)
        running = [t for t in trials if t.state == optuna.trial.TrialState.RUNNING and "worker" in t.user_attrs and t.params]
        return sum(t.state == optuna.trial.TrialState.COMPLETE for t in trials) >= 3 and len(running) == 3

    while time.time() < deadline and not in_flight():
        time.sleep(0.02)
    assert p.poll() is None, p.stderr.read()
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    done_before = len(_complete(tmp_path))
    assert 3 <= done_before < 12
    q = _worker({**spec, "sleep": 0.0})
    _, err = q.communicate(timeout=240)
    assert q.returncode == 0, err
    assert len(_complete(tmp_path)) == 12
    assert not [t for t in _trials(tmp_path) if t.state == optuna.trial.TrialState.RUNNING]
    assert [t for t in _trials(tmp_path) if t.state == optuna.trial.TrialState.FAIL]  # the batch in flight
    assert json.loads((tmp_path / "w" / "config.json").read_text())["episodes"] == K * 12


def test_a_worker_with_other_settings_is_refused(tmp_path):
    spec = _spec(tmp_path, "w")
    worker.run_worker(spec)
    with pytest.raises(ParameterError, match="budget") as e:
        worker.run_worker({**spec, "budget": K * 13})
    assert e.value.name == "budget"


# --------------------------------------------------------------------------------------------
# bad input


def test_a_relative_limit_is_against_the_paper_gains_on_the_nominal_twin():
    from morphenv.tuning.objective import Evaluator

    objective = parse_objective("atae;tec<=1.05x")
    plain = SUITES.get("val-v0").head(2)
    ev = Evaluator("mmfac", objective, overrides=SHORT, evaluate=EVALUATE)
    assert ev.constraint_reference(plain) is ev.reference(plain)  # no condition: the one reference, as before
    assert ev.describe_reference()["nominal_twin"] is False
    delayed = SUITES.Suite("val-delay", "val", "val-v0 delayed", seeds=plain.seeds, options={"input_delay_steps": 10, "steps": 300})
    assert delayed.nominal().options == {"steps": 300}
    ev = Evaluator("mmfac", objective, evaluate=EVALUATE)
    nominal = EVALUATE("mmfac", [None], plain, **SHORT)
    on_delay = EVALUATE("mmfac", [None], delayed)
    assert ev.limits(delayed) == [1.05 * float(np.mean(nominal.tec[0]))]
    assert ev.reference(delayed)["tec"] == float(np.mean(on_delay.tec[0]))  # the penalty's scale: the same scenarios
    ref = ev.describe_reference()
    assert ref["nominal_twin"] and ref["dropped_options"] == ["input_delay_steps"]
    # a condition given as an override is dropped the same way
    ev = Evaluator("mmfac", objective, overrides={**SHORT, "sensor_noise": (1e-4, 1e-3)}, evaluate=EVALUATE)
    assert ev.limits(plain) == [1.05 * float(np.mean(nominal.tec[0]))]
    assert ev.describe_reference()["dropped_options"] == ["sensor_noise"]


def test_the_conditioned_tuning_records_its_reference(tmp_path):
    delayed = SUITES.Suite("train-delay", "train", "train-v0 delayed", seeds=range(0, 10), options={"input_delay_steps": 10})
    config = small(tmp_path, suite=delayed, budget=8)
    assert config["constraint_reference"]["dropped_options"] == ["input_delay_steps"]
    assert "nominal twin" in config["constraint_reference"]["text"]
    assert gains_module.load(tmp_path / "gains.json").provenance["constraint_reference"] == config["constraint_reference"]


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"controller": "pid"}, "controller"),
        ({"optimizer": "annealing"}, "optimizer"),
        ({"objective": "speed"}, "objective"),
        ({"suite": "no-such-suite"}, "suite"),
        ({"suite": "test-v0"}, "suite"),
        ({"budget": 0}, "budget"),
        ({"budget": 1}, "budget"),
        ({"scenarios": 0}, "scenarios"),
        ({"params": "mmfac.*.k_y"}, "params"),
        ({"bounds": {"mmfac.roll.eta": (0.2, 0.1)}}, "bounds.mmfac.roll.eta"),
        ({"storage": "journal:x"}, "storage"),
    ],
)
def test_bad_input_is_refused_naming_it(tmp_path, kw, name):
    with pytest.raises(ParameterError, match=name.split(".")[0]) as e:
        small(tmp_path, **kw)
    assert e.value.name == name
    assert not (tmp_path / "gains.json").exists()


def test_a_test_suite_is_allowed_with_the_flag(tmp_path):
    config = small(tmp_path, suite="test-v0", allow_test_suite=True, budget=8)
    assert config["suite"] == "test-v0"


def test_cli_tune_writes_the_files_and_refuses_a_test_suite(tmp_path, capsys):
    from morphenv.cli import main

    assert main(["tune", "--out", str(tmp_path / "t"), "--suite", "test-v0", "--no-progress"]) == 2
    assert "suite" in capsys.readouterr().err
    assert main(["tune", "--out", str(tmp_path / "t"), "--budget", "0", "--no-progress"]) == 2
    assert "budget" in capsys.readouterr().err
